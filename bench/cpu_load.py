"""Run a command several times beside a CPU-bound process that keeps one core busy.

    python bench/cpu_load.py [--runs N] -- COMMAND ...

The busy process is a plain Python loop (one core at 100 %, nothing else); it starts before
the first run and is killed after the last. Prints each run's exit code and wall time and
exits non-zero if any run failed: the check that the test suite does not depend on the
machine's speed (``make test-loaded``).
"""
from __future__ import annotations

import argparse
import multiprocessing
import subprocess
import sys
import time


def _spin() -> None:
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=3, help="runs of the command (default 3)")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- COMMAND ...")
    args = p.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd or args.runs < 1:
        p.error("give --runs >= 1 and a command after --")
    hog = multiprocessing.Process(target=_spin, daemon=True)
    hog.start()
    failed = 0
    try:
        for i in range(args.runs):
            start = time.monotonic()
            rc = subprocess.call(cmd)
            failed += rc != 0
            print(f"cpu_load: run {i + 1}/{args.runs}: exit {rc}, "
                  f"{time.monotonic() - start:.0f} s beside one busy core", flush=True)
    finally:
        hog.kill()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
