"""launch/track_lifecycle.launch.py against stand-ins of launch / launch_ros (not installed
here; the file was read against launch_ros 0.28's LifecycleNode, OnStateTransition and
ChangeState): the node is the lifecycle executable, configure is emitted at once and activate
only at the end of the configure transition."""
import pathlib
import sys
import types

import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent


class Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration:
    values: dict = {}

    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return self.values[self.name]


def _load(monkeypatch, values: dict):
    LaunchConfiguration.values = dict(values)
    mods = {
        "launch": types.SimpleNamespace(LaunchDescription=Action),
        "launch.actions": types.SimpleNamespace(
            DeclareLaunchArgument=Action, EmitEvent=Action, OpaqueFunction=Action,
            RegisterEventHandler=Action),
        "launch.events": types.SimpleNamespace(matches_action=lambda a: ("matches", a)),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=LaunchConfiguration),
        "launch_ros": types.SimpleNamespace(),
        "launch_ros.actions": types.SimpleNamespace(LifecycleNode=Action),
        "launch_ros.event_handlers": types.SimpleNamespace(OnStateTransition=Action),
        "launch_ros.events": types.SimpleNamespace(),
        "launch_ros.events.lifecycle": types.SimpleNamespace(ChangeState=Action),
        "ament_index_python.packages": types.SimpleNamespace(
            get_package_share_directory=lambda pkg: f"/share/{pkg}"),
    }
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    source = (REPO / "launch" / "track_lifecycle.launch.py").read_text()
    scope = {"__name__": "track_lifecycle_launch"}
    exec(compile(source, "track_lifecycle.launch.py", "exec"), scope)
    ld = scope["generate_launch_description"]()
    declared = {a.args[0]: a.kwargs.get("default_value") for a in ld.args[0]
                if a.args and isinstance(a.args[0], str)}
    opaque = [a for a in ld.args[0] if "function" in a.kwargs][0]
    return declared, opaque


def test_lifecycle_launch_configures_then_activates(monkeypatch):
    from lifecycle_msgs.msg import Transition
    values = {"namespace": "/t1", "params_file": "/x/track.yaml", "real_time_factor": "0",
              "autostart": "true"}
    declared, opaque = _load(monkeypatch, values)
    assert set(declared) == set(values)
    assert declared["params_file"] == "/share/railpad_sim/config/track.yaml"
    assert declared["autostart"] == "true"
    handler, node, configure = opaque.kwargs["function"](None)
    assert node.kwargs["executable"] == "track_lifecycle_node"
    assert node.kwargs["package"] == "railpad_sim" and node.kwargs["name"] == "track_node"
    assert node.kwargs["namespace"] == "/t1"
    assert node.kwargs["parameters"] == ["/x/track.yaml", {"real_time_factor": 0.0}]
    assert node.kwargs["remappings"] == [("/clock", "/t1/clock")]
    change = configure.kwargs["event"]
    assert change.kwargs == {"lifecycle_node_matcher": ("matches", node),
                             "transition_id": Transition.TRANSITION_CONFIGURE}
    (on_state,) = handler.args
    assert on_state.kwargs["target_lifecycle_node"] is node
    # activate only when the configure transition ends (not after a later deactivate)
    assert (on_state.kwargs["start_state"], on_state.kwargs["goal_state"]) == \
        ("configuring", "inactive")
    (activate,) = on_state.kwargs["entities"]
    assert activate.kwargs["event"].kwargs["transition_id"] == Transition.TRANSITION_ACTIVATE


def test_lifecycle_launch_without_autostart_leaves_the_node_unconfigured(monkeypatch):
    values = {"namespace": "", "params_file": "/x/track.yaml", "real_time_factor": "",
              "autostart": "false"}
    _, opaque = _load(monkeypatch, values)
    (node,) = opaque.kwargs["function"](None)
    assert node.kwargs["namespace"] == "" and node.kwargs["remappings"] == []
    assert node.kwargs["parameters"] == ["/x/track.yaml", {}]
    LaunchConfiguration.values["autostart"] = "yes"
    with pytest.raises(ValueError, match="autostart = 'yes' is not allowed: true or false"):
        opaque.kwargs["function"](None)


def test_against_the_real_launch_ros():
    """Where launch and launch_ros are installed (a ROS 2 installation; not the registries'
    wheels): the description's actions are launch_ros's own LifecycleNode, OnStateTransition
    and ChangeState, with the transitions wired as above."""
    pytest.importorskip("launch_ros.actions")
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    from launch_ros.actions import LifecycleNode
    from lifecycle_msgs.msg import Transition

    import launch
    source = PythonLaunchDescriptionSource(str(REPO / "launch" / "track_lifecycle.launch.py"))
    context = launch.LaunchContext()
    ld = source.get_launch_description(context)
    for arg in ld.get_launch_arguments():
        arg.visit(context)
    opaque = ld.entities[-1]
    handler, node, configure = opaque.execute(context)
    assert isinstance(node, LifecycleNode)
    assert configure.event.transition_id == Transition.TRANSITION_CONFIGURE
    assert handler.event_handler.matches(type("E", (), {})()) is False
