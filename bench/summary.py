#!/usr/bin/env python3
"""One table of the benchmark's headline figures, each a ratio against a baseline of the same run.

The bench scripts call :func:`row` for their headline figures; a row is appended as one JSON line
to the file named by ``RAILPAD_BENCH_SUMMARY`` (nothing happens when it is unset, so a script run
alone prints as before). ``python bench/summary.py FILE`` prints the rows as one Markdown table,
headed by the date and the machine: ``make bench`` ends with it, and README.md's performance
table is a copy of it.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import sys

ENV = "RAILPAD_BENCH_SUMMARY"


def row(figure: str, value: float, unit: str, baseline: str = "", ratio: float | None = None,
        ratio_unit: str = "x") -> None:
    """Record one headline figure: ``value`` in ``unit``; ``ratio`` (in ``ratio_unit``, ``x``
    or ``%``) against a figure measured in the same run, which ``baseline`` names with the
    ratio's direction (``speed-up over ...``, ``cost over ...``)."""
    path = os.environ.get(ENV)
    if not path:
        return
    with open(path, "a") as fh:
        fh.write(json.dumps({"figure": figure, "value": value, "unit": unit,
                             "baseline": baseline, "ratio": ratio,
                             "ratio_unit": ratio_unit}) + "\n")


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown cpu"


def _number(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e3 else f"{x:,.0f}"


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table: figure, value, ratio and what the ratio is."""
    lines = ["| figure | value | ratio | the ratio (same run) |", "|---|---|---|---|"]
    for r in rows:
        ratio = "" if r["ratio"] is None else (
            f"{r['ratio']:.0f} %" if r["ratio_unit"] == "%" else f"{r['ratio']:.3g}x")
        lines.append(f"| {r['figure']} | {_number(r['value'])} {r['unit']} | {ratio} "
                     f"| {r['baseline']} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python bench/summary.py ROWS.jsonl", file=sys.stderr)
        return 2
    with open(argv[0]) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    today = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d")
    print(f"\nSummary ({today}; {_cpu()}, {os.cpu_count()} logical cores; "
          f"python {platform.python_version()}):\n")
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
