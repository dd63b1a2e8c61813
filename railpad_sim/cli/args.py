"""What the command-line entry points share: the usage error, argparse number types, the
``--freq`` list, the ``--config`` option, the progress line and the track of ``--config``.

Imported by ``cli`` and by every subcommand module (analysis, sweep_launch, pass_cli), so that
none of them imports ``cli``: the subcommands do not depend on the top-level parser.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import sys
import time
from typing import TypedDict

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.io.config import load_track_config
from railpad_sim.io.features_file import load_features
from railpad_sim.io.report import check_output_path
from railpad_sim.model.params import check_number
from railpad_sim.sweep.simulation import (
    FREQUENCY_RANGE_HZ,
    LOAD_LIMIT_N,
    MAX_POINTS,
    frequency_range,
)

EXIT_USAGE = 2


class UsageError(Exception):
    """A bad argument: printed on one line, exit code 2."""


class ArgumentParser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # "-1e7" is a number, not an option (argparse < 3.13 knows only "-1" and "-1.5")
        self._negative_number_matcher = re.compile(
            r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)

    def error(self, message):
        raise UsageError(message)


def finite(name: str, low: float | None = None, low_open: bool = False,
            high: float | None = None, integer: bool = False):
    """An argparse type: a finite number (``integer``: an integer) in the bounds."""
    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        try:
            return check_number(name, value, low=low, high=high, low_open=low_open,
                                integer=integer)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: {exc.allowed}") from None
    parse.__name__ = name
    return parse


#: most time steps of one ``response`` run
MAX_RESPONSE_STEPS = 10_000_000
#: fewest time steps per period of ``response``'s harmonic load (``--frequency``)
MIN_RESPONSE_STEPS_PER_PERIOD = 8
#: the bounds of a static load given on the command line (N)
class Bounds(TypedDict):
    """Keyword bounds of :func:`finite`."""
    low: float
    high: float


LOAD_BOUNDS: Bounds = {"low": -LOAD_LIMIT_N, "high": LOAD_LIMIT_N}


def parse_frequencies(spec: list[str]) -> np.ndarray:
    """``start:stop:step`` (Hz, stop included) or a list of frequencies (Hz), all within
    FREQUENCY_RANGE_HZ, at most MAX_POINTS in all (counted before they are made)."""
    low, high = FREQUENCY_RANGE_HZ
    out: list = []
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
            if not all(map(math.isfinite, (start, stop, step))) or start < low or step <= 0 \
                    or stop < start or stop > high:
                raise UsageError(f"argument --freq: {item!r} is not allowed: {low:g} <= START "
                                 f"<= STOP <= {high:g} and STEP > 0, in Hz")
            try:
                out.extend(frequency_range(start, stop, step, "--freq"))
            except ConfigError as exc:
                raise UsageError(f"argument --freq: {item!r} is not allowed: "
                                 f"{exc.allowed}") from None
        else:
            try:
                out.append(finite("frequency", low, high=high)(item))
            except argparse.ArgumentTypeError as exc:
                raise UsageError(f"argument --freq: {exc}") from None
        if len(out) > MAX_POINTS:
            raise UsageError(f"argument --freq: {len(out)} frequencies are not allowed: at "
                             f"most {MAX_POINTS}")
    return np.asarray(out, dtype=float)


def check_outputs(args, csv_siblings=()) -> None:
    """Every output file of ``args`` (``--csv``, ``--plot``, with the CSV's ``csv_siblings``
    suffixes beside it) tried by opening it before the work starts (ConfigError otherwise)."""

    csv, plot = getattr(args, "csv", None), getattr(args, "plot", None)
    if csv:
        check_output_path(csv, "--csv")
        stem, ext = os.path.splitext(csv)
        for suffix in csv_siblings:
            check_output_path(f"{stem}{suffix}{ext or '.csv'}", "--csv")
    if plot:
        check_output_path(plot, "--plot", plot=True)


def progress(label: str, unit: str = "points", every_s: float = 0.25):
    """A progress line on stderr, rewritten at most every ``every_s`` and at the end."""
    start = time.monotonic()
    last = [-every_s]

    def report(done: int, total: int):
        now = time.monotonic()
        if done != total and now - last[0] < every_s:
            return
        last[0] = now
        elapsed = now - start
        eta = elapsed / done * (total - done) if done else float("nan")
        print(f"\r{label}: {done}/{total} {unit}, {elapsed:.1f} s, ETA {eta:.1f} s",
              end="\n" if done == total else "", file=sys.stderr, flush=True)
    return report


def track_config(args):
    """The track config of ``--config``, with ``--features`` and ``--pad-model`` (if given)
    in force."""

    config = load_track_config(args.config)
    if getattr(args, "features", None):
        config = dataclasses.replace(config, features=load_features(args.features))
        config.model()      # the features checked against this track now, as a one-line error
    if getattr(args, "pad_model", None):
        config = dataclasses.replace(config, pad_dynamics=dataclasses.replace(
            config.pad_dynamics, dynamic_model=args.pad_model))
    return config


def features_text(features) -> str:
    """The active features (FeatureSpans) as one line: ``kind(keys) at A-B m; ...``."""
    return "; ".join(f"{f.description} at {f.from_m:g}" + (f"-{f.to_m:g}" if f.to_m > f.from_m
                                                           else "") + " m" for f in features)


def note_features(config) -> None:
    """One stderr line naming the track's features, if it has any (the results say so)."""
    features = config.model().active_features
    if features:
        print(f"note: track features: {features_text(features)}", file=sys.stderr)


CONFIG_HELP = "parameters YAML (default: the packaged config/track.yaml)"


def add_config_option(parser) -> None:
    """``--config`` after the subcommand too (``railpad-sim sweep --config F``), as well as
    before it; given in both places, the later one wins."""
    parser.add_argument("--config", default=argparse.SUPPRESS, help=CONFIG_HELP)


def add_features_option(parser) -> None:
    """``--features FILE``: where the track is not uniform (:mod:`railpad_sim.model.features`)."""
    parser.add_argument("--features", metavar="FILE", default=None,
                        help="YAML file with a features: list (pad, sleeper, ballast, "
                             "transition, random, hanging_sleeper, rail_joint; positions in m "
                             "from the rail's left end); replaces the config's "
                             "track.features_file")
