"""ament_python wrapper for the ``drillstring_sim`` import package (``colcon build``).

The code lives once, at the repository root; ``drillstring_sim`` and ``config`` here are
symlinks to it. ``pip install`` users go through the root ``pyproject.toml`` instead. colcon
runs this file with the working directory set to this folder (or, for ``--symlink-install``,
to a build folder holding symlinks to the same entries), so every path below is relative.
"""

import os
from glob import glob
from xml.etree import ElementTree

from setuptools import find_namespace_packages, setup

PACKAGE = "drillstring_sim"
# realpath: under --symlink-install this file is a symlink in colcon's build folder.
_HERE = os.path.dirname(os.path.realpath(__file__))
_MANIFEST = ElementTree.parse(os.path.join(_HERE, "package.xml")).getroot()

setup(
    name=PACKAGE,
    version=_MANIFEST.findtext("version"),
    description=" ".join(_MANIFEST.findtext("description").split()),
    license=_MANIFEST.findtext("license"),
    maintainer=_MANIFEST.findtext("maintainer"),
    maintainer_email=_MANIFEST.find("maintainer").get("email"),
    # namespace discovery, as pyproject.toml's packages.find does: a folder without an
    # __init__.py (e.g. a folder of data files) is still found
    packages=find_namespace_packages(
        include=[PACKAGE, PACKAGE + ".*"], exclude=["*.__pycache__", "*.__pycache__.*"]
    ),
    # the same package data as pyproject.toml's [tool.setuptools.package-data]
    package_data={"": ["py.typed", "*.xml", "*.yaml"],
                  "drillstring_sim.nodes": ["console_static/*.html", "console_static/*.js",
                                            "console_static/*.css",
                                            "console_static/vendor/uplot/*"]},
    data_files=[
        # ament index marker: what `ros2 run` / `ros2 pkg` look for under share/
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # parameter files, for `--ros-args --params-file $(ros2 pkg prefix ...)/share/...`
        ("share/" + PACKAGE + "/config", ["config/paper.yaml"]),
        ("share/" + PACKAGE + "/config/scenarios", sorted(glob("config/scenarios/*.yaml"))),
        # distributed-string well presets and their scenarios (drillstring-observer WELL)
        ("share/" + PACKAGE + "/config/wells", sorted(glob("config/wells/*.yaml"))),
        ("share/" + PACKAGE + "/config/wells/scenarios",
         sorted(glob("config/wells/scenarios/*.yaml"))),
        # `ros2 launch drillstring_sim rig.launch.py`
        ("share/" + PACKAGE + "/launch", ["launch/rig.launch.py"]),
    ],
    python_requires=">=3.10",
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "console = drillstring_sim.nodes.console:main",
            "foxglove = drillstring_sim.nodes.foxglove:main",
            "observer = drillstring_sim.nodes.observer:main",
            "plant = drillstring_sim.nodes.plant:main",
            "record = drillstring_sim.nodes.recorder:main",
            "replay = drillstring_sim.nodes.replay:main",
            "wob = drillstring_sim.nodes.wob:main",
        ],
    },
)
