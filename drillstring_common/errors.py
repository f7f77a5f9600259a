"""The project's exception tree.

Every class also subclasses the matching built-in, so callers that only know
``ValueError`` or ``OSError`` still catch them. Messages name the offending
key, the value and the rule it broke.
"""

from __future__ import annotations


class DrillStringError(Exception):
    """Base of every error this project raises on purpose."""


class ParameterError(DrillStringError, ValueError):
    """A physical or controller parameter is invalid (wrong type, NaN, out of range)."""


class ConfigError(DrillStringError, ValueError):
    """A configuration or scenario file is malformed, has unknown keys or bad values."""


class UnknownNameError(DrillStringError, KeyError):
    """A name looked up in a registry (friction law, controller, integrator) does not exist."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0]) if self.args else ""


class IntegrationError(DrillStringError, RuntimeError):
    """The hybrid integrator could not advance (e.g. event location failed)."""


class TransportError(DrillStringError, RuntimeError):
    """The ROS 2 / DDS transport could not be set up or used."""


class BagError(DrillStringError, OSError):
    """A bag (MCAP) file could not be written or read."""


class StartupError(DrillStringError, ValueError):
    """A node cannot start: bad parameter, file or argument (exit status 2)."""


class NodeFailed(DrillStringError, RuntimeError):
    """A node of the rig could not start or failed (the launcher's children)."""


class BagRecoveryWarning(UserWarning):
    """A bag had no usable summary (truncated recording); part of it may have been dropped."""
