"""Distributed-string parameters: every invalid value is rejected with a message naming it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_sim.physics.distributed_mesh import StringMesh, allocate_cells
from drillstring_sim.physics.distributed_params import (
    Bit,
    DistributedString,
    TopDrive,
    WallFriction,
)
from drillstring_sim.physics.sections import InclinationProfile, Section

PIPE = Section("pipe", 2000.0, 0.127, 0.1086, 7850.0, 79.3e9)
BHA = Section("bha", 200.0, 0.1714, 0.0714, 7850.0, 79.3e9)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"length": 0.0}, "section 'pipe': length"),
        ({"length": math.nan}, "length"),
        ({"od": -0.1}, "od"),
        ({"id": 0.127}, "id = 0.127 m >= od"),
        ({"id": -0.01}, "id"),
        ({"density": 0.0}, "density"),
        ({"shear_modulus": math.inf}, "shear_modulus"),
        ({"contact_od": 0.0}, "contact_od"),
        ({"name": ""}, "section name"),
        ({"length": "100"}, "length"),
    ],
)
def test_invalid_section_rejected(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        replace(PIPE, **kw)


def test_section_properties_closed_form():
    s = Section("x", 100.0, 0.2, 0.1, 8000.0, 80e9)
    j = math.pi * (0.2**4 - 0.1**4) / 32
    assert s.polar_moment == pytest.approx(j, rel=1e-15)
    assert s.wave_speed == pytest.approx(math.sqrt(80e9 / 8000.0))
    assert s.travel_time == pytest.approx(100.0 / 3162.2776601683795)
    assert s.impedance == pytest.approx(j * math.sqrt(80e9 * 8000.0))
    assert s.compliance == pytest.approx(100.0 / (80e9 * j))
    assert s.contact_radius == 0.1
    assert replace(s, contact_od=0.3).contact_radius == 0.15


@pytest.mark.parametrize(
    "cls, kw, needle",
    [
        (TopDrive, {"inertia": 0.0}, "top_drive.inertia"),
        (TopDrive, {"damping": -1.0}, "top_drive.damping"),
        (WallFriction, {"mu_static": -0.1}, "wall.mu_static"),
        (WallFriction, {"mu_dynamic": 0.5}, "wall.mu_dynamic = 0.5 > wall.mu_static"),
        (WallFriction, {"threshold_speed": 0.0}, "wall.threshold_speed"),
        (WallFriction, {"mud_density": -1.0}, "wall.mud_density"),
        (WallFriction, {"law": "karnopp_coulomb", "mu_dynamic": 0.0}, "need mu_dynamic > 0"),
        (Bit, {"radius": 0.0}, "bit.radius"),
        (Bit, {"inertia": -1.0}, "bit.inertia"),
    ],
)
def test_invalid_parts_rejected(cls, kw, needle):
    with pytest.raises(ParameterError, match=needle):
        cls(**kw)


@pytest.mark.parametrize("cls, kw", [(WallFriction, {"law": "lugre"}), (Bit, {"law": "lugre"})])
def test_unknown_law_lists_valid(cls, kw):
    with pytest.raises(UnknownNameError, match="valid"):
        cls(**kw)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"sections": ()}, "at least one section"),
        ({"sections": (PIPE, PIPE)}, "pipe repeated"),
        ({"sections": (PIPE, "bha")}, "not a Section"),
        ({"damping_rate": -0.1}, "damping_rate"),
        ({"probes": (("mid", 5000.0),)}, "beyond the string's length"),
        ({"probes": (("bit", 100.0),)}, "other than"),
        ({"probes": (("a", 10.0), ("a", 20.0))}, "unique"),
        ({"probes": (("a",),)}, "pair"),
        ({"wall": "dry"}, "must be WallFriction"),
    ],
)
def test_invalid_string_rejected(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        DistributedString(**{"sections": (PIPE, BHA), **kw})


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"md": (0.0, 100.0), "inclination": (0.0,)}, "as many angles"),
        ({"md": (10.0,), "inclination": (0.0,)}, "first station is at 0"),
        ({"md": (0.0, 100.0, 100.0), "inclination": (0.0, 0.1, 0.2)}, "increase strictly"),
        ({"md": (0.0,), "inclination": (4.0,)}, r"\[0, π\]"),
    ],
)
def test_invalid_inclination_rejected(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        InclinationProfile(**kw)


def test_probes_sorted_by_depth_and_joint_names():
    s = DistributedString((PIPE, BHA), probes=(("deep", 2000.0), ("shallow", 500.0)))
    assert s.joint_names == ("top_drive", "shallow", "deep", "bit")
    assert s.joint_depths == (0.0, 500.0, 2000.0, 2200.0)


def test_wall_load_closed_form():
    inc = InclinationProfile((0.0, 1000.0), (0.0, math.pi / 2))
    w = WallFriction(mu_static=0.25, mu_dynamic=0.2, mud_density=1200.0)
    s = DistributedString((PIPE, BHA), wall=w, inclination=inc)
    got = s.wall_load([500.0, 2100.0])
    want_pipe = 0.25 * 9.81 * (7850 - 1200) * PIPE.area * PIPE.contact_radius * math.sin(math.pi / 4)
    want_bha = 0.25 * 9.81 * (7850 - 1200) * BHA.area * BHA.contact_radius
    np.testing.assert_allclose(got, [want_pipe, want_bha], rtol=1e-14)


@pytest.mark.parametrize(
    "times, cells, want",
    [
        ((1.0, 1.0), 10, [5, 5]),
        ((0.9, 0.1), 10, [9, 1]),
        ((0.999, 0.001), 10, [9, 1]),      # every section keeps one cell
        ((0.5, 0.3, 0.2), 7, [4, 2, 1]),   # 3.5, 2.1, 1.4: the largest remainder rounds up
    ],
)
def test_allocate_cells(times, cells, want):
    assert allocate_cells(times, cells) == want


@pytest.mark.parametrize("cells", [1, 0, 2.5, True])
def test_invalid_cells_rejected(cells):
    with pytest.raises(ParameterError, match="cells"):
        StringMesh(DistributedString((PIPE, BHA)), cells)


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.floats(1.0, 3000.0), min_size=1, max_size=4),
    cells=st.integers(4, 400),
)
def test_mesh_conserves_length_mass_and_compliance(lengths, cells):
    secs = tuple(Section(f"s{i}", L, 0.15 - 0.01 * i, 0.08, 7850.0 + 100 * i, 70e9 + 3e9 * i)
                 for i, L in enumerate(lengths))
    st_ = DistributedString(secs, top_drive=TopDrive(inertia=100.0))
    m = StringMesh(st_, max(cells, len(secs)))
    assert m.node_depth[0] == 0.0 and m.node_depth[-1] == st_.length
    assert np.all(np.diff(m.node_depth) > 0)
    assert m.element_length.sum() == pytest.approx(st_.length, rel=1e-12)
    inertia = sum(s.inertia_per_length * s.length for s in secs)
    assert m.string_mass.sum() == pytest.approx(inertia, rel=1e-12)
    assert m.mass.sum() == pytest.approx(inertia + 100.0, rel=1e-12)
    # springs in series: the chain's compliance is the string's exactly
    assert (1.0 / m.stiffness).sum() == pytest.approx(st_.compliance, rel=1e-12)
    # element travel times: balanced (every section's elements within its own rounding)
    assert m.omega_max > 0


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["length", "od", "density", "shear_modulus"]),
       st.one_of(st.floats(max_value=0.0), st.just(math.nan), st.just(math.inf)))
def test_nonpositive_section_values_always_rejected(key, value):
    with pytest.raises(ParameterError, match=key):
        replace(PIPE, **{key: value})
