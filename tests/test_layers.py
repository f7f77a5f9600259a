"""The layers point one way (docs/architecture.md): every import in the three packages, checked.

vocabulary (drillstring_common: errors, checks, timebase, torque, measurement)
  <- ROS plumbing (drillstring_common.ros)
  <- control laws (drillstring_control; its nodes/ may use the plumbing)
  <- physics, simulation, maps, bags, the rig's nodes (drillstring_sim; physics/ is pure)

and no module imports a private module (``_name``) of another package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("drillstring_common", "drillstring_control", "drillstring_sim")


def _modules() -> list[tuple[str, Path]]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out.append((".".join(p for p in parts if p != "__init__"), path))
    return out


def _imports(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append(node.module)
            found += [f"{node.module}.{a.name}" for a in node.names]
    return [m for m in found if m.split(".")[0] in PACKAGES]


def _forbidden(module: str) -> tuple[str, ...]:
    """Module prefixes ``module`` must not import."""
    if module.startswith("drillstring_common.ros"):
        return ("drillstring_control", "drillstring_sim")
    if module.startswith("drillstring_common"):
        return ("drillstring_control", "drillstring_sim", "drillstring_common.ros")
    if module.startswith("drillstring_control.nodes"):
        return ("drillstring_sim",)
    if module.startswith("drillstring_control"):
        return ("drillstring_sim", "drillstring_common.ros")
    if module.startswith("drillstring_sim.physics"):
        return ("drillstring_common.ros", "drillstring_sim.nodes", "drillstring_sim.bag",
                "drillstring_sim.cli", "drillstring_sim.maps", "drillstring_control.nodes")
    return ()


MODULES = _modules()


@pytest.mark.parametrize(("module", "path"), MODULES, ids=[m for m, _ in MODULES])
def test_imports_respect_the_layers(module, path):
    bad = [m for m in _imports(path) for f in _forbidden(module)
           if m == f or m.startswith(f + ".")]
    assert not bad, f"{module} imports {sorted(set(bad))} against the layers"


@pytest.mark.parametrize(("module", "path"), MODULES, ids=[m for m, _ in MODULES])
def test_no_private_module_of_another_package(module, path):
    own = module.split(".")
    bad = []
    for m in _imports(path):
        parts = m.split(".")
        for i, p in enumerate(parts):
            # a private module (or name) of another of the three packages
            if p.startswith("_") and not p.startswith("__") and parts[0] != own[0]:
                bad.append(m)
                break
    assert not bad, f"{module} imports private modules of other packages: {sorted(set(bad))}"


def test_the_checker_sees_a_violation(tmp_path):
    # the test above can fail: a module that imports upwards is caught
    f = tmp_path / "m.py"
    f.write_text("from drillstring_sim.simulate import simulate\nimport drillstring_sim.ros\n")
    assert _imports(f) == ["drillstring_sim.simulate", "drillstring_sim.simulate.simulate",
                           "drillstring_sim.ros"]
    assert "drillstring_sim" in _forbidden("drillstring_control.pd")
