"""ament_python wrapper for the ``drillstring_common`` import package (``colcon build``).

The code lives once, at the repository root; ``drillstring_common`` here is a symlink to it.
``pip install`` users go through the root ``pyproject.toml`` instead. See
``ros2/drillstring_sim/setup.py`` for why the paths are relative.
"""

import os
from xml.etree import ElementTree

from setuptools import find_namespace_packages, setup

PACKAGE = "drillstring_common"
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
    packages=find_namespace_packages(
        include=[PACKAGE, PACKAGE + ".*"], exclude=["*.__pycache__", "*.__pycache__.*"]
    ),
    package_data={"": ["py.typed", "*.xml", "*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    python_requires=">=3.10",
    zip_safe=False,
)
