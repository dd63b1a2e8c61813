"""The one module where railpad_sim uses private APIs of its dependencies, each behind a
function with a fallback or a clear error, so that a new release breaks one place only.

- ``mcap_ros2._dynamic.serialize_dynamic`` (CDR encoders built from ``ros2msg`` text; the
  recorder's only way to write a message it did not receive as bytes): mcap-ros2-support is
  pinned to the releases that have it (``MCAP_ROS2_SUPPORTED``, in setup.py and
  requirements.txt); another release is an error naming the installed and the supported ones.
- ``rclpy.impl.implementation_singleton`` (rcutils' log call without rclpy's per-call caller
  lookup, :mod:`railpad_sim.ros.logs`): ``None`` where absent, the logger is used then.

The releases these were tested on are pinned in ``constraints.txt`` (used by ``make install``
and CI); :data:`PINNED` names the distributions it must pin.

Nothing here imports rclpy at import time: the ROS-free core (recording) uses this module.
"""
from __future__ import annotations

#: the mcap-ros2-support releases whose private ``_dynamic`` module this package was tested on
MCAP_ROS2_SUPPORTED = ">=0.5,<0.7"
#: the distributions whose private APIs are used here: constraints.txt pins each
PINNED = ("mcap-ros2-support", "ros-rclpy")


def mcap_serializer(msg_type: str, definition: str):
    """A function ``encode(dict) -> bytes`` (CDR) for ``msg_type`` from its ``ros2msg``
    ``definition``. Raises ImportError naming the installed and supported mcap-ros2-support
    when its private encoder is not there; the parser's own errors pass through."""
    try:
        from mcap_ros2._dynamic import serialize_dynamic
    except ImportError as exc:
        try:
            from mcap_ros2 import __version__ as version
        except ImportError:
            version = "none"
        raise ImportError(f"mcap-ros2-support {version} has no mcap_ros2._dynamic "
                          f"({exc}); railpad_sim needs mcap-ros2-support"
                          f"{MCAP_ROS2_SUPPORTED}") from None
    return serialize_dynamic(msg_type, definition)[msg_type]


def rcutils_log_function():
    """rclpy's C ``rclpy_logging_rcutils_log`` (severity, name, message, function, file,
    line), or None where this rclpy has no such function."""
    try:
        from rclpy.impl.implementation_singleton import rclpy_implementation as impl
    except ImportError:
        return None
    return getattr(impl, "rclpy_logging_rcutils_log", None)
