"""Controllers for the drill-string rig: pure objects, measurement and time in, torque out.

Laws by name in :mod:`drillstring_control.registry`; the controller node in
:mod:`drillstring_control.nodes.controller`.
"""

from drillstring_control.base import Controller, LawParameter
from drillstring_control.constant import ConstantTorque
from drillstring_control.pd import PDController, PDGains

__all__ = ["ConstantTorque", "Controller", "LawParameter", "PDController", "PDGains"]
