"""The memory budget of one run's outputs: every option that sizes an allocation is checked
here, before the work, against :func:`budget_bytes` (one-line ConfigError naming the option,
the bytes it would take and the limit)."""
from __future__ import annotations

import os

from railpad_sim.errors import ConfigError

#: the fixed cap (bytes): a run's outputs stay far below what a shared machine holds
CAP_BYTES = 1 << 30
#: the share of the machine's physical memory one run may take, if less than the cap
MEMORY_FRACTION = 0.25
#: peak bytes per wheel of a pass's look-ahead tables (rows, weights, roughness at 2048 steps
#: and their temporaries; 2.1 GB measured for 1001 wheels)
PASS_BYTES_PER_WHEEL = 2_100_000


def physical_bytes() -> int | None:
    """The machine's physical memory (bytes), None if not known."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def budget_bytes() -> int:
    """The most one run's outputs may allocate (bytes): :data:`CAP_BYTES`, or
    :data:`MEMORY_FRACTION` of the physical memory if that is less."""
    phys = physical_bytes()
    return CAP_BYTES if phys is None else min(CAP_BYTES, int(MEMORY_FRACTION * phys))


def _size(n: float) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


def check(field: str, value, nbytes: float, what: str) -> None:
    """Raise ConfigError naming ``field`` = ``value`` if ``nbytes`` (what ``what`` would
    allocate) exceeds :func:`budget_bytes`."""
    limit = budget_bytes()
    if nbytes > limit:
        raise ConfigError(field, value, f"{what} would take {_size(nbytes)}: at most "
                          f"{_size(limit)} (the memory budget)")


def rows_bytes(rows: int, columns: int) -> float:
    """Bytes of ``rows`` x ``columns`` float64 samples, kept twice (gathered, then joined or
    written)."""
    return 2.0 * 8.0 * float(rows) * float(columns)
