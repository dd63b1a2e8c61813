"""``railpad-sim sweep``: the receptance experiment over ROS 2 without ``ros2 launch``.

Starts the installed ``track_node`` (``real_time_factor`` 0: as fast as the machine allows,
``command.restart_from_rest``: every point from rest, repeatable; ``command.hold_when_settled_s``:
no steps spent on a finished point; with
``--nodes K`` K of them in namespaces ``/track_1`` ... ``/track_K``) and ``sweep_node`` as
separate processes on one parameters file, streams the sweep's progress, stops the track_nodes
(SIGINT) once the sweep_node has logged ``sweep finished`` (or at its exit) and returns the
sweep's exit code. ``ROS_DOMAIN_ID`` is a private one unless
set; discovery stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). Ctrl-C (or
SIGTERM) stops both cleanly; the MCAP file is closed with everything recorded so far.

Command-line options override the YAML's ``sweep_node`` parameters through ``-p`` ros-args.
This module does not import rclpy at import time (the command line must not need it).
"""
from __future__ import annotations

import argparse
import fcntl
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from railpad_sim.cli.args import (
    LOAD_BOUNDS,
    UsageError,
    add_config_option,
    finite,
    parse_frequencies,
)
from railpad_sim.errors import RailpadSimError
from railpad_sim.io.config import default_config_path, load_section, load_track_config
from railpad_sim.io.report import check_output_path
from railpad_sim.io.vehicle_file import load_vehicle
from railpad_sim.model.vehicle import assemble
from railpad_sim.solve.transfer import (
    POINTS_PER_BAND,
    band_frequencies,
    decay_config,
    nominal_band,
    third_octave_bands,
)
from railpad_sim.sweep.config import SweepConfig
from railpad_sim.sweep.track_settings import READY_MARK

NODE_NAMES = ("track_node", "sweep_node")
MAX_NODES = 8
#: track_node settings for a sweep: as fast as possible (commands are taken between 100-step
#: pieces, so the 50 ms chunk only sets how often the node's executor runs and a batch is cut);
#: a sample batch ends where the point has settled by the sweep's own rule
#: (:func:`track_node_overrides`), so that the sweep learns it within 100 steps, and stepping
#: then waits (up to 0.25 s) for the next point's command instead of spending steps and
#: messages on the finished one; batches can otherwise be long (2000 samples: fewer messages,
#: each of which costs the sweep_node's share of the cores, which the track_nodes need); every
#: point a fresh experiment from rest (repeatable results whatever node runs it; no wait after
#: a static load step); /clock at 20 Hz and the displacement and pad-force snapshots at 5 Hz
TRACK_NODE_OVERRIDES = {"real_time_factor": 0.0, "chunk_period_s": 0.05,
                        "publish.samples_per_message": 2000,
                        "publish.end_batch_when_settled": True,
                        "publish.clock_rate_Hz": 20.0, "publish.array_rate_Hz": 5.0,
                        "command.restart_from_rest": True,
                        "command.hold_when_settled_s": 0.25}
#: the sweep_node's line once its last point is done (its reports follow): the track_nodes are
#: stopped then rather than left stepping while the plot is drawn
FINISHED_MARK = "sweep finished:"
#: the longest a track_node may take to start (a first run compiles its kernels)
READY_TIMEOUT_S = 600.0
DEFAULT_FILES = {"mcap": "sweep.mcap", "plot": "receptance.png", "csv": "receptance.csv"}
#: those of a speed sweep (--speeds): the dynamic amplification over speed
SPEED_FILES = {"mcap": "sweep.mcap", "plot": "speed_sweep.png", "csv": "speed_sweep.csv"}


def register(sub) -> None:
    s = sub.add_parser(
        "sweep", help="receptance sweep over ROS 2: track_node + sweep_node, recorded to MCAP",
        description="Run track_node and sweep_node as separate processes on one parameters file "
                    "(--config, default the packaged one): every static load x every frequency, "
                    "amplitude and phase at the load point, recorded to one MCAP file. Options "
                    "override the file's sweep_node parameters.")
    s.add_argument("--out", metavar="DIR",
                   help="write DIR/sweep.mcap, DIR/receptance.png and DIR/receptance.csv")
    s.add_argument("--mcap", metavar="PATH", help="MCAP file (default: the YAML's "
                   "output.mcap_path, or DIR/sweep.mcap with --out)")
    s.add_argument("--plot", metavar="PATH", help="receptance plot (PNG)")
    s.add_argument("--csv", metavar="PATH", help="receptance CSV")
    s.add_argument("--load", nargs="+", type=finite("load", **LOAD_BOUNDS), metavar="N",
                   help="static loads (N) (default: the YAML's static_loads_N)")
    s.add_argument("--freq", nargs="+", metavar="SPEC",
                   help="START:STOP:STEP (Hz, stop included) or a list of frequencies (Hz)")
    s.add_argument("--decay", nargs=2, metavar=("LOW_HZ", "HIGH_HZ"),
                   type=finite("decay band", 1.0, False, 20000.0),
                   help="also record the transfer responses at the EN 15461 positions on the "
                   "track of 'railpad-sim decay' (absorbing ends, load at mid-span), for the "
                   "decay rate per one-third-octave band (nominal centres LOW_HZ..HIGH_HZ) "
                   "that 'railpad-sim analyze' computes; without --freq the sweep runs the "
                   f"{POINTS_PER_BAND} frequencies per band of 'railpad-sim decay'")
    s.add_argument("--speeds", nargs="+", metavar="V",
                   help="a speed sweep instead: one moving-wheel pass per static load (--load, "
                   "static wheel loads N) x speed (m/s), e.g. --speeds 10,20,30 (the track "
                   "nodes' wheel.* parameters make the pass)")
    s.add_argument("--vehicle", nargs="+", metavar="NAME|FILE",
                   help="speed sweep: roll this vehicle (a library vehicle or a vehicle file; "
                   "several make a train) instead of the wheel.* wheels: the track nodes' "
                   "wheel.vehicle; its static wheel load (gravity through its suspension) is "
                   "the sweep's one static load (no --load)")
    s.add_argument("--pass-distance", type=finite("pass-distance", 1e-3, False, 1e5),
                   metavar="M", help="speed sweep: distance each pass rolls (m, >= 1 mm) (the "
                   "track nodes' wheel.distance_m; default: the YAML's)")
    s.add_argument("--amplitude", type=finite("amplitude", 0.0, True, LOAD_BOUNDS["high"]),
                   metavar="N", help="harmonic amplitude P1 (N) (default: the YAML's "
                   "amplitude_N)")
    s.add_argument("--timeout", type=finite("timeout", 0.0, True, 86400.0), metavar="S",
                   help="per-point timeout (s) (default: the YAML's point_timeout_s)")
    s.add_argument("--pad-model", choices=("linearised", "nonlinear"),
                   help="the track nodes' pad.dynamic_model (default: the YAML's)")
    s.add_argument("--discovery-range", choices=[r.lower() for r in DISCOVERY_RANGES],
                   default="localhost", help="ROS_AUTOMATIC_DISCOVERY_RANGE of the nodes: "
                   "localhost (default: no participant off this machine sees them) or subnet")
    s.add_argument("--force", action="store_true",
                   help="replace an existing MCAP file (default: refuse, one-line error)")
    s.add_argument("--nodes", type=_node_count, default=1, metavar="K",
                   help=f"track_node processes sharing the points, 1..{MAX_NODES} (default 1)")
    add_config_option(s)
    s.set_defaults(func=cmd_sweep)


def _node_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= MAX_NODES:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: an integer from 1 to "
                                         f"{MAX_NODES}")
    return value


PACKAGE = "railpad_sim"


def executable_dirs() -> list:
    """Where this installation's executables are, most specific first: the installation prefix
    this very package was imported from (``<prefix>/lib/railpad_sim``, where colcon and ``ros2
    run`` put them, and ``<prefix>/bin``, where pip does), the ament index's prefix of the
    package (a sourced ROS 2 workspace), and the running Python's own ``bin``."""
    # .../site-packages
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    prefixes = []
    parts = here.split(os.sep)
    if len(parts) >= 4 and parts[-1] in ("site-packages", "dist-packages") and \
            parts[-2].startswith("python") and parts[-3] in ("lib", "lib64", "local"):
        prefixes.append(os.sep.join(parts[:-3]))
    try:
        from ament_index_python.packages import get_package_prefix
        prefixes.append(get_package_prefix(PACKAGE))
    except Exception:      # no ament index, or the package is not in it
        pass
    dirs = []
    for prefix in prefixes:
        dirs += [os.path.join(prefix, "lib", PACKAGE), os.path.join(prefix, "bin")]
    dirs.append(os.path.dirname(sys.executable))
    return list(dict.fromkeys(os.path.normpath(d) for d in dirs))


def executable(name: str) -> str:
    """An installed executable of this package (:func:`executable_dirs`, then PATH)."""
    for folder in executable_dirs():
        path = os.path.join(folder, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    found = shutil.which(name)
    if not found:
        raise RailpadSimError(f"executable {name!r} is not installed: not in "
                              f"{', '.join(executable_dirs())} nor on PATH (pip install the "
                              "package, or colcon build it and source install/setup.bash)")
    return found


def _yaml_value(value) -> str:
    """A ``-p name:=value`` value: YAML as rcl reads it (strings single-quoted)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, float):
        text = repr(value)      # YAML 1.1 reads 5e-324 or 1e-05 (no '.') as a string
        if "e" in text and "." not in text:
            text = text.replace("e", ".0e", 1)
        return text
    return str(value)


def track_node_overrides(sweep_flat: dict) -> dict:
    """The track_node parameters of a sweep: :data:`TRACK_NODE_OVERRIDES` and the sweep_node's
    ``settling.*`` values (``sweep_flat``: its flattened parameters), with which the track_nodes
    end a sample batch where the sweep will find the point settled."""
    return {**TRACK_NODE_OVERRIDES,
            **{k: v for k, v in sweep_flat.items() if k.startswith("settling.")}}


def sweep_overrides(args, flat: dict) -> dict:
    """The ``sweep_node`` parameters the command line sets (validated with the YAML's)."""
    over: dict = {}
    vehicle = getattr(args, "vehicle", None)
    if vehicle:
        if not (args.speeds or flat.get("speeds_m_s")) or args.load:
            raise UsageError(f"argument --vehicle: {' '.join(vehicle)} is not allowed: in a "
                             "speed sweep (--speeds), without --load (the vehicle's static "
                             "wheel load is the sweep's)")
        model = assemble([load_vehicle(v) for v in vehicle])
        over["static_loads_N"] = [float(np.max(model.static_wheel_loads_N()))]
    if args.load:
        over["static_loads_N"] = [float(v) for v in args.load]
    if args.freq:
        over["frequency.list_Hz"] = [float(v) for v in parse_frequencies(args.freq)]
    if args.speeds:
        try:
            over["speeds_m_s"] = launch_list("--speeds", " ".join(args.speeds))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    if args.decay:
        over.update(decay_frequencies(args, flat))
    if args.amplitude is not None:
        over["amplitude_N"] = float(args.amplitude)
    if args.timeout is not None:
        over["point_timeout_s"] = float(args.timeout)
    if args.force:
        over["output.overwrite"] = True
    files = SPEED_FILES if over.get("speeds_m_s") or flat.get("speeds_m_s") else DEFAULT_FILES
    paths = {}
    if args.out:
        paths = {k: os.path.join(args.out, v) for k, v in files.items()}
    for key in DEFAULT_FILES:
        if getattr(args, key):
            paths[key] = getattr(args, key)
    for key, name in (("mcap", "output.mcap_path"), ("plot", "output.plot_path"),
                      ("csv", "output.csv_path")):
        value = paths.get(key, flat.get(name))
        if value and key not in paths and os.path.basename(value) == DEFAULT_FILES[key]:
            value = os.path.join(os.path.dirname(value), files[key])   # the YAML's default
        if value:
            over[name] = os.path.abspath(value)
    over["track_namespaces"] = namespaces(args.nodes)
    merged = dict(flat)
    merged.update(over)
    try:
        SweepConfig.from_flat(merged)
    except ValueError as exc:       # ConfigError: field, value, allowed range
        raise UsageError(str(exc)) from None
    return over


def decay_frequencies(args, flat: dict) -> dict:
    """The sweep_node parameters of ``--decay LOW HIGH``: without ``--freq`` the frequencies of
    ``railpad-sim decay`` (:func:`railpad_sim.solve.transfer.band_frequencies` of the bands); with
    it, UsageError unless every band holds at least one of them."""

    low, high = args.decay
    if high < low or args.speeds or flat.get("speeds_m_s"):
        raise UsageError(f"argument --decay: {low:g} {high:g} is not allowed: LOW_HZ <= HIGH_HZ, "
                         "in a receptance sweep (not --speeds)")
    fc = third_octave_bands(low, high)
    if not args.freq:
        return {"frequency.list_Hz": [float(f) for f in band_frequencies(fc).ravel()]}
    f = parse_frequencies(args.freq)
    empty = [nominal_band(c) for c in fc
             if not np.any((f >= c * 10 ** -0.05) & (f < c * 10 ** 0.05))]
    if empty:
        raise UsageError(f"argument --freq: no frequency in the one-third-octave band(s) "
                         f"{', '.join(f'{b:g}' for b in empty)} Hz that --decay {low:g} {high:g} "
                         "asks for (leave --freq out: the sweep then runs the frequencies of "
                         "railpad-sim decay)")
    return {}


def decay_track_overrides(config_path: str, frequencies_Hz) -> dict:
    """The track_node parameters of ``--decay``: the track ``railpad-sim decay`` computes on
    (:func:`railpad_sim.solve.transfer.decay_config` up to the highest frequency: absorbing ends,
    the excitation at mid-span, as long as the positions need, the mesh rule's mesh) and the
    transfer samples at the EN 15461 positions."""
    g = decay_config(load_track_config(config_path), float(max(frequencies_Hz))).geometry
    return {"track.ends": g.ends, "track.bays": g.bays, "track.load_offset_m": g.load_offset_m,
            "track.elements_per_bay": g.elements_per_bay, "publish.decay_positions": True}


def launch_list(name: str, text: str, frequencies: bool = False) -> list:
    """A launch argument's numbers (separated by spaces or commas; frequencies also as
    START:STOP:STEP, as ``--freq``); [] for an empty one. ValueError naming the argument, the
    value and what is allowed, for anything else."""
    items = [t for t in text.replace(",", " ").split() if t]
    if not items:
        return []
    try:
        if frequencies:
            return [float(f) for f in parse_frequencies(items)]
        return [finite(name)(t) for t in items]
    except (UsageError, argparse.ArgumentTypeError) as exc:
        raise ValueError(f"{name} = {text!r} is not allowed: {exc}") from None


#: ROS domain ids a sweep may take for itself (0 and the ids above 101 are left to others)
DOMAIN_IDS = range(1, 102)
DISCOVERY_RANGES = ("LOCALHOST", "SUBNET")


def claim_domain(start: int):
    """A ROS domain id no other ``railpad-sim sweep`` on this machine holds, and the open lock
    file that holds it for this process (closed, the id is free again; a killed process frees
    it too). Tries ``start`` first, then the next ids of :data:`DOMAIN_IDS`."""
    folder = os.path.join(tempfile.gettempdir(), "railpad-sim-domains")
    os.makedirs(folder, exist_ok=True)
    try:
        os.chmod(folder, 0o1777)       # shared by every user's sweeps
    except OSError:
        pass
    ids = list(DOMAIN_IDS)
    first = ids.index(start) if start in ids else 0
    for domain in ids[first:] + ids[:first]:
        try:
            fh = open(os.path.join(folder, f"{domain}.lock"), "a")
        except OSError:
            continue                   # another user's lock file: taken
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fh
        except OSError:
            fh.close()
    raise RailpadSimError(f"every ROS domain id {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} is "
                          "held by another railpad-sim sweep: set ROS_DOMAIN_ID")


def _die_with_parent(parent: int):
    """For Popen's preexec_fn: the child gets SIGTERM when this process dies, however it dies
    (Linux prctl PR_SET_PDEATHSIG; elsewhere a no-op), so no track_node outlives its sweep."""
    def set_up():
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM, 0, 0, 0)       # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            return
        if os.getppid() != parent:      # the parent died before the prctl took
            os._exit(1)
    return set_up


def namespaces(count: int) -> list:
    return ["/"] if count == 1 else [f"/track_{i + 1}" for i in range(count)]


def cmd_sweep(args) -> int:
    config = os.path.abspath(args.config or default_config_path())
    load_track_config(config)                       # a bad track section: one line, exit 2
    sweep_flat = load_section(config, "sweep_node")
    over = sweep_overrides(args, sweep_flat)
    over["track_config"] = config
    exes = {name: executable(name) for name in NODE_NAMES}
    for name, arg in (("output.mcap_path", "--mcap"), ("output.plot_path", "--plot"),
                      ("output.csv_path", "--csv")):
        if over.get(name):
            check_output_path(over[name], arg if getattr(args, arg[2:]) else
                              ("--out" if args.out else name), plot=arg == "--plot",
                              overwrite=arg != "--mcap" or args.force or
                              bool(sweep_flat.get("output.overwrite")), create_dir=True)

    env = dict(os.environ)
    domain_lock = None
    if not env.get("ROS_DOMAIN_ID"):
        domain, domain_lock = claim_domain(1 + os.getpid() % 100)
        env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = args.discovery_range.upper()
    env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] [{name}]: {message}")
    if sys.stderr.isatty():      # the sweep_node's log reaches the terminal through a pipe
        env.setdefault("RCUTILS_COLORIZED_OUTPUT", "1")
    track_over: dict = {}
    if args.decay:
        track_over = decay_track_overrides(config, SweepConfig.from_flat(
            {**sweep_flat, **over}).frequencies_Hz)
        print(f"railpad-sim sweep: --decay: the track of railpad-sim decay (ends "
              f"{track_over['track.ends']}, {track_over['track.bays']} bays, load at mid-span "
              f"{track_over['track.load_offset_m']:g} m off the middle pad, "
              f"{track_over['track.elements_per_bay']} elements per bay), transfer samples at "
              "the EN 15461 positions", file=sys.stderr, flush=True)
    ns_list = over["track_namespaces"]
    print(f"railpad-sim sweep: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, {len(ns_list)} "
          f"track_node(s), config {config}", file=sys.stderr, flush=True)

    sweep_cmd = [exes["sweep_node"], "--ros-args", "--params-file", config]
    for name, value in over.items():
        sweep_cmd += ["-p", f"{name}:={_yaml_value(value)}"]
    logdir = tempfile.mkdtemp(prefix="railpad-sim-sweep-")
    tracks = []
    interrupted = False
    # Ctrl-C and SIGTERM stop the sweep cleanly, even if this process inherited them ignored
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT,
                                                                       signal.SIGTERM)}
    sweep = relay = None
    try:
        for ns in ns_list:
            log = open(os.path.join(logdir, f"track_node{ns.replace('/', '_')}.log"), "w+")
            cmd = [exes["track_node"], "--ros-args", "--params-file", config]
            for name, value in {**track_node_overrides(sweep_flat), **track_over}.items():
                cmd += ["-p", f"{name}:={_yaml_value(value)}"]
            if args.pad_model:
                cmd += ["-p", f"pad.dynamic_model:={args.pad_model}"]
            if args.pass_distance:
                cmd += ["-p", f"wheel.distance_m:={_yaml_value(float(args.pass_distance))}"]
            if getattr(args, "vehicle", None):
                cmd += ["-p", f"wheel.vehicle:={'+'.join(args.vehicle)}"]
            if ns != "/":
                cmd += ["-r", f"__ns:={ns}"]
                if len(ns_list) > 1:      # one simulated time per node: <ns>/clock
                    cmd += ["-r", f"/clock:={ns}/clock"]
            tracks.append((ns, log, subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                preexec_fn=_die_with_parent(os.getpid()))))
        code = _wait_ready(tracks, READY_TIMEOUT_S)
        if code:
            return code
        # own sessions: a terminal's Ctrl-C reaches this process only, which passes
        # exactly one SIGINT on to each child; and each child dies with this process
        sweep = subprocess.Popen(sweep_cmd, env=env, start_new_session=True,
                                 stderr=subprocess.PIPE, text=True, errors="replace",
                                 preexec_fn=_die_with_parent(os.getpid()))
        finished = threading.Event()
        relay = threading.Thread(target=_relay, args=(sweep.stderr, finished), daemon=True)
        relay.start()
        code = _wait(sweep, tracks, finished)
    except KeyboardInterrupt:
        interrupted = True
        code = 130
        if sweep is not None:
            print("railpad-sim sweep: interrupted; stopping sweep_node (the MCAP is closed "
                  "with what was recorded)", file=sys.stderr, flush=True)
            code = _stop(sweep, timeout=60.0)
            code = code if code not in (0, None) else 130
    finally:
        if relay is not None:
            relay.join(5.0)          # the sweep_node's last lines (it has exited or was stopped)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for ns, log, proc in tracks:
            rc = _stop(proc, timeout=20.0)
            if rc not in (0, None) and not interrupted:
                print(f"railpad-sim sweep: track_node {ns} exited with code {rc}; its log:\n"
                      + _tail(log), file=sys.stderr, flush=True)
            log.close()
        shutil.rmtree(logdir, ignore_errors=True)
        if domain_lock is not None:
            domain_lock.close()
    return code


def _wait_ready(tracks, timeout_s: float) -> int:
    """Wait until every track_node has logged its ready line (a first run on a machine
    compiles the stepper's kernels before it, about a minute: longer than the sweep_node's wait
    for its track nodes). 0 when all are ready; a track_node that exits first, or is not ready
    in ``timeout_s``, is reported with its log (exit code 1)."""
    start = time.monotonic()
    told = False
    waiting = list(tracks)
    while waiting:
        for item in list(waiting):
            ns, log, proc = item
            log.flush()
            with open(log.name, errors="replace") as f:
                if READY_MARK in f.read():
                    waiting.remove(item)
                    continue
            if proc.poll() is not None:     # reported with its log when the nodes stop
                return 1
        if not waiting:
            break
        waited = time.monotonic() - start
        if waited > timeout_s:
            print(f"railpad-sim sweep: track_node {waiting[0][0]} not ready after "
                  f"{timeout_s:g} s; its log:\n" + _tail(waiting[0][1]), file=sys.stderr,
                  flush=True)
            return 1
        if waited > 5.0 and not told:
            print(f"railpad-sim sweep: waiting for {len(waiting)} track_node(s) to start (a "
                  "first run compiles their kernels: about a minute)", file=sys.stderr,
                  flush=True)
            told = True
        time.sleep(0.1)
    return 0


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _relay(stream, finished: threading.Event) -> None:
    """Pass the sweep_node's log through to ours; set ``finished`` at its FINISHED_MARK line.

    Reads to the end whatever happens to our own stderr (a closed pipe, say): an undrained
    pipe would block the sweep_node in its next log call."""
    out = True
    for line in stream:
        if out:
            try:
                sys.stderr.write(line)
                sys.stderr.flush()
            except (OSError, ValueError):
                out = False
        if FINISHED_MARK in line:
            finished.set()


def _wait(sweep, tracks, finished: threading.Event) -> int:
    """The sweep's exit code; if every track_node dies first, say why and stop the sweep.
    Once the sweep has finished its points the track_nodes are stopped (SIGINT)."""
    stopped = False
    while True:
        try:
            code = sweep.wait(timeout=0.1)
        except subprocess.TimeoutExpired:
            pass
        else:
            return _killed(code) if code < 0 else code
        if finished.is_set() and not stopped:
            stopped = True
            for _, _, p in tracks:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            continue
        if stopped:
            continue
        if tracks and all(p.poll() is not None for _, _, p in tracks):
            for ns, log, p in tracks:
                print(f"railpad-sim sweep: track_node {ns} exited with code {p.returncode} "
                      f"before the sweep finished; its log:\n" + _tail(log),
                      file=sys.stderr, flush=True)
            _stop(sweep, timeout=60.0)
            return 1


def _killed(code: int) -> int:
    """Say that sweep_node died of signal ``-code``; the shell's exit code for it (128 + N)."""
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = f"signal {-code}"
    print(f"railpad-sim sweep: sweep_node was killed by {name} (signal {-code}) before it "
          "finished; the recording may be cut short (railpad-sim repair FILE.mcap)",
          file=sys.stderr, flush=True)
    return 128 - code


def _stop(proc, timeout: float):
    """SIGINT, wait, then SIGKILL; the exit code."""
    if proc.poll() is None:
        try:
            proc.send_signal(signal.SIGINT)
        except ProcessLookupError:
            pass
    end = time.monotonic() + timeout
    while True:
        try:
            return proc.wait(timeout=max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait()
        except KeyboardInterrupt:        # a second Ctrl-C: keep waiting, it is closing
            continue


def _tail(log, lines: int = 15) -> str:
    try:
        log.flush()
        log.seek(0)
        text = log.read().splitlines()
    except (OSError, ValueError):
        return "  (no log)"
    return "\n".join("  " + t for t in text[-lines:]) or "  (empty)"
