"""The ament_python wrappers under ``ros2/``: ``colcon build`` and what ``ros2 run`` needs.

A ROS 2 user clones the repository into a workspace's ``src/`` and runs ``colcon build``
(with or without ``--symlink-install``), then ``ros2 run drillstring_sim plant``. The build
tests do exactly that on a copy of the repository in a temporary workspace, with colcon from
PyPI (``colcon-core`` + ``colcon-ros``; no ROS 2 install is needed to build ament_python
packages), and check what ``ros2 run`` relies on: the ament index marker
``share/ament_index/resource_index/packages/<pkg>``, ``share/<pkg>/package.xml`` and an
executable ``lib/<pkg>/<exe>`` that starts and answers ``--help`` in the environment
``install/setup.sh`` sets up. They are skipped, with the reason, when colcon is not importable.

The static tests (links, manifests, entry points against ``pyproject.toml``) need no colcon.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import pytest

REPO = Path(__file__).resolve().parents[2]
WRAPPERS = REPO / "ros2"
PACKAGES = ("drillstring_common", "drillstring_control", "drillstring_sim")

#: (ROS package, executable, module) exactly as the wrappers' setup.py files declare them.
EXECUTABLES = (
    ("drillstring_sim", "console", "drillstring_sim.nodes.console"),
    ("drillstring_sim", "foxglove", "drillstring_sim.nodes.foxglove"),
    ("drillstring_sim", "observer", "drillstring_sim.nodes.observer"),
    ("drillstring_sim", "plant", "drillstring_sim.nodes.plant"),
    ("drillstring_sim", "record", "drillstring_sim.nodes.recorder"),
    ("drillstring_sim", "replay", "drillstring_sim.nodes.replay"),
    ("drillstring_sim", "wob", "drillstring_sim.nodes.wob"),
    ("drillstring_control", "controller", "drillstring_control.nodes.controller"),
)

COLCON_SKIP_REASON = (
    "colcon is not importable: pip install colcon-core colcon-ros (both from PyPI, into the "
    "same environment as the project, since the built scripts run with colcon's interpreter)"
)
#: One colcon build of two small pure-Python packages takes a few seconds here.
BUILD_TIMEOUT_S = 120
RUN_TIMEOUT_S = 30


# --- static checks (no colcon) --------------------------------------------------------------


def _manifest(pkg: str) -> ElementTree.Element:
    return ElementTree.parse(WRAPPERS / pkg / "package.xml").getroot()


def _pyproject() -> dict:
    try:
        import tomllib
    except ImportError:  # Python 3.10
        tomllib = pytest.importorskip("tomli", reason="reading pyproject.toml on 3.10 needs tomli")
    with open(REPO / "pyproject.toml", "rb") as f:
        return tomllib.load(f)


def _console_scripts(pkg: str) -> dict[str, str]:
    """``name -> module:function`` from the literal ``entry_points`` in the wrapper's setup.py."""
    tree = ast.parse((WRAPPERS / pkg / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            scripts = ast.literal_eval(node.value)["console_scripts"]
            return dict((part.strip() for part in spec.split("=", 1)) for spec in scripts)
    return {}  # a library package: no executables


@pytest.mark.parametrize("pkg", PACKAGES)
def test_wrapper_links_to_the_import_package_instead_of_copying_it(pkg):
    link = WRAPPERS / pkg / pkg
    assert link.is_symlink(), f"ros2/{pkg}/{pkg} must be a symlink to ../../{pkg}"
    assert os.readlink(link) == f"../../{pkg}", "relative, so it survives a clone or a copy"
    assert link.resolve() == (REPO / pkg).resolve()
    # no second copy of any module in the wrapper itself (links are not followed); launch
    # files are the wrapper's own (ROS 2 data, installed to share/)
    stray = [
        Path(d, f).relative_to(WRAPPERS)
        for d, _, files in os.walk(WRAPPERS / pkg)
        for f in files
        if f.endswith(".py") and f != "setup.py" and not f.endswith(".launch.py")
    ]
    assert stray == []


@pytest.mark.parametrize("pkg", PACKAGES)
def test_wrapper_has_what_colcon_and_ros2_run_need(pkg):
    root = WRAPPERS / pkg
    assert (root / "resource" / pkg).is_file(), "ament index marker source"
    cfg = (root / "setup.cfg").read_text(encoding="utf-8")
    # colcon's ament_python build puts scripts where `ros2 run` looks: <prefix>/lib/<pkg>/
    assert f"script_dir=$base/lib/{pkg}" in cfg
    assert f"install_scripts=$base/lib/{pkg}" in cfg


@pytest.mark.parametrize("pkg", PACKAGES)
def test_manifest_is_format_3_ament_python_at_the_project_version(pkg):
    m = _manifest(pkg)
    assert m.get("format") == "3"
    assert m.findtext("name") == pkg
    assert m.findtext("export/build_type") == "ament_python"
    assert m.findtext("version") == _pyproject()["project"]["version"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_executables_match_the_pip_console_scripts(pkg):
    # `ros2 run drillstring_sim plant` and pip's `drillstring-plant` start the same main()
    pip_scripts = _pyproject()["project"]["scripts"]
    declared = _console_scripts(pkg)
    expected = {exe: module for p, exe, module in EXECUTABLES if p == pkg}
    assert {exe: target.split(":")[0] for exe, target in declared.items()} == expected
    for exe, target in declared.items():
        assert pip_scripts[f"drillstring-{exe}"] == target


#: What an import of the code needs from a ROS 2 install, as package.xml keys: ROS packages,
#: and Python libraries by their rosdep keys (rosdistro's rosdep/python.yaml).
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "tqdm": "python3-tqdm",
    "matplotlib": "python3-matplotlib", "rclpy": "rclpy", "rcl_interfaces": "rcl_interfaces",
    "launch": "launch", "launch_ros": "launch_ros", "ament_index_python": "ament_index_python",
    "rosidl_runtime_py": "rosidl_runtime_py",
}
#: Libraries rosdep has no key for: pip installs them (ros2/python_deps.py; lz4 and dask are
#: optional extras), so no package.xml entry; typing_extensions is read by type checkers only.
#: foxglove (foxglove-sdk) has no key, and the live views need websockets >= 14 (its asyncio
#: API), newer than the distributions' python3-websockets. The ROS message packages the rclpy
#: backend imports are checked separately.
PIP_ONLY = {"mcap", "rosbags", "cyclonedds", "zstandard", "lz4", "dask", "typing_extensions",
            "foxglove", "websockets"}
PROJECT = set(PACKAGES)


def _imports(paths: list[Path]) -> set[str]:
    """Top-level modules every ``import`` in the files names (function-level ones too)."""
    found: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found


def _code_of(pkg: str) -> list[Path]:
    files = sorted((REPO / pkg).rglob("*.py"))
    if pkg == "drillstring_sim":
        files += sorted((WRAPPERS / pkg / "launch").glob("*.py"))
    return files


def _exec_depends(pkg: str) -> set[str]:
    return {e.text for e in _manifest(pkg).iter("exec_depend")}


#: The project's packages each may import, lowest first (tests/test_layers.py checks the
#: modules themselves); the launch file starts drillstring_control's controller.
PROJECT_DEPENDS = {
    "drillstring_common": set(),
    "drillstring_control": {"drillstring_common"},
    "drillstring_sim": {"drillstring_common", "drillstring_control"},
}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_manifest_declares_what_the_code_imports(pkg):
    imported = _imports(_code_of(pkg))
    third_party = imported - set(sys.stdlib_module_names) - PROJECT - {"__future__"}
    unknown = third_party - set(ROSDEP_KEYS) - PIP_ONLY
    assert not unknown, f"{pkg} imports {unknown}: give each a rosdep key or list it as pip-only"
    needed = {ROSDEP_KEYS[m] for m in third_party & set(ROSDEP_KEYS)}
    needed |= (imported & PROJECT) - {pkg}
    assert (imported & PROJECT) - {pkg} <= PROJECT_DEPENDS[pkg], f"{pkg} imports above its layer"
    missing = needed - _exec_depends(pkg)
    assert not missing, f"ros2/{pkg}/package.xml lacks exec_depend {sorted(missing)}"
    # and declares nothing of the project it does not import
    assert _exec_depends(pkg) & PROJECT <= needed | PROJECT_DEPENDS[pkg]


def test_manifest_declares_the_message_packages_the_rclpy_backend_loads():
    from drillstring_common.ros.typesupport import RIG_TYPES

    # rmw_dds_common's graph message is the DDS backend's own business (no ROS install)
    packages = {t.split("/")[0] for t in RIG_TYPES} - {"rmw_dds_common"}
    assert packages | {"builtin_interfaces"} <= _exec_depends("drillstring_common")


# --- colcon builds --------------------------------------------------------------------------


def _repo_files() -> list[str]:
    """Files a clone would have, plus new not-yet-committed ones; never .git, venvs, caches."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=REPO,
            capture_output=True,
            check=True,
            timeout=30,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        out = b""
    files = [f for f in out.decode().split("\0") if f]
    if files:
        return files
    # not a git checkout: walk the tree, keeping symlinks as links
    skip = {".git", ".ci-venv", ".venv", "venv", ".tox", "out", "build", "dist", "install", "log"}
    skip |= {"__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis"}
    found = []
    for d, dirs, names in os.walk(REPO):
        dirs[:] = [x for x in dirs if x not in skip and not x.endswith(".egg-info")]
        found += [os.path.join(d, x) for x in dirs if os.path.islink(os.path.join(d, x))]
        found += [os.path.join(d, x) for x in names]
    return [os.path.relpath(p, REPO) for p in found]


def _copy_repo(dest: Path) -> None:
    for rel in _repo_files():
        src, dst = REPO / rel, dest / rel
        if not os.path.lexists(src):  # tracked but deleted in the work tree
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():  # the wrappers' links are relative: keep them links
            os.symlink(os.readlink(src), dst)
        else:
            shutil.copy2(src, dst)


@dataclass(frozen=True)
class Build:
    workspace: Path
    install: Path
    #: the environment after `. install/setup.sh` (what `source install/setup.bash` gives)
    env: dict[str, str]


def _colcon(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    # colcon runs setup.py with its own interpreter and the scripts it installs get that
    # interpreter in their #! line, so run it as sys.executable: the one with numpy & co.
    main = "import sys; from colcon_core.command import main; sys.exit(main(argv=sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", main, *args],
        check=False,
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=BUILD_TIMEOUT_S,
    )


def _sourced_env(setup_sh: Path, base: dict[str, str]) -> dict[str, str]:
    out = subprocess.run(
        ["sh", "-c", '. "$1" >/dev/null && env -0', "sh", str(setup_sh)],
        env=base,
        capture_output=True,
        check=True,
        timeout=RUN_TIMEOUT_S,
    ).stdout
    return dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    pytest.importorskip("colcon_core", reason=COLCON_SKIP_REASON)
    pytest.importorskip("colcon_ros", reason=COLCON_SKIP_REASON + "; colcon-ros is missing")
    ws = tmp_path_factory.mktemp("colcon_ws")
    _copy_repo(ws / "src" / "drillstring-rig")
    return ws


@pytest.fixture(scope="module", params=[False, True], ids=["install", "symlink-install"])
def build(request, workspace) -> Build:
    symlink = request.param
    tag = "symlink" if symlink else "copy"
    env = dict(os.environ)
    env["COLCON_HOME"] = str(workspace / "colcon_home")  # no user defaults.yaml/mixins
    for var in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "COLCON_DEFAULTS_FILE"):
        env.pop(var, None)  # no underlay a developer happened to have sourced
    args = [
        "--log-base",
        str(workspace / f"log-{tag}"),
        "build",
        "--base-paths",
        "src",
        "--build-base",
        f"build-{tag}",
        "--install-base",
        f"install-{tag}",
        "--event-handlers",
        "console_direct-",
        "console_start_end-",
    ]
    if symlink:
        args.append("--symlink-install")
    done = _colcon(args, workspace, env)
    assert done.returncode == 0, f"colcon {' '.join(args)} failed:\n{done.stdout}\n{done.stderr}"
    # colcon-ros falls back to installing the marker and package.xml itself, with a warning,
    # when setup.py's data_files miss them; that fallback is due to go, so insist on ours
    assert "doesn't explicitly install" not in done.stdout + done.stderr, done.stderr
    install = workspace / f"install-{tag}"
    for pkg in PACKAGES:  # both found (a root setup.py would have hidden them) and built
        assert (install / pkg).is_dir(), f"colcon did not build {pkg}:\n{done.stderr}"
    return Build(workspace, install, _sourced_env(install / "setup.sh", env))


def _ros2_run_lookup(env: dict[str, str], pkg: str, exe: str) -> Path:
    """Where `ros2 run pkg exe` would start from: ros2run's lookup, without ROS installed.

    ros2pkg finds the first prefix on AMENT_PREFIX_PATH holding the ament index marker;
    ros2run then takes the executable files named ``exe`` under ``<prefix>/lib/<pkg>/``.
    """
    for prefix in filter(None, env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share/ament_index/resource_index/packages" / pkg).is_file():
            found = [
                Path(d) / f
                for d, _, files in os.walk(Path(prefix) / "lib" / pkg)
                for f in files
                if f == exe and os.access(Path(d) / f, os.X_OK)
            ]
            assert len(found) == 1, f"ros2 run {pkg} {exe} would find {found}"
            return found[0]
    raise AssertionError(f"no prefix on AMENT_PREFIX_PATH has the marker for {pkg}")


@pytest.mark.slow
@pytest.mark.parametrize("pkg", PACKAGES)
def test_build_installs_ament_index_marker_and_manifest(build, pkg):
    prefix = build.install / pkg
    assert (prefix / "share/ament_index/resource_index/packages" / pkg).is_file()
    manifest = prefix / "share" / pkg / "package.xml"
    assert manifest.read_bytes() == (WRAPPERS / pkg / "package.xml").read_bytes()
    assert str(prefix) in build.env["AMENT_PREFIX_PATH"].split(os.pathsep)
    # the import package is reachable the way setup.sh arranges it
    site = sorted((prefix / "lib").glob("python3.*/site-packages"))
    assert len(site) == 1 and str(site[0]) in build.env["PYTHONPATH"].split(os.pathsep)


@pytest.mark.slow
def test_build_installs_parameter_files(build):
    share = build.install / "drillstring_sim/share/drillstring_sim/config"
    assert (share / "paper.yaml").read_bytes() == (REPO / "config/paper.yaml").read_bytes()
    assert sorted(p.name for p in (share / "scenarios").glob("*.yaml")) == sorted(
        p.name for p in (REPO / "config/scenarios").glob("*.yaml")
    )
    for sub in ("wells", "wells/scenarios"):  # the distributed-string presets
        assert sorted(p.name for p in (share / sub).glob("*.yaml")) == sorted(
            p.name for p in (REPO / "config" / sub).glob("*.yaml")
        )


@pytest.mark.slow
def test_build_installs_the_console_page(build):
    # the console serves its page and vendored uPlot from the installed package (no network),
    # found as the server finds it: importlib.resources, with the workspace's environment
    here = REPO / "drillstring_sim/nodes/console_static"
    shipped = sorted(p.relative_to(here).as_posix() for p in here.rglob("*") if p.is_file())
    assert "vendor/uplot/uPlot.iife.min.js" in shipped and "index.html" in shipped
    code = ("import hashlib, json, sys; from drillstring_sim.nodes._console_server import STATIC; "
            "print(json.dumps([str(STATIC), {n: hashlib.sha256(STATIC.joinpath(*n.split('/'))"
            ".read_bytes()).hexdigest() for n in sys.argv[1:]}]))")
    done = subprocess.run([sys.executable, "-c", code, *shipped], check=False,
                          cwd=build.workspace, env=build.env, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    where, digests = json.loads(done.stdout)
    assert Path(where).resolve().is_relative_to(build.workspace.resolve()), where
    assert digests == {n: hashlib.sha256((here / n).read_bytes()).hexdigest() for n in shipped}


@pytest.mark.slow
@pytest.mark.parametrize(("pkg", "exe", "module"), EXECUTABLES, ids=[e[1] for e in EXECUTABLES])
def test_build_installs_executable_where_ros2_run_looks(build, pkg, exe, module):
    path = _ros2_run_lookup(build.env, pkg, exe)
    assert path == build.install / pkg / "lib" / pkg / exe


@pytest.mark.slow
@pytest.mark.parametrize(("pkg", "exe", "module"), EXECUTABLES, ids=[e[1] for e in EXECUTABLES])
def test_executable_starts_and_answers_help(build, pkg, exe, module):
    source = build.workspace / "src/drillstring-rig" / (module.replace(".", "/") + ".py")
    if not source.is_file():
        pytest.skip(f"{module} is not in the repository yet ({source.name} missing)")
    path = _ros2_run_lookup(build.env, pkg, exe)
    done = subprocess.run(
        [str(path), "--help"],  # what ros2run's run_executable does with `ros2 run ... --help`
        check=False,
        cwd=build.workspace,
        env=build.env,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
    )
    assert done.returncode == 0, f"{path} --help:\n{done.stdout}\n{done.stderr}"
    assert "usage" in done.stdout.lower()
    # The module must come from the workspace, not from a pip install of the repository that
    # happens to be in the same interpreter (whichever comes first on sys.path would win
    # silently). cwd: `-c` puts the working directory first on sys.path.
    where = subprocess.run(
        [sys.executable, "-c", f"import {module} as m; print(m.__file__)"],
        cwd=build.workspace,
        env=build.env,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=True,
    ).stdout.strip()
    assert Path(where).resolve().is_relative_to(build.workspace.resolve()), where
