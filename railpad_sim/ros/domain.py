"""Starting a node: discovery confined (:func:`railpad_sim.ros.default_environment`), its
sockets kept on loopback under LOCALHOST (:func:`railpad_sim.ros.confine_transports`), the
``--params-file`` arguments checked and rclpy started, with one-line errors."""
from __future__ import annotations

import signal
import sys

from railpad_sim.io.config import check_params_files

from . import confine_transports, default_environment

_signalled = False


def _interrupt(signum, frame):
    global _signalled
    _signalled = True
    raise KeyboardInterrupt


def signalled() -> bool:
    """A SIGINT / SIGTERM reached the handler of ``init_rclpy(own_signals=True)``: an exception
    after it may be its KeyboardInterrupt turned into another type by the extension call it
    landed in (pybind11 in rclpy's deserialisation reports "Unable to convert function return
    value to a Python type"), so callers treat it as the interruption."""
    return _signalled


def init_rclpy(node: str, args=None, own_signals: bool = False):
    """Check the ``--params-file`` arguments, confine discovery and ``rclpy.init``: rclpy's
    init context manager (``with init_rclpy(...):``, the ros2/demos idiom, shuts rclpy down at
    the end), or None after one line on stderr when any of it fails (a file rcl could not
    parse, say). ``own_signals``: rclpy installs no signal handler; SIGINT and SIGTERM raise
    KeyboardInterrupt in the main thread instead, so that the node closes its worker threads
    before the context goes down (rclpy's handler shuts the context down at once, under a
    thread still waiting on it)."""

    import rclpy
    from rclpy.signals import SignalHandlerOptions


    try:
        check_params_files(sys.argv if args is None else args)
        default_environment()
        confine_transports()
        if not own_signals:
            return rclpy.init(args=args)
        init = rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _interrupt)
        return init
    except Exception as exc:
        print(f"{node}: error: {exc}", file=sys.stderr)
        return None
