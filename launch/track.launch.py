"""One live track_node on the packaged (or a given) parameters file.

    ros2 launch railpad_sim track.launch.py [namespace:=NS] [use_sim_time:=true|false]
                                            [params_file:=FILE] [real_time_factor:=F]
                                            [clock_topic:=TOPIC]

track_node owns simulated time and publishes it on /clock at the root, on ``<namespace>/clock``
under a namespace (so that several track nodes in their own namespaces do not share one clock;
``clock_topic`` names another, e.g. ``clock_topic:=/clock`` for the global one); its own pacing
runs on the wall clock whatever ``use_sim_time`` says, so ``use_sim_time:=true`` (as launch
files often set for every node) is harmless. Empty ``real_time_factor`` keeps the file's value.
Its services are private: ``<namespace>/track_node/pause``, ``resume``, ``step``, ``reset``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "railpad_sim"


def _node(context, *args, **kwargs):
    value = {name: LaunchConfiguration(name).perform(context)
             for name in ("namespace", "use_sim_time", "params_file", "real_time_factor",
                          "clock_topic")}
    sim_time = value["use_sim_time"].strip().lower()
    if sim_time not in ("true", "false"):
        raise ValueError(f"use_sim_time = {value['use_sim_time']!r} is not allowed: true or "
                         "false")
    overrides = {"use_sim_time": sim_time == "true"}
    if value["real_time_factor"].strip():
        try:
            overrides["real_time_factor"] = float(value["real_time_factor"])
        except ValueError:
            raise ValueError(f"real_time_factor = {value['real_time_factor']!r} is not "
                             "allowed: a finite number >= 0") from None
    namespace = "/" + value["namespace"].strip().strip("/") if value["namespace"].strip("/ ") \
        else None
    clock = value["clock_topic"].strip() or (f"{namespace}/clock" if namespace else "/clock")
    return [Node(package=PACKAGE, executable="track_node", name="track_node",
                 namespace=namespace, output="screen",
                 parameters=[value["params_file"], overrides],
                 remappings=[] if clock == "/clock" else [("/clock", clock)])]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory(PACKAGE), "config", "track.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the track_node ('' = root)"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="true or false (the node's pacing is on the wall "
                                          "clock either way: it owns simulated time)"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="parameters file (ros__parameters form)"),
        DeclareLaunchArgument("real_time_factor", default_value="",
                              description="simulated s per wall s, 0 = as fast as possible; "
                                          "'' = the file's value"),
        DeclareLaunchArgument("clock_topic", default_value="",
                              description="where the node publishes its simulated time; '' = "
                                          "/clock, or <namespace>/clock under a namespace"),
        OpaqueFunction(function=_node),
    ])
