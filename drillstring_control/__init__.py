"""Controllers for the drill-string rig: pure objects, measurement and time in, torque out."""

from drillstring_control.base import CONTROLLERS, Controller, get_controller_class
from drillstring_control.constant import ConstantTorque
from drillstring_control.pd import PDController, PDGains

__all__ = [
    "CONTROLLERS",
    "ConstantTorque",
    "Controller",
    "PDController",
    "PDGains",
    "get_controller_class",
]
