"""Running a node: one that finishes (sweep_node: :func:`run_to_the_end`) or one that runs until
it is stopped (track_node: :func:`run_until_shutdown`); rclpy's init context, the executor,
signals and the exit code, in one place."""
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


def run_until_shutdown(name: str, make_node, args=None) -> int:
    """``with rclpy.init()``, make the node and spin it until SIGINT / SIGTERM (or, where the
    node has ``finished``, a future, until it is done: a lifecycle node's shutdown); 0 then,
    also when a signal lands mid-callback or while starting up; 1 after one line on stderr
    for a configuration the node refuses. One executor thread (callbacks) beside the node's
    stepping thread (chunks): ``node.stepping`` is stopped before the node is destroyed."""
    init = init_rclpy(name, args, own_signals=True)
    if init is None:
        return 1
    with init:
        try:
            node = make_node()
        except RailpadSimError as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 1
        except (KeyboardInterrupt, ExternalShutdownException):   # a signal while starting up
            return 0
        except Exception:
            if rclpy.ok() and not signalled():
                raise
            return 0        # a signal while starting up, landed mid-call
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            finished = getattr(node, "finished", None)
            if finished is None:
                executor.spin()
            else:
                executor.spin_until_future_complete(finished)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            if rclpy.ok() and not signalled():  # a real error, not a call cut short by a signal
                raise
        finally:
            _ignore_signals()           # a second signal: no cut-short close
            node.stepping.stop()
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        return 0
