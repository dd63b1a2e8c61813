"""The parameters of ``track_node`` as ROS-free parameter groups (names, defaults, ranges,
descriptions): read by the node itself, and by ``sweep_node`` and the recording's metadata to
describe a track_node it talks to (neither node imports the other)."""
from __future__ import annotations

import dataclasses
import re

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.io.features_file import TrackFeatures
from railpad_sim.model.params import ParamGroup, param
from railpad_sim.solve.steady import SettlingCriteria
from railpad_sim.solve.track_config import TRACK_GROUPS
from railpad_sim.solve.transfer import decay_positions_m
from railpad_sim.sweep.pass_session import WheelParams
from railpad_sim.sweep.simulation import LOAD_LIMIT_N

#: how track_node's log line begins once it steps and publishes (a launcher waits for it)
READY_MARK = "track_node ready:"
#: slowest pacing other than 0 (simulated s per wall s)
MIN_REAL_TIME_FACTOR = 1e-3


@dataclasses.dataclass(frozen=True)
class Integration(ParamGroup):
    section = "integration"
    dt_s: float = param(2.5e-5, "time step (s); 40 steps per period of 1000 Hz",
                        low=1e-7, high=0.1)
    min_steps_per_period: int = param(20, "fewest steps per load period a command may ask for",
                                      low=4, high=100000)


@dataclasses.dataclass(frozen=True)
class Pacing(ParamGroup):
    section = ""
    real_time_factor: float = param(1.0, "simulated s per wall s; 0 = as fast as possible",
                                    low=0.0, high=1e6)
    chunk_period_s: float = param(0.05, "wall time between stepping chunks (s)",
                                  low=1e-4, high=1.0)

    def __post_init__(self):
        super().__post_init__()
        if 0 < self.real_time_factor < MIN_REAL_TIME_FACTOR:     # 5e-324: a step per 1e316 y
            raise ConfigError("real_time_factor", self.real_time_factor,
                              f"0 (as fast as possible) or {MIN_REAL_TIME_FACTOR:g} to 1e+06")


@dataclasses.dataclass(frozen=True)
class Publishing(ParamGroup):
    section = "publish"
    samples_per_message: int = param(2000, "most load-point samples in one message",
                                     low=1, high=1000000)
    array_rate_Hz: float = param(20.0, "wall rate of displacement / pad-force arrays (Hz)",
                                 low=0.0, high=1000.0)
    clock_rate_Hz: float = param(100.0, "highest wall rate of /clock (Hz); 0 = no /clock at "
                                 "all (another node owns the simulated time)",
                                 low=0.0, high=10000.0)
    status_rate_Hz: float = param(1.0, "wall rate (Hz) of status/real_time_factor, ~/status and "
                                  "/diagnostics (simulated time, load in force, paused/holding, "
                                  "real-time factor, pad separations, Newton counters)",
                                  low=0.01, high=100.0)
    qos_depth: int = param(1000, "history depth of the load-point sample stream",
                           low=1, high=100000)
    end_batch_when_settled: bool = param(
        False, "true: under a harmonic command a sample batch also ends (within 100 steps) "
        "where the settling.* checks, the sweep_node's, find the load point's response steady, "
        "so that a sweep learns it without waiting for a full batch; the motion is unchanged")
    decay_positions: bool = param(
        False, "true: also publish, batched as the load-point samples, the rail displacement "
        "at the EN 15461 decay-rate positions (railpad_sim.solve.transfer.POSITIONS_SPANS pad "
        "spacings from the load, 0 to 66 spans) on transfer/samples; the rail must reach them")
    visualization: bool = param(
        False, "true: also publish, at array_rate_Hz, rail/markers (visualization_msgs/"
        "MarkerArray: the deflected rail exaggerated, the pads coloured by force, the wheels "
        "of a pass), rail/cloud (sensor_msgs/PointCloud2, one point per pad), "
        "load_point/displacement (PointStamped) and wheel/contact_force (WrenchStamped, during "
        "a pass), stamped in simulated time in frame_id")
    frame_id: str = param("track", "frame of the visualisation's headers: x along the rail "
                          "from its left end, z up", text="a frame name (letters, digits, _ "
                          "and /, not empty)")
    marker_displacement_scale: float = param(
        1000.0, "exaggeration of the rail's displacement in rail/markers (drawn at z = -scale "
        "x w; 1000: 1 mm shows as 1 m)", low=0.0, high=1e7)
    marker_force_max_N: float = param(
        100e3, "pad force (N) at the red end of the pads' colours (blue: 0 N)", low=0.0,
        high=1e8, low_open=True)

    def __post_init__(self):
        super().__post_init__()
        if not re.fullmatch(r"[A-Za-z0-9_/]+", self.frame_id):
            raise ConfigError("publish.frame_id", self.frame_id,
                              "a frame name (letters, digits, _ and /, not empty)")


@dataclasses.dataclass(frozen=True)
class InitialLoad(ParamGroup):
    section = "load"
    static_N: float = param(0.0, "static load P0 (N) at start-up", low=-LOAD_LIMIT_N,
                            high=LOAD_LIMIT_N)
    amplitude_N: float = param(0.0, "harmonic amplitude P1 (N) at start-up", low=-LOAD_LIMIT_N,
                               high=LOAD_LIMIT_N)
    frequency_Hz: float = param(0.0, "harmonic frequency f0 (Hz) at start-up; 0 or within "
                                "the limits of integration.dt_s", low=0.0, high=1e5)


@dataclasses.dataclass(frozen=True)
class Commands(ParamGroup):
    section = "command"
    restart_from_rest: bool = param(
        False, "true: every accepted load command restarts the track at rest in the static "
        "equilibrium of its P0, harmonic at phase zero (a repeatable experiment per command, as "
        "sweeps use); false: the motion carries over from the previous command (live use)")
    hold_when_settled_s: float = param(
        0.0, "wall s: once the load-point response to a harmonic command is steady by the "
        "settling.* checks, stepping stops (simulated time stands still) for up to this long "
        "or until the next load command, whichever comes first, then goes on (a sweep's node "
        "spends no steps on a finished point); 0 = never stop", low=0.0, high=60.0)


@dataclasses.dataclass(frozen=True)
class Stepping(ParamGroup):
    section = "step"
    count: int = param(100, "steps taken by one call of the step service (in pieces of a "
                       "chunk, the node answering in between)", low=1, high=10000000)


#: the fields of a load command and the load.* parameters that set them
LOAD_PARAMS = {"static_load_N": "load.static_N", "amplitude_N": "load.amplitude_N",
               "frequency_Hz": "load.frequency_Hz"}

MODEL_GROUPS = TRACK_GROUPS + (TrackFeatures, Integration)
NODE_GROUPS = (Pacing, Publishing, InitialLoad, Commands, Stepping, SettlingCriteria, WheelParams)
ALL_GROUPS = MODEL_GROUPS + NODE_GROUPS


def transfer_positions_m(config, publishing: Publishing):
    """The positions (m from the load point) whose rail displacement a track_node with these
    ``publish.*`` settings publishes on ``transfer/samples``: those of the EN 15461 decay rate
    (:func:`railpad_sim.solve.transfer.decay_positions_m` of the pad spacing), or none."""

    if not publishing.decay_positions:
        return np.empty(0)
    return decay_positions_m(config.geometry.pad_spacing_m)

