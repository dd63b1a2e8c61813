"""``railpad-sim pass``: one vehicle pass, its contact forces, pad-force envelope, CSV and plot."""
from __future__ import annotations

import json
import math
import sys

from railpad_sim.analysis.pass_summary import plot, summary, write_csv
from railpad_sim.api import Track
from railpad_sim.cli.args import (
    add_config_option,
    add_features_option,
    check_outputs,
    features_text,
)
from railpad_sim.cli.args import finite as _finite
from railpad_sim.cli.args import progress as _progress
from railpad_sim.cli.args import track_config as _track_config
from railpad_sim.errors import ConfigError
from railpad_sim.solve import window
from railpad_sim.solve.moving import SpeedProfile
from railpad_sim.solve.wheels import DEFAULT_WHEEL_RADIUS_M


def parse_speed(values: list[str]):
    """``--speed V`` (m/s) or ``--speed T:V T:V ...`` (s:m/s, a time table)."""
    if len(values) == 1 and ":" not in values[0]:
        return SpeedProfile.constant(_number("--speed", values[0]))
    times, speeds = [], []
    for item in values:
        parts = item.split(":")
        if len(parts) != 2:
            raise ConfigError("--speed", item, "a speed (m/s) or TIME_S:SPEED_M_S pairs")
        times.append(_number("--speed time", parts[0]))
        speeds.append(_number("--speed", parts[1]))
    return SpeedProfile(tuple(times), tuple(speeds))


def _number(name, text):
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(name, text, "a number") from None
    if not math.isfinite(value):
        raise ConfigError(name, text, "a finite number")
    return value


def cmd_pass(args) -> int:
    check_outputs(args, csv_siblings=("_envelope",))
    pad_model = args.pad_model
    if pad_model == "none":
        args.pad_model = None
    config = _track_config(args)
    pad_model = pad_model or config.pad_dynamics.dynamic_model
    speed = parse_speed(args.speed)
    window_bays = args.window_bays
    if args.real_time and window_bays is None:      # the real-time preset
        window_bays = window.REAL_TIME_BAYS
    if args.vehicle:
        for name, given in (("--load", args.load), ("--wheels", args.wheels),
                            ("--wheel-mass", args.wheel_mass),
                            ("--wheel-radius", args.wheel_radius)):
            if given is not None:
                raise ConfigError(name, given, "not given with --vehicle (the vehicle sets its "
                                  "wheelsets, their loads, masses and wheel radius)")
        if args.wheel_model != "hertz":
            raise ConfigError("--wheel-model", args.wheel_model, "hertz with --vehicle")
        result = Track(config).vehicle_pass(
            args.vehicle, speed, start_m=args.start, distance_m=args.distance,
            hertz_constant_N_per_m15=args.hertz_constant, roughness=args.roughness,
            pad_model=pad_model, margin_bays=args.margin_bays, dt_s=args.dt,
            output_every=args.output_every or None,
            progress=_progress(f"pass ({pad_model} pads, {' + '.join(args.vehicle)})", "rows"),
            window_bays=window_bays or 0)
        title = f"{' + '.join(args.vehicle)} ({result.wheel_x_m.shape[1]} wheelsets)"
    else:
        if args.load is None:
            raise ConfigError("--load", None, "static wheel load(s) in N, or --vehicle")
        offsets = tuple(args.wheels or [0.0])
        loads = tuple(args.load)
        result = Track(config).wheel_pass(
            loads, speed, offsets, start_m=args.start, distance_m=args.distance,
            wheel_model=args.wheel_model,
            wheel_mass_kg=600.0 if args.wheel_mass is None else args.wheel_mass,
            wheel_radius_m=args.wheel_radius, hertz_constant_N_per_m15=args.hertz_constant,
            roughness=args.roughness, pad_model=pad_model, margin_bays=args.margin_bays,
            dt_s=args.dt, output_every=args.output_every or None,
            progress=_progress(f"pass ({pad_model} pads, {args.wheel_model} wheels)", "rows"),
            window_bays=window_bays or 0)
        if len(loads) == 1:
            loads = loads * len(offsets)
        title = f"{len(offsets)} wheel(s) x {loads[0] / 1e3:g} kN"
    s = summary(result)
    if args.csv:
        env = write_csv(args.csv, result)
        print(f"wrote {args.csv} and {env}", file=sys.stderr)
    if args.plot:
        plot(args.plot, result, title=(
            f"{title}, {speed.speed(0):g} m/s, "
            f"{pad_model} pads, {args.wheel_model}, {result.roughness}"))
    print(f"pass: {result.n_steps} steps of {args.dt:g} s ({result.simulated_s:.4g} s simulated) "
          f"in {result.wall_s:.3g} s wall, {result.real_time_ratio:.3g} x real time; peak contact "
          f"force {s['peak_contact_force_N'] / 1e3:.3f} kN (x {s['dynamic_amplification']:.4f} "
          f"the static load), RMS {s['rms_contact_force_N'] / 1e3:.3f} kN; "
          f"{s['losses_of_contact']} loss(es) of contact; peak pad force "
          f"{s['peak_pad_force_N'] / 1e3:.3f} kN; {s['pad_separations']} pad separation(s); "
          f"sleeper passing v/d = {s['sleeper_passing_Hz']:.2f} Hz"
          + (f"; track features: {features_text(result.features)}" if result.features else "")
          + (f"; a travelling window of {window_bays} bays" if window_bays else ""),
          file=sys.stderr)
    if not args.csv:
        print(json.dumps(s))
    return 0


def register(sub):
    """Add the ``pass`` subcommand to ``railpad-sim``'s subparsers."""
    p = sub.add_parser(
        "pass", help="a vehicle pass: wheels rolling over the pads (moving loads)",
        description="Wheels at axle spacings roll along the rail from the static equilibrium at "
                    "their start positions; prints a summary (JSON on stdout without --csv).")
    p.add_argument("--load", nargs="+", type=_finite("load", 0.0), metavar="N",
                   help="static wheel load (N): one for all wheels, or one per wheel (or "
                        "--vehicle)")
    p.add_argument("--vehicle", nargs="+", metavar="NAME|FILE",
                   help="a vehicle above the wheels instead of --load/--wheels: a library "
                        "vehicle (railpad-sim vehicle) or a vehicle file; several make a train "
                        "(the first leading); its wheel loads come from gravity through its "
                        "suspension")
    add_config_option(p)
    add_features_option(p)
    p.add_argument("--speed", nargs="+", required=True, metavar="V|T:V",
                   help="speed (m/s), or a time table TIME_S:SPEED_M_S ... (linear between "
                        "entries, held after the last; speeds > 0)")
    p.add_argument("--wheels", nargs="+", type=_finite("wheel offset", 0.0),
                   metavar="M", help="wheel offsets behind the leading wheel (m), 0 first "
                                     "(default: one wheel); e.g. 0 2.5 for a bogie")
    p.add_argument("--start", type=_finite("start"), metavar="M",
                   help="leading wheel's start position from the rail's left end (m); default "
                        "the last wheel --margin-bays from the end")
    p.add_argument("--distance", type=_finite("distance", 0.0, True), metavar="M",
                   help="distance the wheels roll (m); default: until the leading wheel is "
                        "--margin-bays from the far end")
    p.add_argument("--margin-bays", type=int, default=10, metavar="N",
                   help="pad bays kept free at each end of the rail (default 10)")
    p.add_argument("--pad-model", choices=("linearised", "nonlinear", "none"),
                   help="pads: the config's pad.dynamic_model by default; none: the bare rail, "
                        "a simply supported beam")
    p.add_argument("--wheel-model", choices=("force", "hertz"), default="hertz",
                   help="force: the static load prescribed; hertz (default): unsprung mass on a "
                        "Hertz spring, loss of contact allowed")
    p.add_argument("--wheel-mass", type=_finite("wheel mass", 0.0, True),
                   metavar="KG", help="unsprung mass per wheel (kg), default 600")
    p.add_argument("--wheel-radius", type=_finite("wheel radius", 0.0, True),
                   metavar="M",
                   help="wheel rolling radius (m): the Hertz constant's default and a wheel "
                        "flat's repeat distance; default "
                        f"{DEFAULT_WHEEL_RADIUS_M:g}")
    p.add_argument("--hertz-constant", type=_finite("hertz constant", 0.0, True),
                   metavar="N/M^1.5", help="C_H of F = C_H delta^1.5 (default: Hertz theory for "
                                           "the wheel radius on a 60E1 head, 0.30 m crown)")
    p.add_argument("--roughness", default="none", metavar="SPEC",
                   help="none | sine:WAVELENGTH_M:AMPLITUDE_M | dip:DEPTH_M:LENGTH_M:POSITION_M "
                        "| flat:DEPTH_M:LENGTH_M:POSITION_M[:WHEEL] | "
                        "random:iso3095|SPECTRUM.csv[:SEED[:OFFSET_DB]]")
    p.add_argument("--dt", type=_finite("dt", 0.0, True), default=2.5e-5, metavar="S",
                   help="time step (s), default 25 us")
    p.add_argument("--output-every", type=int, default=0, metavar="STEPS",
                   help="steps between output rows (default: at most 5000 rows)")
    p.add_argument("--window-bays", type=int, metavar="N",
                   help="simulate a window of N bays (even, >= 10) with absorbing ends that "
                        "travels with the wheels (nonlinear pads): a pass of any length at the "
                        "cost of N bays; default 0, the whole track")
    p.add_argument("--real-time", action="store_true",
                   help=f"the real-time preset: --window-bays {window.REAL_TIME_BAYS} "
                        "(accuracy against the long fixed track: docs/models.md)")
    p.add_argument("--csv", help="write the history CSV here (and *_envelope.csv beside it)")
    p.add_argument("--plot", help="write a PNG plot here")
    p.set_defaults(func=cmd_pass)
