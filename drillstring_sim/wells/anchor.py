"""The anchor: Aarsnes & Shor (2018)'s torsional model, its conventions and published numbers.

Reference: U. J. F. Aarsnes, R. J. Shor, "Torsional vibrations with bit off bottom:
modeling, characterization and field data validation", J. Petrol. Sci. Eng. 163 (2018)
712-721; public code Open-Source-Drilling-Community/Aarsnes-and-Shor-Torsional-Model
(``MAIN.m``, ``parameters_Well*.m``, ``torsionalWaveStep.m``, ``python/main.ipynb``). Facts read
from those files are restated here in our terms (no code of theirs is used):

* The anchor solves the same PDE as :mod:`drillstring_sim.physics.distributed_params` with a
  first-order upwind scheme on the Riemann invariants (CFL 0.99 per sub-step), two
  sections: pipe and a single BHA averaged over its components
  (``Ac = Σ L A / Σ L``, ``Cro = Σ L OD/2 / Σ L``, ``Jc = π Σ L J / Σ L`` for Wells A and B,
  without the extra ``π`` in the synthetic case), with ``Lc = 230`` m whatever the
  components add up to.
* In the collars it uses the pipe's wave speed ``sqrt(Gp / ρ)`` with the collar's rigidity
  ``Gc Jc``: that is a collar of density ``ρ Gc / Gp`` (the wall load per metre, which it
  divides by ``Jc ρ`` in the same update, then acts as ``Gc / Gp`` times its stated
  threshold). :func:`anchor_string` builds exactly that string.
* Its viscous term ``k_t`` enters as ``2 k_t Δt`` per unit time, ``Δt`` its sub-step:
  a damping rate ``2 k_t Δt`` (1/s), 0.0833 for Well B at 2500 m, 1000 cells.
* ``MAIN.m`` starts the string from rest under a speed PI on the top drive
  (the law ``speed_loop``, :mod:`drillstring_control.speedloop`), bit off bottom, and plots the motor torque with the
  analytic break-away torque ``tauMax`` and ``tauMin = tauMax (1 − 2 (1 − fRat))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from drillstring_control.speedloop import SpeedLoopController
from drillstring_sim.physics.distributed_params import DistributedString
from drillstring_sim.physics.sections import Section
from drillstring_sim.wells.config import DistributedPlantConfig
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import WellRun, controller_drive, run_well

#: The anchor's BHA length, m (parameters_Well*.m ``p.Lc = 230``).
ANCHOR_BHA_LENGTH = 230.0


# --------------------------------------------------------------------- published numbers
@dataclass(frozen=True)
class Reference:
    """A number the anchor publishes, and where.

    Attributes
    ----------
    value : float (SI unit in ``unit``)
    unit : str
    source : str
    """

    value: float
    unit: str
    source: str


_NB = "python/main.ipynb, stored output"
#: Well B, MD 2500 m, mu 0.3, fRat 0.65, oThres 1.5 rad/s (MAIN.m and the notebook).
WELL_B = {
    # cell 5 prints it: the twist at which the whole string breaks free
    "break_away_rotation": Reference(-27.432806491615665, "rad", f"{_NB} of cell 5 (phiMax_TD)"),
    # cumtrapz of P_thresProfile / C_thresProfile (MAIN.m, notebook cell 4), recomputed here
    # from the parameter file's formula: the notebook prints no value (fig20 draws it as a
    # dashed line, whose stored points were not read)
    "break_away_torque": Reference(19531.0174047259, "N·m",
                                   "MAIN.m tauMax(1), from parameters_WellB.m"),
}
#: Motor torque of the start-up (notebook fig20, lower panel, y = u / 1e3 at t = k · 0.01 s):
#: exact samples read from the stored trace, by index k.
WELL_B_STARTUP_TORQUE = {  # k: N·m
    0: 1591.7402778188283,
    21: 11667.07939111721,     # first peak, 0.21 s
    50: 9216.15002227176,
    100: 6714.625758815772,
    149: 6303.885244891538,    # first minimum, 1.49 s
    200: 6573.137830869865,
    284: 7911.007084196527,    # local maximum, 2.84 s
}
#: Cycle extremes of the motor torque over the 60 s of fig20 (N·m; times ±0.2 s, located
#: from the stored trace's character offsets).
WELL_B_CYCLE_MAXIMA = ((8.69, 22490.48), (19.05, 24953.00), (28.74, 23143.69),
                       (38.84, 24752.64), (48.67, 22949.48), (58.58, 24925.16))
WELL_B_CYCLE_MINIMA = ((12.6, 7347.70), (22.4, 5955.42), (32.6, 6879.29), (42.5, 6132.67),
                       (52.8, 6995.70))


# --------------------------------------------------------------------- the anchor's string
def anchor_string(preset: DistributedString, *, extra_pi: bool = True,
                  bha_length: float = ANCHOR_BHA_LENGTH, dynamic: bool = True,
                  damping_rate: float | None = None) -> DistributedString:
    """The string the anchor actually simulates for a preset built from its parameter file.

    The preset's first section is the pipe, the others the BHA components. The anchor's
    string: pipe of length ``L − bha_length``; one BHA section of ``bha_length`` with the
    component-averaged area, polar moment (times π if ``extra_pi``, as its Wells A and B
    files compute it) and contact radius; the collar's shear modulus; and, if ``dynamic``,
    the collar density ``ρ Gc / Gp`` that its scheme implies (for statics, the file's ρ).
    """
    pipe, *bha = preset.sections
    total = sum(s.length for s in bha)
    area = sum(s.length * s.area for s in bha) / total
    jc = sum(s.length * s.polar_moment for s in bha) / total * (math.pi if extra_pi else 1.0)
    cro = sum(s.length * s.od / 2 for s in bha) / total
    # a tube with that area and polar moment: OD² + ID² = 8 J / A, OD² − ID² = 4 A / π
    s2, d2 = 8.0 * jc / area, 4.0 * area / math.pi
    od, idd = math.sqrt(0.5 * (s2 + d2)), math.sqrt(0.5 * (s2 - d2))
    gc = bha[0].shear_modulus
    rho = pipe.density * (gc / pipe.shear_modulus if dynamic else 1.0)
    sections = (
        replace(pipe, length=preset.length - bha_length),
        Section("bha", bha_length, od, idd, rho, gc, contact_od=2.0 * cro),
    )
    return replace(preset, sections=sections, probes=(),
                   damping_rate=preset.damping_rate if damping_rate is None else damping_rate)


# --------------------------------------------------------------------- MAIN.m's start-up
def main_speed_loop(target: float = 40.0 / 60.0 * 2.0 * math.pi) -> SpeedLoopController:
    """MAIN.m's top-drive speed loop from rest to ``target`` (rad/s; MAIN.m: 40 rpm): the
    registered ``speed_loop`` law at its defaults (kp 38e3 N·m·s/rad, ki 100e3 N·m/rad,
    1 s set-point lag, p.dt = 0.01 s), integral from 0, on from t = 0."""
    return SpeedLoopController(vd=target, u0=0.0, t_on=0.0)


def startup(cfg: DistributedPlantConfig, duration: float = 60.0,
            profile_period: float = 0.0) -> WellRun:
    """MAIN.m's off-bottom start-up on ``cfg``'s string: from rest, its speed loop
    (:func:`main_speed_loop`) at 100 Hz, WOB 0."""
    core = DistributedPlantCore(replace(cfg, wob=0.0))
    return run_well(core, controller_drive(main_speed_loop(), 0.01), duration, 0.01,
                    profile_period=profile_period)
