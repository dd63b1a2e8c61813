"""The receptance sweep: track_node(s) + sweep_node on the packaged config/track.yaml.

    ros2 launch railpad_sim sweep.launch.py [config:=FILE] [nodes:=K] [mcap:=PATH]
                                            [plot:=PATH] [csv:=PATH] [out:=DIR]
                                            [loads:="0 50e3"] [frequencies:=10:1000:10]
                                            [speeds:="20 40"] [decay:="100 5000"]
                                            [pad_model:=nonlinear] [amplitude:=N]
                                            [pass_distance:=M]

track_node runs with the settings of ``railpad-sim sweep`` (track_node_overrides: as fast as the
machine allows, sample batches that end, and stepping that waits for the next command, where
a point has settled by the sweep's settling.*, every command a fresh experiment from rest); with
nodes:=K there are K of them in namespaces /track_1 ... /track_K, sharing the points. Empty
mcap/plot/csv keep the config's output.* paths. Everything stops when the sweep_node exits (its
exit code says whether points failed); Ctrl-C closes the MCAP file with what was recorded.
``out:=DIR`` writes DIR/sweep.mcap, DIR/receptance.png and DIR/receptance.csv, as
``railpad-sim sweep --out DIR``;
``loads`` (N) and ``frequencies`` (Hz: START:STOP:STEP or a list, as ``--freq``), separated by
spaces or commas, replace the config's static_loads_N and frequencies; ``speeds`` (m/s) makes it
a speed sweep (one wheel pass per static load x speed: speed_sweep.png/.csv under ``out``).
``decay``, ``pad_model``, ``amplitude`` and ``pass_distance`` are ``railpad-sim sweep``'s
``--decay LOW HIGH``, ``--pad-model``, ``--amplitude`` and ``--pass-distance``; empty keeps the
config's. Without ros2 launch, the same is ``railpad-sim sweep``.
"""
import argparse
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from railpad_sim.cli.args import UsageError
from railpad_sim.cli.sweep import (
    DEFAULT_FILES,
    SPEED_FILES,
    decay_frequencies,
    decay_track_overrides,
    launch_list,
    track_node_overrides,
)
from railpad_sim.io.config import load_section
from railpad_sim.sweep.config import SweepConfig

PACKAGE = "railpad_sim"


def _nodes(context, *args, **kwargs):
    config = LaunchConfiguration("config").perform(context)
    count = int(LaunchConfiguration("nodes").perform(context))
    if not 1 <= count <= 8:
        raise ValueError(f"nodes = {count!r} is not allowed: an integer from 1 to 8")
    namespaces = ["/"] if count == 1 else [f"/track_{i + 1}" for i in range(count)]
    sweep_flat = load_section(config, "sweep_node")
    track_params = track_node_overrides(sweep_flat)
    overrides = {"track_config": config, "track_namespaces": namespaces}
    pad_model = LaunchConfiguration("pad_model").perform(context).strip()
    if pad_model:
        if pad_model not in ("linearised", "nonlinear"):
            raise ValueError(f"pad_model = {pad_model!r} is not allowed: linearised or nonlinear")
        track_params["pad.dynamic_model"] = pad_model
    distance = launch_list("pass_distance", LaunchConfiguration("pass_distance").perform(context))
    if distance:
        if len(distance) != 1 or not 1e-3 <= distance[0] <= 1e5:
            raise ValueError(f"pass_distance = {distance!r} is not allowed: one distance (m) "
                             "from 0.001 to 1e5")
        track_params["wheel.distance_m"] = distance[0]
    amplitude = launch_list("amplitude", LaunchConfiguration("amplitude").perform(context))
    if amplitude:
        if len(amplitude) != 1:
            raise ValueError(f"amplitude = {amplitude!r} is not allowed: one amplitude P1 (N)")
        overrides["amplitude_N"] = amplitude[0]
    speeds = launch_list("speeds", LaunchConfiguration("speeds").perform(context))
    if speeds:
        overrides["speeds_m_s"] = speeds
    files = SPEED_FILES if speeds else DEFAULT_FILES
    out = LaunchConfiguration("out").perform(context)
    for arg, name in (("mcap", "output.mcap_path"), ("plot", "output.plot_path"),
                      ("csv", "output.csv_path")):
        value = LaunchConfiguration(arg).perform(context) or (
            os.path.join(out, files[arg]) if out else "")
        if value:
            overrides[name] = os.path.abspath(value)
    loads = launch_list("loads", LaunchConfiguration("loads").perform(context))
    if loads:
        overrides["static_loads_N"] = loads
    freqs = launch_list("frequencies", LaunchConfiguration("frequencies").perform(context),
                        frequencies=True)
    if freqs:
        overrides["frequency.list_Hz"] = freqs
    decay = launch_list("decay", LaunchConfiguration("decay").perform(context))
    if decay:
        if len(decay) != 2:
            raise ValueError(f"decay = {decay!r} is not allowed: two band centres LOW HIGH (Hz)")
        args = argparse.Namespace(decay=decay, speeds=speeds, freq=[
            str(f) for f in freqs] or None)
        try:
            overrides.update(decay_frequencies(args, sweep_flat))
        except UsageError as exc:
            raise ValueError(str(exc)) from None
        track_params.update(decay_track_overrides(config, SweepConfig.from_flat(
            {**sweep_flat, **overrides}).frequencies_Hz))
    actions = [Node(package=PACKAGE, executable="track_node", name="track_node",
                    namespace=None if ns == "/" else ns, output="screen",
                    parameters=[config, dict(track_params)],
                    remappings=[] if ns == "/" else [("/clock", f"{ns}/clock")])
               for ns in namespaces]
    sweep = Node(package=PACKAGE, executable="sweep_node", name="sweep_node", output="screen",
                 parameters=[config, overrides])
    actions.append(sweep)
    actions.append(RegisterEventHandler(OnProcessExit(
        target_action=sweep,
        on_exit=[EmitEvent(event=Shutdown(reason="sweep_node finished"))])))
    return actions


def generate_launch_description():
    default_config = os.path.join(get_package_share_directory(PACKAGE), "config", "track.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=default_config,
                              description="parameters file (track_node and sweep_node)"),
        DeclareLaunchArgument("nodes", default_value="1",
                              description="track_node processes sharing the points (1..8)"),
        DeclareLaunchArgument("mcap", default_value="",
                              description="MCAP file; empty = the config's output.mcap_path"),
        DeclareLaunchArgument("plot", default_value="",
                              description="receptance PNG; empty = the config's output.plot_path"),
        DeclareLaunchArgument("csv", default_value="",
                              description="receptance CSV; empty = the config's output.csv_path"),
        DeclareLaunchArgument("out", default_value="",
                              description="folder for sweep.mcap, receptance.png and "
                                          "receptance.csv (as railpad-sim sweep --out)"),
        DeclareLaunchArgument("loads", default_value="",
                              description="static loads (N), e.g. '0 50e3'; empty = the "
                                          "config's static_loads_N"),
        DeclareLaunchArgument("frequencies", default_value="",
                              description="frequencies (Hz), START:STOP:STEP or a list; empty "
                                          "= the config's"),
        DeclareLaunchArgument("speeds", default_value="",
                              description="speeds (m/s), e.g. '20 40': a speed sweep of moving "
                                          "wheels (loads: static wheel loads); empty = the "
                                          "receptance sweep"),
        DeclareLaunchArgument("decay", default_value="",
                              description="'LOW HIGH' (Hz): also the EN 15461 decay rates of the "
                                          "one-third-octave bands LOW..HIGH (railpad-sim sweep "
                                          "--decay); empty = none"),
        DeclareLaunchArgument("pad_model", default_value="",
                              description="linearised or nonlinear (the track nodes' "
                                          "pad.dynamic_model); empty = the config's"),
        DeclareLaunchArgument("amplitude", default_value="",
                              description="harmonic amplitude P1 (N); empty = the config's "
                                          "amplitude_N"),
        DeclareLaunchArgument("pass_distance", default_value="",
                              description="speed sweep: distance each pass rolls (m); empty = "
                                          "the config's wheel.distance_m"),
        OpaqueFunction(function=_nodes),
    ])
