"""``railpad-sim verify``: run every verification case and write the report."""
from __future__ import annotations

import sys

from railpad_sim.io.report import check_output_dir

from .case import SIZES
from .claims import ClaimError, check_run
from .markdown import write_report
from .registry import pages
from .runner import run

EXIT_FAILED = 1


def cmd_verify(args) -> int:
    check_output_dir(args.out, "--out")

    def progress(page, case, outcome, seconds):
        print(f"{'PASS' if outcome.passed else 'FAIL'} {page.id}/{case.id} ({seconds:.1f} s): "
              f"{outcome.measured}", file=sys.stderr, flush=True)
    result = run(args.size, pages(tuple(args.page or ())), progress)
    try:
        findings = check_run(result, args.docs)
    except ClaimError as exc:
        print(f"CLAIM FAIL {exc}", file=sys.stderr)
        findings = None
        claims_ok = False
    else:
        claims_ok = findings is None or all(f.ok for f in findings)
    index = write_report(result, args.out, findings)
    n, bad = len(result.results), len(result.failures)
    print(f"verify ({args.size}): {n - bad} of {n} cases passed in {result.seconds:.1f} s; "
          f"report {index}")
    if findings is None and claims_ok:
        print(f"claims: no README.md under {args.docs!r}, not checked", file=sys.stderr)
    elif findings is not None:
        for f in findings:
            if not f.ok:
                print(f"CLAIM FAIL {f.message}", file=sys.stderr)
        files = sorted({f.claim.path for f in findings})
        good = sum(f.ok for f in findings)
        what = "reproduced" if args.size == "full" else "name existing cases and metrics"
        print(f"claims ({args.size}): {good} of {len(findings)} {what} "
              f"({', '.join(files)})")
    return 0 if result.passed and claims_ok else EXIT_FAILED


def register(sub):
    """Add the ``verify`` subcommand to ``railpad-sim``'s subparsers."""
    ids = [p.id for p in pages()]
    v = sub.add_parser("verify", help="run every verification case and write the report",
                       description="Run every verification case (paper tables, closed forms, "
                                   "independent solutions, convergence orders) and write a "
                                   "Markdown + PNG report, one page per model. Exit code 1 if "
                                   "a case fails or a number the documentation claims no "
                                   "longer matches its case (verification/claims.py).")
    v.add_argument("--out", required=True, metavar="DIR", help="report directory (created)")
    v.add_argument("--size", choices=SIZES, default="full",
                   help="tiny: fewer frequencies and time-domain points (CI); full (default)")
    v.add_argument("--docs", default=".", metavar="DIR",
                   help="the repository whose README.md and docs/*.md claims are checked "
                        "(default: .; full size: values, tiny: that each names a case and "
                        "metric; not checked if DIR has no README.md)")
    v.add_argument("--page", nargs="+", metavar="ID", choices=ids,
                   help=f"only these pages, each written as ID.md (ids: {', '.join(ids)})")
    v.set_defaults(func=cmd_verify)
