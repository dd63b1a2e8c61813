"""The receptance sweep: track_node(s) + sweep_node on the packaged config/track.yaml.

    ros2 launch railpad_sim sweep.launch.py [config:=FILE] [nodes:=K] [mcap:=PATH]
                                            [plot:=PATH] [csv:=PATH] [out:=DIR]
                                            [loads:="0 50e3"] [frequencies:=10:1000:10]
                                            [speeds:="20 40"]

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
Without ros2 launch, the same is ``railpad-sim sweep``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from railpad_sim.cli.sweep import (
    DEFAULT_FILES,
    SPEED_FILES,
    launch_list,
    track_node_overrides,
)
from railpad_sim.io.config import load_section

PACKAGE = "railpad_sim"


def _nodes(context, *args, **kwargs):
    config = LaunchConfiguration("config").perform(context)
    count = int(LaunchConfiguration("nodes").perform(context))
    if not 1 <= count <= 8:
        raise ValueError(f"nodes = {count!r} is not allowed: an integer from 1 to 8")
    namespaces = ["/"] if count == 1 else [f"/track_{i + 1}" for i in range(count)]
    track_params = track_node_overrides(load_section(config, "sweep_node"))
    actions = [Node(package=PACKAGE, executable="track_node", name="track_node",
                    namespace=None if ns == "/" else ns, output="screen",
                    parameters=[config, dict(track_params)],
                    remappings=[] if ns == "/" else [("/clock", f"{ns}/clock")])
               for ns in namespaces]
    overrides = {"track_config": config, "track_namespaces": namespaces}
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
        OpaqueFunction(function=_nodes),
    ])
