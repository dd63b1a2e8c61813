"""``railpad-sim warm-up``: compile the numba kernels ahead of their first use."""
from __future__ import annotations

import os
import sys

from railpad_sim.cli.args import finite
from railpad_sim.sweep import warm_up as warm


def cmd_warm_up(args) -> int:
    def progress(name, seconds):
        print(f"{name}: {seconds:.1f} s", file=sys.stderr, flush=True)
    taken = warm.warm_up(tuple(args.only) if args.only else None, args.jobs, progress)
    if not taken:
        print("numba unavailable: nothing to compile (the plain steppers run)")
    else:
        print(f"warm-up: {len(taken)} job(s), {sum(taken.values()):.1f} s in all, "
              f"{args.jobs} process(es)")
    return 0


def register(sub):
    """Add the ``warm-up`` subcommand to ``railpad-sim``'s subparsers."""
    w = sub.add_parser("warm-up", help="compile the numba kernels now (cached on disk)",
                       description="Compile the numba kernels of the default track's uses "
                                   "(linearised and nonlinear pads, wheel passes, ballasted "
                                   "track, absorbing ends, the settle checks), in parallel "
                                   "processes. numba caches them beside the installed "
                                   "package, so that no later process waits on a compile; "
                                   "without this, each compiles on first use.")
    w.add_argument("--jobs", type=finite("jobs", 1, high=64, integer=True),
                   default=min(2, os.cpu_count() or 1),
                   help="processes (default: 2, or the CPUs if fewer)")
    w.add_argument("--only", nargs="+", choices=tuple(warm.JOBS), metavar="JOB",
                   help=f"only these jobs ({', '.join(warm.JOBS)})")
    w.set_defaults(func=cmd_warm_up)
