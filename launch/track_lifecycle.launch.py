"""One managed track node (``track_lifecycle_node``), brought up in order by launch_ros.

    ros2 launch railpad_sim track_lifecycle.launch.py [namespace:=NS] [params_file:=FILE]
                                                      [real_time_factor:=F] [autostart:=true]

The node starts unconfigured. With ``autostart:=true`` (the default) this file emits the
``configure`` transition at once and, when the node reports ``configuring -> inactive`` (its
model built, its stepper compiled), ``activate``: the node then steps and publishes. With
``autostart:=false`` the node waits for a lifecycle manager (or ``ros2 lifecycle set
<ns>/track_node configure``, then ``activate``). Its simulated time goes to ``/clock`` at the
root, ``<namespace>/clock`` under a namespace, as ``track.launch.py`` does.

Written against launch_ros's ``LifecycleNode`` action, its ``OnStateTransition`` event handler
and ``ChangeState`` event (launch_ros 0.28; ``launch.events.matches_action``).
"""
import os

import lifecycle_msgs.msg
from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState

from launch import LaunchDescription

PACKAGE = "railpad_sim"


def _flag(name: str, text: str) -> bool:
    value = text.strip().lower()
    if value not in ("true", "false"):
        raise ValueError(f"{name} = {text!r} is not allowed: true or false")
    return value == "true"


def _node(context, *args, **kwargs):
    value = {name: LaunchConfiguration(name).perform(context)
             for name in ("namespace", "params_file", "real_time_factor", "autostart")}
    overrides = {}
    if value["real_time_factor"].strip():
        try:
            overrides["real_time_factor"] = float(value["real_time_factor"])
        except ValueError:
            raise ValueError(f"real_time_factor = {value['real_time_factor']!r} is not "
                             "allowed: a finite number >= 0") from None
    autostart = _flag("autostart", value["autostart"])
    namespace = "/" + value["namespace"].strip().strip("/") if value["namespace"].strip("/ ") \
        else ""
    node = LifecycleNode(package=PACKAGE, executable="track_lifecycle_node", name="track_node",
                         namespace=namespace, output="screen",
                         parameters=[value["params_file"], overrides],
                         remappings=[("/clock", f"{namespace}/clock")] if namespace else [])
    if not autostart:
        return [node]

    def transition(transition_id):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                           transition_id=transition_id))
    # configured (the model built and compiled): activate. Only the configure transition's
    # end: a later deactivate (inactive again) is left as it is.
    activate_when_configured = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, start_state="configuring", goal_state="inactive",
        entities=[transition(lifecycle_msgs.msg.Transition.TRANSITION_ACTIVATE)]))
    return [activate_when_configured, node,
            transition(lifecycle_msgs.msg.Transition.TRANSITION_CONFIGURE)]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory(PACKAGE), "config", "track.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the track_node ('' = root)"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="parameters file (ros__parameters form)"),
        DeclareLaunchArgument("real_time_factor", default_value="",
                              description="simulated s per wall s, 0 = as fast as possible; "
                                          "'' = the file's value"),
        DeclareLaunchArgument("autostart", default_value="true",
                              description="true: configure, then activate once configured; "
                                          "false: leave the node unconfigured"),
        OpaqueFunction(function=_node),
    ])
