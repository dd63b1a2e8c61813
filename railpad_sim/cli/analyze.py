"""``railpad-sim analyze``: the receptance of a recorded sweep, recomputed from its raw samples.

A sweep recording (MCAP, ROS 2 profile, see :mod:`railpad_sim.io.recording`) holds, per track
namespace ``<ns>``, the load commands and the load-point samples the track node published
(``<ns>/load_point/samples``, layout in :mod:`railpad_sim.io.wire.samples`), the online results of
the sweep (``/sweep/results``) and a ``railpad_sim`` metadata record with the configuration.

The analysis trusts only the raw samples, read as a stream (:class:`railpad_sim.io.recording.
RecordingStream`: the memory of one chunk and of the points' windows, whatever the file's
length) and decoded by :mod:`railpad_sim.io.wire` (message layouts 2 and 1):

1. samples are grouped by (namespace, load command, ``load_start_step``): one group per driven
   point; groups with ``P1 != 0`` and ``f0 > 0`` are harmonic points; gaps in the step numbers
   are counted (:class:`railpad_sim.io.wire.samples.GapCheck`) and warned about;
2. on each, the sweep's own decision: the samples go batch by batch, as the sweep fed them,
   into :class:`railpad_sim.solve.streaming.PointEstimator` (the one settling engine,
   :mod:`railpad_sim.solve.settling`) with the recording's ``settling.*`` (or the packaged or
   ``--config`` file's) and the track's end-reflection wait: the same checks at the same
   steps, so the same numbers and the same "settled". Where the samples end before a decision
   (an interrupted run): :func:`railpad_sim.solve.steady.fit_harmonic` over the last
   ``settling.window_periods`` whole periods on times ``(step - load_start_step) dt`` gives
   the receptance ``H = (A + i B) / P1``; the same fit one period earlier gives the
   settledness ``change = |z1 - z0| / |z1|`` (settled when ``<= settling.tolerance``). Windows
   are chosen in time, so a non-integer number of samples per period is fine;
3. the recomputed points are compared with the online results (differences beyond a
   tolerance are reported) and with the frequency-domain solution of the linearised FE model of
   the stored track configuration (:func:`railpad_sim.solve.frequency.fe_receptance`);
4. the static state of each static load of the run (pad preloads and stiffnesses against pad
   position, the paper's Tables 1 and 2) is recomputed with :func:`solve_static`.

Wheel passes (``<ns>/wheel_pass/samples``, :mod:`railpad_sim.io.wire.wheels`) are reported per
pass by :mod:`railpad_sim.analysis.passes`: peak and RMS contact force, dynamic amplification,
losses of contact, the contact-force spectrum's peak beside the sleeper-passing frequency v/d
(``--plot``: the spectra with v/d marked). A recording of passes alone is analysed as that.

``--compare A B`` analyses two runs and prints their differences (dB, degrees) at the common
(static load, frequency) points. Everything here is ROS-free (no rclpy, no message packages).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from railpad_sim.analysis.records import DEFAULT_ONLINE_TOLERANCE
from railpad_sim.api import analyze_recording
from railpad_sim.cli.args import UsageError, add_config_option
from railpad_sim.io.report import check_output_path


def _output(kind: str, path: str, write) -> None:
    try:
        write()
    except OSError as exc:
        raise UsageError(f"argument --{kind}: cannot write {path} "
                         f"({exc.strerror or exc})") from None


def _print(text: str) -> None:
    """Print to stdout; a closed pipe (``| head``) ends the output quietly."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = open(os.devnull, "w")
        os.dup2(devnull.fileno(), sys.stdout.fileno())


def _warn(run_label: str, run) -> None:
    for w in run.warnings:
        print(f"railpad-sim: warning: {run_label}{w}", file=sys.stderr)


#: exit code of ``analyze`` when a chunk of a recording failed its CRC (its points excluded)
EXIT_DAMAGED = 1


def cmd_analyze(args) -> int:
    """``railpad-sim analyze``: through the public API (:func:`railpad_sim.analyze_recording`,
    :class:`railpad_sim.RecordingAnalysis`)."""
    if args.top < 0:
        raise UsageError(f"argument --top: {args.top} is not allowed: an integer >= 0")
    if args.pads < 1:
        raise UsageError(f"argument --pads: {args.pads} is not allowed: an integer >= 1")
    for path, arg in ((args.csv, "--csv"), (args.plot, "--plot"),
                      (args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
        if path:        # before the reading and solving, not after
            check_output_path(path, arg, plot=arg in ("--plot", "--decay-plot"))
    if args.compare:
        for path, arg in ((args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
            if path:
                raise UsageError(f"argument {arg}: not allowed with --compare")
        if args.run:
            raise UsageError(f"argument --compare: not allowed with RUN.mcap ({args.run}); "
                             "give either RUN.mcap or --compare A.mcap B.mcap")
        a = analyze_recording(args.compare[0], args.config, args.pads)
        b = analyze_recording(args.compare[1], args.config, args.pads)
        _warn("A: ", a)
        _warn("B: ", b)
        cmp = a.compare(b)
        if args.csv:
            _output("csv", args.csv, lambda: cmp.write_csv(args.csv))
        if args.plot:
            _output("plot", args.plot, lambda: cmp.plot(args.plot))
        if args.json:
            _print(json.dumps({"A": a.to_json(args.tolerance), "B": b.to_json(args.tolerance),
                              "differences": cmp.rows, "notes": cmp.notes}))
        else:
            _print(cmp.report())
        return EXIT_DAMAGED if a.damaged or b.damaged else 0
    if not args.run:
        raise UsageError("argument RUN.mcap: required (or --compare A.mcap B.mcap)")
    run = analyze_recording(args.run, args.config, args.pads)
    _warn("", run)
    if args.csv:
        _output("csv", args.csv, lambda: run.write_csv(args.csv))
    for path, arg in ((args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
        if path and run.decay is None:
            raise UsageError(f"argument {arg}: {run.path} has no transfer samples "
                             "(a sweep with railpad-sim sweep --decay records them)")
    if args.decay_csv:
        _output("decay-csv", args.decay_csv, lambda: run.write_decay_csv(args.decay_csv))
    if args.decay_plot:
        _output("decay-plot", args.decay_plot, lambda: run.plot_decay(args.decay_plot))
    if args.plot:
        if not run.points and not run.passes:
            raise UsageError(f"argument --plot: {run.path} has no harmonic point or wheel "
                             "pass to plot")
        _output("plot", args.plot, lambda: run.plot(args.plot))
    if args.json:
        _print(json.dumps(run.to_json(args.tolerance)))
    else:
        _print(run.report(args.tolerance, args.top))
    return EXIT_DAMAGED if run.damaged else 0


def register(sub):
    """Add the ``analyze`` subcommand to ``railpad-sim``'s subparsers."""
    a = sub.add_parser(
        "analyze", help="recompute and check the receptance of a recorded sweep (MCAP)",
        description="Recompute amplitude and phase of every (static load, frequency) point of a "
                    "sweep recording from its raw load-point samples, compare them with the "
                    "online results and the frequency-domain solution, and report the static "
                    "state (pad preloads and stiffnesses, paper Tables 1 and 2); per recorded "
                    "wheel pass, the peak and RMS contact force, the dynamic amplification "
                    "and the contact-force spectrum against the sleeper-passing frequency v/d.",
        usage="railpad-sim analyze RUN.mcap [--csv FILE] [--plot FILE] [--json] [--pads K]\n"
              "                          [--tolerance REL] [--top N] [--decay-csv FILE]\n"
              "                          [--decay-plot FILE]\n"
              "       railpad-sim analyze --compare A.mcap B.mcap [--csv FILE] [--plot FILE] "
              "[--json]")
    a.add_argument("run", nargs="?", metavar="RUN.mcap",
                   help="recording (an .mcap file or a rosbag2 directory holding one)")
    a.add_argument("--compare", nargs=2, metavar=("A.mcap", "B.mcap"),
                   help="compare two runs at their common (static load, frequency) points")
    a.add_argument("--csv", metavar="FILE",
                   help="write the recomputed points (columns as 'receptance'; with --compare: "
                        "both runs and their differences)")
    a.add_argument("--plot", metavar="FILE", help="write a PNG plot here (wheel passes: their "
                   "contact-force spectra with v/d marked, in *_passes.png beside a "
                   "receptance plot)")
    a.add_argument("--decay-csv", metavar="FILE", help="write the EN 15461 decay rates of a "
                   "recording with transfer samples (railpad-sim sweep --decay), columns as "
                   "'decay'")
    a.add_argument("--decay-plot", metavar="FILE", help="plot those decay rates (dB/m) against "
                   "the one-third-octave band centre, one curve per static load, as 'decay "
                   "--plot' draws them")
    a.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    a.add_argument("--pads", type=int, default=6, metavar="K",
                   help="pads from the load in the static tables (default 6)")
    a.add_argument("--tolerance", type=_positive("tolerance"), default=DEFAULT_ONLINE_TOLERANCE,
                   metavar="REL", help="relative difference from the online results that is "
                                       f"reported (default {DEFAULT_ONLINE_TOLERANCE:g})")
    a.add_argument("--top", type=int, default=5, metavar="N",
                   help="largest frequency-domain deviations listed (default 5)")
    add_config_option(a)
    a.set_defaults(func=cmd_analyze)


def _positive(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a finite number > 0")
        return value
    parse.__name__ = name
    return parse
