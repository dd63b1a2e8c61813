"""numba, if it is there: availability, the one ``jit`` decorator of the compiled kernels.

numba is optional. Without it (or with ``RAILPAD_SIM_NO_JIT=1``, or numba's own
``NUMBA_DISABLE_JIT=1``) :data:`AVAILABLE` is False and :data:`REASON` says why; the modules
with compiled kernels then run their numpy or plain-Python paths.
"""
from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable
from types import ModuleType

AVAILABLE = False
REASON = ""
numba: ModuleType | None = None     # the module where it imports
if os.environ.get("RAILPAD_SIM_NO_JIT", "").strip() not in ("", "0"):
    REASON = "RAILPAD_SIM_NO_JIT is set"
else:
    try:
        import numba as _numba
        from numba import njit
    except Exception as exc:  # ImportError, or a broken llvmlite
        REASON = f"numba cannot be imported: {exc}"
    else:
        numba = _numba
        if numba.config.DISABLE_JIT:
            REASON = "NUMBA_DISABLE_JIT is set"
        else:
            AVAILABLE = True

_warned: set[str] = set()


def warn_once(reason: str, stacklevel: int = 3) -> None:
    """One warning per process (per distinct reason) that the plain stepper is used instead."""
    if reason in _warned:
        return
    _warned.add(reason)
    warnings.warn(f"compiled stepper unavailable ({reason}); using the plain stepper",
                  RuntimeWarning, stacklevel=stacklevel)


if AVAILABLE:
    def jit(contract=True, **options):
        """``njit(cache=True, fastmath={"contract"})``: a multiply and the add that uses it may
        be fused into one FMA (one rounding instead of two; 15-25 % off a one-case step here, as
        the triangular recurrences wait on each other's results), nothing else of fast-math (no
        reassociation, NaN and infinity kept). ``contract=False`` for the batched kernel, whose
        vectorised column loops gain nothing from it. Without the on-disk cache where numba finds no
        writable cache directory (it refuses ``cache=True`` then), compiling once per process."""
        def decorate(func):
            fastmath = {"contract"} if contract else False
            try:
                return njit(cache=True, fastmath=fastmath, **options)(func)
            except RuntimeError:    # "cannot cache function ...: no locator available"
                return njit(cache=False, fastmath=fastmath, **options)(func)
        return decorate
else:
    def jit(contract=True, **options):
        """Unavailable: callers define their kernels only ``if AVAILABLE``."""
        raise RuntimeError(f"numba is unavailable: {REASON}")


if AVAILABLE:
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def f64_bits(typingctx, x):
        """The IEEE 754 bits of a float64 as an int64 (one LLVM bitcast: vectorises)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.int64))
        return _types.int64(_types.float64), codegen

    @_intrinsic
    def bits_f64(typingctx, x):
        """The float64 whose IEEE 754 bits are the int64 ``x`` (one LLVM bitcast)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.float64))
        return _types.float64(_types.int64), codegen


class _Compiles:
    """What :func:`on_first_compile` yields: true once a kernel compiled inside its block."""

    def __init__(self):
        self.seen = False

    def __bool__(self) -> bool:
        return self.seen


@contextlib.contextmanager
def on_first_compile(callback: Callable[[], object]):
    """Within the block, ``callback()`` once, as the first real compile starts (numba's
    ``numba:compile`` event: a kernel not found in the disk cache; a cache load sends none).
    Yields an object that is true once a compile started. Without numba, nothing happens."""
    seen = _Compiles()
    if numba is None:
        yield seen
        return
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev):
            if not seen.seen:
                seen.seen = True
                callback()

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", _Listener()):
        yield seen
