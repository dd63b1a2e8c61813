"""``railpad-sim``: the command line of railpad_sim.

Subcommands read the same YAML as the nodes (``--config``, default the packaged
``config/track.yaml``). Errors in arguments or configuration print one line and exit with 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from railpad_sim.api import LoadHistory, Track
from railpad_sim.cli import analyze, vehicle_cmd, warm_up
from railpad_sim.cli import pass_cmd as pass_cli
from railpad_sim.cli import sweep as sweep_launch
from railpad_sim.cli.args import (
    CONFIG_HELP,
    EXIT_USAGE,
    LOAD_BOUNDS,
    MAX_RESPONSE_STEPS,
    MIN_RESPONSE_STEPS_PER_PERIOD,
    UsageError,
    add_config_option,
    add_features_option,
    check_outputs,
    features_text,
    note_features,
    parse_frequencies,
)
from railpad_sim.cli.args import ArgumentParser as _Parser
from railpad_sim.cli.args import finite as _finite
from railpad_sim.cli.args import progress as _progress
from railpad_sim.cli.args import track_config as _track_config
from railpad_sim.errors import RailpadSimError
from railpad_sim.io import report
from railpad_sim.io.config import load_settling
from railpad_sim.io.recording_reader import repair
from railpad_sim.model.track import MAX_BAYS
from railpad_sim.solve.mesh import refine
from railpad_sim.solve.receptance import compute
from railpad_sim.solve.transfer import transfer
from railpad_sim.sweep.simulation import FREQUENCY_RANGE_HZ, LOAD_LIMIT_N, MAX_POINTS
from railpad_sim.verification import command as verification


def cmd_static(args) -> int:
    check_outputs(args)
    config = _track_config(args)
    track = Track(config)
    statics = [track.static(p0) for p0 in args.load]
    results = [st.to_json() for st in statics]
    if args.plot:
        g = config.geometry
        report.plot_support_forces(args.plot, statics, statics[0].features if statics else (),
                                   title=f"static support forces, {g.bays} bays of "
                                         f"{g.pad_spacing_m:g} m, {config.support.type}")
    if args.json:
        print(json.dumps({"results": results}))
        return 0
    if statics and statics[0].features:
        print(f"features: {features_text(statics[0].features)}")
    for r in results:
        print(f"static load {r['static_load_N']:g} N: {r['iterations']} Newton iterations")
        print(f"  {'x_m':>8} {'preload_N':>12} {'stiffness_N_per_m':>18}")
        for p in r["pads"][: args.pads]:
            print(f"  {p['x_m']:8.2f} {p['preload_N']:12.1f} {p['stiffness_N_per_m']:18.4e}")
    return 0


def _emit(args, names, cols) -> None:
    """The columns as CSV to ``args.csv``, or printed (full float precision)."""
    if args.csv:
        report.write_columns(args.csv, names, cols)
    else:
        print(",".join(names))
        for row in zip(*cols):
            print(",".join(repr(float(x)) for x in row))


def _mesh_note(config, freqs) -> None:
    """One stderr line when the mesh rule refines the configured mesh."""
    if not len(freqs):
        return
    q = config.geometry.elements_per_bay
    q2 = refine(config, float(np.max(freqs))).geometry.elements_per_bay
    if q2 != q:
        print(f"note: track.elements_per_bay {q} -> {q2} for 0.5 % accuracy up to "
              f"{float(np.max(freqs)):g} Hz (mesh rule)", file=sys.stderr)


def cmd_transfer(args, config, freqs) -> int:
    if args.method != "frequency":
        raise UsageError(f"argument --at/--quantity: not allowed with --method {args.method}: "
                         "transfer responses, mobility and accelerance are computed in the "
                         "frequency domain (--method frequency)")
    _mesh_note(config, freqs)
    try:
        table = transfer(config, args.load, freqs, args.at, args.quantity)
    except ValueError as exc:
        if isinstance(exc, RailpadSimError):
            raise
        raise UsageError(f"argument --at: {exc}") from None
    names = ("static_load_N", "x_m", "frequency_Hz", f"amplitude_{table.unit}", "phase_deg")
    cols = (table.static_load_N, table.x_m, table.frequency_Hz, np.abs(table.response),
            np.degrees(np.angle(table.response)))
    _emit(args, names, cols)
    if args.plot:
        curves = []
        for p0 in dict.fromkeys(table.static_load_N.tolist()):
            for x in dict.fromkeys(table.x_m.tolist()):
                sel = (table.static_load_N == p0) & (table.x_m == x)
                curves.append((f"P0 = {p0 / 1e3:g} kN, x = {x:+g} m", table.frequency_Hz[sel],
                               np.abs(table.response[sel]), np.degrees(np.angle(
                                   table.response[sel]))))
        report.plot(args.plot, curves, title=f"transfer {args.quantity} ({table.unit})",
                    ylabel=f"{args.quantity} ({table.unit.replace('_per_', '/')})")
    return 0


def cmd_receptance(args) -> int:
    freqs = parse_frequencies(args.freq)
    if len(freqs) * len(args.load) > MAX_POINTS:
        raise UsageError(f"arguments --load x --freq: {len(freqs) * len(args.load)} points are "
                         f"not allowed: at most {MAX_POINTS}")
    check_outputs(args)
    config = _track_config(args)
    note_features(config)
    if args.at is not None or args.quantity != "receptance":
        if config.nonlinear_pads and args.method == "time":
            raise UsageError("argument --at/--quantity: not allowed with nonlinear pads: "
                             "transfer responses are computed in the frequency domain")
        args.at = [0.0] if args.at is None else args.at
        return cmd_transfer(args, config, freqs)
    settling = load_settling(args.config)
    nonlinear = config.nonlinear_pads and args.method == "time"
    if config.nonlinear_pads and args.method != "time":
        raise UsageError(f"argument --pad-model: 'nonlinear' is not allowed with --method "
                         f"{args.method}: the nonlinear pads are a time-domain model "
                         "(--method time)")
    if len(args.amplitude) > 1 and not nonlinear:
        raise UsageError("argument --amplitude: several amplitudes need --method time "
                         "--pad-model nonlinear (the linear receptance does not depend on P1)")
    if args.method != "ftm" and len(freqs):
        _mesh_note(config, freqs)
        config = refine(config, float(np.max(freqs)))
    progress = _progress(f"receptance ({args.method})") if args.method == "time" else None
    if nonlinear:
        return _report_nonlinear(args, config, Track(config).nonlinear_receptance(
            freqs, args.load, args.amplitude, settling, progress))
    try:
        table = Track(config).receptance(freqs, args.load, args.method, settling=settling,
                                         progress=progress)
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
        report.plot(args.plot, report.curves_by_load(*cols, settled=table.settled),
                    title=f"load-point receptance ({args.method})",
                    caption=report.track_caption(config, args.amplitude
                                                 if args.method == "time" else ()))
    if not table.settled.all():
        n = int((~table.settled).sum())
        print(f"warning: {n} time-domain point(s) did not settle within max_periods",
              file=sys.stderr)
    return 0


def _report_nonlinear(args, config, table) -> int:

    columns = table.columns()
    _emit(args, list(columns), list(columns.values()))
    if args.plot:
        linear = dataclasses.replace(config, pad_dynamics=dataclasses.replace(
            config.pad_dynamics, dynamic_model="linearised"))
        freqs = np.unique(table.frequency_Hz)
        ref = compute(linear, sorted(set(table.static_load_N.tolist())), freqs, "frequency")
        reference = [(f"linearised, P0 = {p0 / 1e3:g} kN",
                      ref.frequency_Hz[ref.static_load_N == p0],
                      ref.receptance_m_per_N[ref.static_load_N == p0])
                     for p0 in dict.fromkeys(ref.static_load_N.tolist())]
        g = config.geometry
        report.plot_nonlinear(args.plot, table, reference, title=(
            f"nonlinear pads (tau {config.pad_dynamics.relaxation_time_s:g} s), {g.bays} bays: "
            "fundamental receptance"))
    if not table.settled.all():
        print(f"warning: {int((~table.settled).sum())} point(s) did not settle within "
              "max_periods", file=sys.stderr)
    if table.separations.any():
        print(f"note: pads separated in {int((table.separations > 0).sum())} point(s) "
              f"({int(table.separations.sum())} separation events)", file=sys.stderr)
    beyond = sorted({e for e in table.extrapolation if e})
    if beyond:
        print(f"warning: pad law used beyond its fitted range: {beyond[0]}"
              + (f" (and in {len(beyond) - 1} more point(s))" if len(beyond) > 1 else ""),
              file=sys.stderr)
    return 0


def cmd_response(args) -> int:
    check_outputs(args)
    config = _track_config(args)
    note_features(config)
    try:
        history = LoadHistory(args.load_history, args.load, args.initial_load, args.ramp_time,
                              args.amplitude, args.frequency)
    except ValueError as exc:
        raise UsageError(f"argument --load-history: {exc}") from None
    if args.frequency > 1.0 / (MIN_RESPONSE_STEPS_PER_PERIOD * args.dt):
        n = MIN_RESPONSE_STEPS_PER_PERIOD
        raise UsageError(f"argument --frequency: {args.frequency:g} Hz is not allowed: at most "
                         f"1/({n} dt) = {1.0 / (n * args.dt):g} Hz at --dt {args.dt:g} s "
                         f"({n} steps a period at least)")
    if args.duration / args.dt > MAX_RESPONSE_STEPS:
        raise UsageError(f"arguments --duration / --dt: {args.duration / args.dt:.3g} steps are "
                         f"not allowed: at most {MAX_RESPONSE_STEPS}")
    n_steps = int(round(args.duration / args.dt))
    every = args.output_every or max(1, n_steps // 2000)
    try:
        th = Track(config).response(history, args.duration, args.dt, every, _progress(
            f"response (pads {config.pad_dynamics.dynamic_model})", "rows"))
    except ValueError as exc:
        raise UsageError(f"argument --duration/--dt/--output-every: {exc}") from None
    near = sorted(np.argsort(np.abs(th.pad_x_m), kind="stable")[:2 * args.pads + 1],
                  key=lambda j: th.pad_x_m[j])
    names = list(report.RESPONSE_CSV_COLUMNS) + [f"pad_force_N@{th.pad_x_m[j]:+.3f}m"
                                                 for j in near]
    cols = [th.time_s, th.load_N, th.load_point_displacement_m, th.separated_pads] + \
        [th.pad_force_N[:, j] for j in near]
    _emit(args, names, cols)
    if args.plot:
        report.plot_history(args.plot, th, args.pads, title=(
            f"{args.load_history} to {args.load / 1e3:g} kN, pads {th.dynamic_model}"))
    low = float(th.pad_force_N.min())
    print(f"pads {th.dynamic_model}: lowest pad force {low / 1e3:.3f} kN, highest "
          f"{float(th.pad_force_N.max()) / 1e3:.3f} kN; {th.separations} separation(s); "
          f"final load-point displacement {th.load_point_displacement_m[-1] * 1e3:.4f} mm "
          f"(static {th.static_displacement_m * 1e3:.4f} mm)"
          + (f"; {th.newton_iterations_per_substep:.2f} Newton iterations per sub-step"
             if th.dynamic_model == "nonlinear" else ""), file=sys.stderr)
    if th.extrapolation:
        print(f"warning: pad law used beyond its fitted range: {th.extrapolation}",
              file=sys.stderr)
    if th.dynamic_model == "linearised" and low < 0:
        print("warning: the linearised pads give negative (tensile) pad forces here: use "
              "--pad-model nonlinear for large load changes", file=sys.stderr)
    return 0


def cmd_decay(args) -> int:
    check_outputs(args)
    config = _track_config(args)
    note_features(config)
    low, high = args.bands
    if high < low:
        raise UsageError(f"argument --bands: {low:g} {high:g} is not allowed: LOW_HZ <= HIGH_HZ")
    try:
        table = Track(config).decay_rate(args.load, low, high)
    except ValueError as exc:
        if isinstance(exc, RailpadSimError):
            raise
        raise UsageError(f"argument --bands/--config: {exc}") from None
    columns = table.columns()
    _emit(args, list(columns), list(columns.values()))
    if args.plot:
        table.plot(args.plot, title=(
            f"track decay rate (EN 15461), {config.rail.theory.replace('_', '-')} rail, "
            f"{config.support.type}"))
    print(f"decay: {table.elements_per_bay} elements per bay (mesh rule), absorbing ends, "
          "excitation at mid-span", file=sys.stderr)
    return 0


def cmd_repair(args) -> int:
    if args.out:
        report.check_output_path(args.out, "--out", overwrite=False)
    rec = repair(args.file, args.out)
    for w in rec.warnings:
        print(f"railpad-sim: warning: {w}", file=sys.stderr)
    print(f"repaired {args.out or args.file}: {len(rec.messages)} messages on "
          f"{len(rec.topics)} topics" + ("" if args.out else f" (original: {rec.backup})"),
          file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="railpad-sim", description="Vertical track dynamics with nonlinear railpads.")
    p.add_argument("--config", help=CONFIG_HELP)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("static", help="pad preloads and stiffnesses under static loads")
    s.add_argument("--load", nargs="+", type=_finite("load", **LOAD_BOUNDS),
                   default=[0.0, 25e3, 50e3, 75e3, 100e3],
                   metavar="N", help="static wheel loads (N), default the paper's 0..100 kN")
    s.add_argument("--pads", type=_finite("pads", 0, high=MAX_BAYS, integer=True), default=6,
                   help="pads to print from the load (text mode), default 6")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", help="write a PNG of the static support force of every sleeper "
                                  "along the track (one line per load, features marked)")
    add_config_option(s)
    add_features_option(s)
    s.set_defaults(func=cmd_static)

    r = sub.add_parser("receptance", help="load-point receptance against frequency")
    r.add_argument("--load", nargs="+", type=_finite("load", **LOAD_BOUNDS), default=[0.0],
                   metavar="N",
                   help="static wheel loads (N), default 0")
    r.add_argument("--freq", nargs="+", default=["10:1000:10"], metavar="SPEC",
                   help="START:STOP:STEP (Hz, stop included) or a list of frequencies (Hz); "
                        "default 10:1000:10")
    r.add_argument("--method", default="frequency", choices=("frequency", "time", "ftm"),
                   help="frequency (default): the FE track solved per frequency; time: stepped "
                        "to steady state; ftm: the continuous-beam closed form (zero load only)")
    r.add_argument("--pad-model", choices=("linearised", "nonlinear"),
                   help="pad.dynamic_model (default: the config's); nonlinear needs --method time")
    # 1 mN upwards: the response of the nonlinear track (total displacement ~1e-3 m) then stays
    # far above its rounding (~1e-19 m) in the fit
    r.add_argument("--amplitude", nargs="+",
                   type=_finite("amplitude", 1e-3, high=LOAD_LIMIT_N), default=[1.0],
                   metavar="N", help="harmonic amplitude P1 (N), default 1; several with "
                                     "nonlinear pads")
    r.add_argument("--at", nargs="+", type=_finite("position"), metavar="X_M",
                   help="response positions along the rail from the load (m): transfer "
                   "responses (frequency method); CSV columns static_load_N, x_m, ...")
    r.add_argument("--quantity", default="receptance",
                   choices=("receptance", "mobility", "accelerance"),
                   help="displacement (m/N), velocity (m/(s N)) or acceleration (m/(s^2 N)) "
                   "per force")
    r.add_argument("--csv", help="write the CSV here (default: print it)")
    r.add_argument("--plot", help="write a PNG plot here")
    add_config_option(r)
    add_features_option(r)
    r.set_defaults(func=cmd_receptance)

    y = sub.add_parser("decay", help="EN 15461 track decay rate per one-third-octave band and "
                       "static load (frequency domain)")
    y.add_argument("--load", nargs="+", type=_finite("load", **LOAD_BOUNDS),
                   default=[0.0, 25e3, 50e3, 75e3, 100e3],
                   metavar="N", help="static wheel loads (N), default 0..100 kN")
    y.add_argument("--bands", nargs=2, type=_finite("band", FREQUENCY_RANGE_HZ[0],
                                                    high=FREQUENCY_RANGE_HZ[1]),
                   default=[100.0, 5000.0],
                   metavar=("LOW_HZ", "HIGH_HZ"),
                   help="nominal one-third-octave centres, lowest and highest (Hz), default "
                        "100 5000")
    y.add_argument("--csv", help="write the CSV here (default: print it)")
    y.add_argument("--plot", help="write a PNG plot here")
    add_config_option(y)
    add_features_option(y)
    y.set_defaults(func=cmd_decay)

    h = sub.add_parser("response", help="time history under a load step, ramp or harmonic load")
    h.add_argument("--load-history", required=True, choices=("step", "ramp", "harmonic"),
                   help="step: --initial-load to --load at t = 0; ramp: over --ramp-time; "
                        "harmonic: --load plus --amplitude at --frequency (both default 0)")
    h.add_argument("--load", type=_finite("load", **LOAD_BOUNDS), required=True, metavar="N",
                   help="static load after the step or ramp, or under the harmonic part (N)")
    h.add_argument("--initial-load", type=_finite("initial load", **LOAD_BOUNDS), default=0.0,
                   metavar="N",
                   help="static load the track rests under before (N), default 0")
    h.add_argument("--ramp-time", type=_finite("ramp time", 1e-7, high=1e4), default=0.01,
                   metavar="S", help="ramp duration (s), default 0.01")
    h.add_argument("--amplitude", type=_finite("amplitude", **LOAD_BOUNDS), default=0.0,
                   metavar="N",
                   help="harmonic amplitude P1 (N), default 0")
    h.add_argument("--frequency", type=_finite("frequency", 0.0, high=FREQUENCY_RANGE_HZ[1]),
                   default=0.0, metavar="HZ",
                   help="harmonic frequency (Hz), default 0")
    h.add_argument("--duration", type=_finite("duration", 0.0, True, 1e4), default=0.05,
                   metavar="S", help="simulated time (s), default 0.05")
    h.add_argument("--dt", type=_finite("dt", 1e-7, high=0.1), default=2.5e-5, metavar="S",
                   help="time step (s), default 2.5e-5")
    h.add_argument("--output-every", type=_finite("output every", 0, high=MAX_RESPONSE_STEPS,
                                                  integer=True), default=0, metavar="STEPS",
                   help="steps between output rows (default: at most 2000 rows)")
    h.add_argument("--pads", type=_finite("pads", 0, high=MAX_BAYS, integer=True), default=2,
                   help="pads each side of the load in the CSV, default 2")
    h.add_argument("--pad-model", choices=("linearised", "nonlinear"),
                   help="pad.dynamic_model (default: the config's)")
    h.add_argument("--csv", help="write the CSV here (default: print it)")
    h.add_argument("--plot", help="write a PNG plot here")
    add_config_option(h)
    add_features_option(h)
    h.set_defaults(func=cmd_response)

    f = sub.add_parser("repair", help="rewrite a recording cut short (no footer) or with "
                       "damaged chunks into a complete MCAP that every reader accepts")
    f.add_argument("file", metavar="FILE.mcap")
    f.add_argument("--out", metavar="PATH", help="write the repaired file here (default: FILE "
                   "itself, the original kept as FILE.orig)")
    f.set_defaults(func=cmd_repair)

    # subcommands that live in their own modules: each module's register(sub) adds its parser
    for register in _registered_subcommands():
        register(sub)
    return p


def _registered_subcommands():
    return [sweep_launch.register, analyze.register, verification.register, pass_cli.register,
            vehicle_cmd.register, warm_up.register]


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
    except OSError as exc:      # an output that failed after all (a full disk): one line
        print(f"railpad-sim: error: {exc.filename or 'output'}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
