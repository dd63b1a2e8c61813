"""``railpad-sim``: the command line of railpad_sim.

Subcommands read the same YAML as the nodes (``--config``, default the packaged
``config/track.yaml``). Errors in arguments or configuration print one line and exit with 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from .errors import RailpadSimError

EXIT_USAGE = 2


class UsageError(Exception):
    """A bad argument: printed on one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _finite(name: str, low: float | None = None, low_open: bool = False):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a finite number")
        if low is not None and (value < low or (low_open and value == low)):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: a number {'>' if low_open else '>='} {low:g}")
        return value
    parse.__name__ = name
    return parse


def parse_frequencies(spec: list[str]) -> np.ndarray:
    """``start:stop:step`` (Hz, stop included) or a list of frequencies (Hz), all > 0."""
    out = []
    for item in spec:
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 3:
                raise UsageError(f"argument --freq: {item!r} is not allowed: START:STOP:STEP in Hz")
            try:
                start, stop, step = (float(p) for p in parts)
            except ValueError:
                raise UsageError(f"argument --freq: {item!r} is not allowed: "
                                 "START:STOP:STEP numbers in Hz") from None
            if not all(map(math.isfinite, (start, stop, step))) or start <= 0 or step <= 0 \
                    or stop < start:
                raise UsageError(f"argument --freq: {item!r} is not allowed: 0 < START <= STOP "
                                 "and STEP > 0, finite, in Hz")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            out.extend(start + step * np.arange(n))
        else:
            try:
                out.append(_finite("frequency", 0.0, True)(item))
            except argparse.ArgumentTypeError as exc:
                raise UsageError(f"argument --freq: {exc}") from None
    return np.asarray(out, dtype=float)


def _progress(label: str):
    start = time.monotonic()

    def report(done: int, total: int):
        elapsed = time.monotonic() - start
        eta = elapsed / done * (total - done) if done else float("nan")
        print(f"\r{label}: {done}/{total} points, {elapsed:.1f} s, ETA {eta:.1f} s",
              end="\n" if done == total else "", file=sys.stderr, flush=True)
    return report


def cmd_static(args) -> int:
    from .config import load_track_config
    from .static import solve_static
    config = load_track_config(args.config)
    model = config.model()
    mid = model.middle_pad
    results = []
    for p0 in args.load:
        st = solve_static(model, p0, config.newton)
        pads = [{"x_m": float(model.pad_x_m[j] - model.load_x_m), "preload_N": float(st.preload_N[j]),
                 "stiffness_N_per_m": float(st.stiffness_N_per_m[j])}
                for j in range(mid, model.n_pads)]
        results.append({"static_load_N": p0, "iterations": st.iterations, "pads": pads})
    if args.json:
        print(json.dumps({"results": results}))
        return 0
    for r in results:
        print(f"static load {r['static_load_N']:g} N: {r['iterations']} Newton iterations")
        print(f"  {'x_m':>8} {'preload_N':>12} {'stiffness_N_per_m':>18}")
        for p in r["pads"][: args.pads]:
            print(f"  {p['x_m']:8.2f} {p['preload_N']:12.1f} {p['stiffness_N_per_m']:18.4e}")
    return 0


def cmd_receptance(args) -> int:
    from .config import load_settling, load_track_config
    from .receptance import compute
    from . import report
    freqs = parse_frequencies(args.freq)
    config = load_track_config(args.config)
    settling = load_settling(args.config)
    progress = _progress(f"receptance ({args.method})") if args.method == "time" else None
    try:
        table = compute(config, args.load, freqs, args.method, settling, progress)
    except ValueError as exc:
        raise UsageError(f"argument --method: {exc}") from None
    cols = (table.static_load_N, table.frequency_Hz, table.amplitude_m_per_N, table.phase_deg)
    if args.csv:
        report.write_csv(args.csv, *cols)
    else:
        print(",".join(report.CSV_COLUMNS))
        for row in zip(*cols):
            print(",".join(repr(float(x)) for x in row))
    if args.plot:
        report.plot(args.plot, report.curves_by_load(*cols),
                    title=f"load-point receptance ({args.method})")
    if not table.settled.all():
        n = int((~table.settled).sum())
        print(f"warning: {n} time-domain point(s) did not settle within max_periods",
              file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="railpad-sim", description="Vertical track dynamics with nonlinear railpads.")
    p.add_argument("--config", help="parameters YAML (default: the packaged config/track.yaml)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("static", help="pad preloads and stiffnesses under static loads")
    s.add_argument("--load", nargs="+", type=_finite("load"), default=[0.0, 25e3, 50e3, 75e3, 100e3],
                   metavar="N", help="static wheel loads (N), default the paper's 0..100 kN")
    s.add_argument("--pads", type=int, default=6, help="pads to print from the load (text mode)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_static)

    r = sub.add_parser("receptance", help="load-point receptance against frequency")
    r.add_argument("--load", nargs="+", type=_finite("load"), default=[0.0], metavar="N",
                   help="static wheel loads (N)")
    r.add_argument("--freq", nargs="+", default=["10:1000:10"], metavar="SPEC",
                   help="START:STOP:STEP (Hz, stop included) or a list of frequencies (Hz)")
    r.add_argument("--method", default="frequency", choices=("frequency", "time", "ftm"))
    r.add_argument("--csv", help="write the CSV here (default: print it)")
    r.add_argument("--plot", help="write a PNG plot here")
    r.set_defaults(func=cmd_receptance)

    # subcommands that live in their own modules: each module's register(sub) adds its parser
    for register in _registered_subcommands():
        register(sub)
    return p


def _registered_subcommands():
    from . import analysis, sweep_launch
    return [sweep_launch.register, analysis.register]


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.func(args)
    except UsageError as exc:
        print(f"railpad-sim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except RailpadSimError as exc:
        print(f"railpad-sim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("railpad-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
