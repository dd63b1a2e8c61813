"""Log lines at the cost of the rcutils call alone, for lines a node writes many times a second.

rclpy's ``RcutilsLogger.log`` looks up its caller on every call (``inspect.getframeinfo``, which
reads and stats source files): about 2 ms per line here, more than a whole sweep point's
bookkeeping. :func:`log` passes this module's own location instead and calls the same rcutils
function rclpy ends in: same format, same console and ``/rosout`` output, same severity
filtering. Where that function is not found (another rclpy), it falls back to the logger.
"""
from __future__ import annotations

import sys

from rclpy.logging import LoggingSeverity

from railpad_sim.io.private_api import rcutils_log_function

DEBUG, INFO, WARN, ERROR = (LoggingSeverity.DEBUG, LoggingSeverity.INFO, LoggingSeverity.WARN,
                             LoggingSeverity.ERROR)
_rcutils_log = rcutils_log_function()
_direct = _rcutils_log is not None


def log(logger, severity: LoggingSeverity, text: str) -> None:
    """``logger.debug / info / warning / error(text)`` (by ``severity``: DEBUG, INFO, WARN or
    ERROR) without the caller lookup."""
    global _direct
    if not logger.is_enabled_for(severity):
        return
    if _direct:
        try:
            _rcutils_log(severity, logger.name, text, "log", __file__, 0)
            return
        except TypeError:              # another signature: use the logger from now on
            _direct = False
    # rclpy refuses a call site whose severity changes: one call site per severity
    if severity == ERROR:
        logger.error(text)
    elif severity == WARN:
        logger.warning(text)
    elif severity == DEBUG:
        logger.debug(text)
    else:
        logger.info(text)


def log_or_print(node, severity: int, text: str) -> None:
    """:func:`log` through ``node``'s logger while its context is up; after a signal has shut
    it down (a node's closing report) on stderr in the same form (DEBUG lines dropped)."""
    severity = LoggingSeverity(severity)
    if node.context.ok():
        try:
            return log(node.get_logger(), severity, text)
        except Exception:
            pass
    if severity != DEBUG:
        print(f"[{severity.name}] [{node.get_name()}]: {text}", file=sys.stderr, flush=True)
