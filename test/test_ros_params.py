"""ros/params.py on a node in this process: doubles stay DOUBLE, read-only parameters."""
import pytest

rclpy = pytest.importorskip("rclpy")


@pytest.fixture
def node():
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from railpad_sim.ros.params import declare_groups
    from railpad_sim.sweep.track_settings import ALL_GROUPS
    context = rclpy.Context()
    rclpy.init(context=context)
    n = Node("params_test", context=context, parameter_overrides=[
        Parameter("pad.a1_kN_per_mm", value=20), Parameter("rail.shear_coefficient", value="0.4")])
    declare_groups(n, ALL_GROUPS)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


def test_integers_and_numbers_as_text_become_doubles(node):
    """A params file's ``20`` and ``'0.4'``, ``ros2 param set ... 300`` and a dump's ``1e-06``
    (a STRING to ``ros2 param load``): all DOUBLE, with the value given."""
    from rclpy.parameter import Parameter
    double = Parameter.Type.DOUBLE
    assert node.get_parameter("pad.a1_kN_per_mm").type_ == double
    assert node.get_parameter("pad.a1_kN_per_mm").value == 20.0
    assert node.get_parameter("rail.shear_coefficient").value == 0.4
    for name, value, want in (("load.frequency_Hz", 300, 300.0),
                              ("integration.residual_tolerance_N", "1e-06", 1e-6),
                              ("load.static_N", " 6.4e4 ", 64e3)):
        (r,) = node.set_parameters([Parameter(name, value=value)])
        assert r.successful, r.reason
        p = node.get_parameter(name)
        assert p.type_ == double and p.value == want, (name, p.type_, p.value)
    assert node.get_parameter("track.bays").type_ == Parameter.Type.INTEGER
    assert node.get_parameter("command.restart_from_rest").type_ == Parameter.Type.BOOL


def test_qos_depth_is_read_only(node):
    from rclpy.parameter import Parameter
    assert node.describe_parameter("publish.qos_depth").read_only
    (r,) = node.set_parameters([Parameter("publish.qos_depth", value=5)])
    assert not r.successful and "read-only" in r.reason
