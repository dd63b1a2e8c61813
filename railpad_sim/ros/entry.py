"""Running a node that finishes (sweep_node): rclpy's init context, the executor, signals and
the exit code, in one place."""
from __future__ import annotations

import signal
import sys

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ..errors import ConfigError, RailpadSimError
from ..sweep.report import EXIT_CONFIG, EXIT_FAILED, EXIT_INTERRUPTED
from .domain import init_rclpy, signalled


def _ignore_signals():
    """Once interrupted, a second SIGINT / SIGTERM must not cut the closing of the file short."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):
            pass


def make_executor():
    """rclpy's SingleThreadedExecutor. (The EventsExecutor would take fewer CPU cycles per
    received message, but Kilted's cannot deliver a message's ``MessageInfo``: a callback that
    asks for it, as the sample readers do to know the publisher, raises SystemError.)"""
    return SingleThreadedExecutor()


def run_to_the_end(name: str, make_node, args=None) -> int:
    """``with rclpy.init()``, make the node, ``node.start(executor)``, spin until
    ``node.complete``, and return ``node.finish()``: the exit code, also when interrupted
    (SIGINT / SIGTERM: ``finish(interrupted=True)``) or after an error (one line on stderr)."""
    init = init_rclpy(name, args, own_signals=True)
    if init is None:
        return EXIT_CONFIG
    with init:
        return _run(name, make_node)


def _run(name: str, make_node) -> int:
    node = None
    executor = make_executor()
    try:
        node = make_node()
        executor.add_node(node)
        node.start(executor)
        while not node.complete:
            executor.spin_once(timeout_sec=0.1)
        return node.finish()
    except (ConfigError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        if node is not None:
            node.finish()
        return EXIT_CONFIG
    except RailpadSimError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return (node.finish() if node is not None else EXIT_FAILED) or EXIT_FAILED
    except (KeyboardInterrupt, ExternalShutdownException):
        _ignore_signals()
        return node.finish(interrupted=True) if node is not None else EXIT_INTERRUPTED
    except BaseException:
        if node is not None and (not rclpy.ok() or signalled()):   # a signal mid-call
            _ignore_signals()
            return node.finish(interrupted=True)
        if node is not None:
            node.finish()
        raise
    finally:
        if node is not None:
            node.finish(interrupted=True)         # no-op unless something above escaped
            try:
                executor.shutdown(timeout_sec=0.5)
                node.destroy_node()
            except Exception:
                pass
