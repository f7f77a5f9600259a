"""ROS logging for the rig's nodes: ``/rosout``, the ROS console format and the log file.

A node's Python logger (named by :func:`logger_name`, e.g. ``drillstring.drillstring_plant``,
as rcl names a node's logger) gets the handlers rcl would give it, switched by the
``--ros-args`` logging flags (:class:`~drillstring_common.ros.ros_args.RosArgs`):

- stdout logs (to stderr, as rcutils does): ``[INFO] [1797340567.045861945] [name]: message``;
- rosout logs: ``rcl_interfaces/msg/Log`` on ``/rosout`` (:class:`RosoutHandler`);
- external-lib logs: a file ``<ROS_LOG_DIR>/<--log-file-name or program>_<pid>_<ms>.log``
  (``ROS_LOG_DIR``, else ``$ROS_HOME/log``, else ``~/.ros/log``), as rcl_logging_spdlog writes.

``--log-level`` sets the level (default INFO). The rclpy backend gets all of this from rclpy
itself; there :class:`RclpyLogHandler` hands the records to the node's rclpy logger.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Any

#: Python logging level -> ROS severity name (rcutils) and ``rcl_interfaces/Log`` level byte.
SEVERITIES = ((50, "FATAL"), (40, "ERROR"), (30, "WARN"), (20, "INFO"), (10, "DEBUG"))


def severity(levelno: int) -> tuple[str, int]:
    """(ROS severity name, Log level byte) of a Python level: they share the numbers."""
    for number, name in SEVERITIES:
        if levelno >= number:
            return name, number
    return "DEBUG", 10


def logger_name(namespace: str, node_name: str) -> str:
    """The rcl logger name of a node: the namespace's tokens and the name joined by dots.

    >>> logger_name("/drillstring", "drillstring_plant"), logger_name("/", "plant")
    ('drillstring.drillstring_plant', 'plant')
    """
    return ".".join([t for t in namespace.split("/") if t] + [node_name])


class RosFormatter(logging.Formatter):
    """rcutils' default console format, ``[SEVERITY] [seconds.nanoseconds] [logger]: message``."""

    def format(self, record: logging.LogRecord) -> str:
        name, _ = severity(record.levelno)
        stamp_ns = getattr(record, "ros_stamp_ns", None) or round(record.created * 1e9)
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        text = f"[{name}] [{sec}.{nsec:09d}] [{record.name}]: {record.getMessage()}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


class RosoutHandler(logging.Handler):
    """Publishes every record as ``rcl_interfaces/msg/Log`` on ``/rosout``.

    Parameters
    ----------
    publisher : Publisher
        A ``rcl_interfaces/msg/Log`` publisher on ``/rosout`` (QoS ``qos.ROSOUT``).
    now_ns : callable, optional
        The node's clock (ns); default the system clock, as rcl stamps logs.
    """

    def __init__(self, publisher: Any, now_ns: Any = time.time_ns) -> None:
        super().__init__()
        from drillstring_common.ros import msgs

        self._msgs = msgs
        self._pub = publisher
        self._now_ns = now_ns

    def emit(self, record: logging.LogRecord) -> None:
        m = self._msgs
        try:
            self._pub.publish(m.Log(
                stamp=m.stamp_from_ns(self._now_ns()), level=severity(record.levelno)[1],
                name=record.name, msg=record.getMessage(), file=record.pathname,
                function=record.funcName or "", line=max(0, record.lineno or 0)))
        except Exception:  # noqa: BLE001 (a closing transport must not turn a log line into a crash)
            self.handleError(record)


class RclpyLogHandler(logging.Handler):
    """Hands records to an rclpy node's logger, which prints them and publishes ``/rosout``
    according to rclpy's own settings (the same ``--ros-args`` flags)."""

    def __init__(self, rclpy_logger: Any) -> None:
        super().__init__()
        self._logger = rclpy_logger

    def emit(self, record: logging.LogRecord) -> None:
        # rclpy pins a severity to each call site (a second severity from the same line is
        # an error): one line per severity
        text, log, level = record.getMessage(), self._logger, severity(record.levelno)[1]
        try:
            if level >= 50:
                log.fatal(text)
            elif level >= 40:
                log.error(text)
            elif level >= 30:
                log.warning(text)
            elif level >= 20:
                log.info(text)
            else:
                log.debug(text)
        except Exception:  # noqa: BLE001 (logging reports its own failures: handleError)
            self.handleError(record)


def log_dir() -> Path:
    """Where ROS writes log files: ``ROS_LOG_DIR``, ``$ROS_HOME/log`` or ``~/.ros/log``."""
    if os.environ.get("ROS_LOG_DIR"):
        return Path(os.environ["ROS_LOG_DIR"]).expanduser()
    home = os.environ.get("ROS_HOME")
    return (Path(home).expanduser() if home else Path.home() / ".ros") / "log"


def log_file(prefix: str) -> Path:
    """``<log dir>/<prefix>_<pid>_<ms since the epoch>.log`` (rcl_logging_spdlog's name)."""
    return log_dir() / f"{prefix}_{os.getpid()}_{time.time_ns() // 1_000_000}.log"
