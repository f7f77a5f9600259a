"""Print the project's Python dependencies, one per line, from the repository's pyproject.toml.

For a colcon workspace next to ROS 2 Jazzy: rosdep has no keys for some of them (mcap,
rosbags, the cyclonedds Python binding), so pip installs the list into the workspace's venv,
which must not hold the project itself (colcon installs that):

    pip install -r <(python3 src/drillstring-rig/ros2/python_deps.py)
"""

import sys
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    sys.exit("python_deps.py needs Python 3.11 or newer (tomllib)")

with open(Path(__file__).resolve().parents[1] / "pyproject.toml", "rb") as f:
    print("\n".join(tomllib.load(f)["project"]["dependencies"]))
