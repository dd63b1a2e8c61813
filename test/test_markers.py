"""The visualisation, in process: the geometry of :mod:`railpad_sim.io.wire.view` and the
messages of :mod:`railpad_sim.ros.markers` (point counts, colours monotone in force, the
displacement scale, the header stamp = simulated time, the cloud's layout), the runner's view
of a fixed-load track and of a wheel pass, the parameters' checks."""
import json
import os
import re
import sys

import numpy as np
import pytest
import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.io.wire import view as wv
from railpad_sim.sweep.track_settings import Publishing

N_NODES, N_PADS = 9, 5
VIEWER_FILES = ("railpad_sim.rviz", "foxglove_layout.json")


def _installed_config_dir() -> str:
    """share/railpad_sim/config of the installed package (the ament index's, else the
    Python installation's data files)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory("railpad_sim"), "config")
    except Exception:
        return os.path.join(sys.prefix, "share", "railpad_sim", "config")


def _viewer_topics(folder: str) -> dict:
    """{file: the topics it names}: the RViz displays' ``Topic: Value`` and the Foxglove
    panels' topics and message paths (``/topic.field...``)."""
    out = {}
    rviz = yaml.safe_load(open(os.path.join(folder, VIEWER_FILES[0])))
    out[VIEWER_FILES[0]] = {d["Topic"]["Value"] for d in rviz["Visualization Manager"]["Displays"]
                            if "Topic" in d}
    layout = json.load(open(os.path.join(folder, VIEWER_FILES[1])))
    topics = set()
    for panel in layout["configById"].values():
        topics.update(panel.get("topics", {}))
        paths = [p["value"] for p in panel.get("paths", [])] + [panel.get("topicPath", "")]
        topics.update(re.match(r"(/[^.\[{]*)", p).group(1) for p in paths if p)
    out[VIEWER_FILES[1]] = topics
    return out


def _view(step=12345, dt=2.5e-5, wheels=0) -> wv.RailView:
    x = np.linspace(0.0, 2.4, N_NODES)                  # pads on every other node
    w = 1e-3 * np.sin(np.pi * x / 2.4)                  # down, 1 mm in the middle
    pad_x = x[::2]
    force = np.linspace(0.0, 120e3, N_PADS)
    kw = {}
    if wheels:
        kw = dict(wheel_x_m=np.array([1.5, 0.9])[:wheels],
                  wheel_displacement_m=np.array([0.8e-3, 0.9e-3])[:wheels],
                  wheel_contact_force_N=np.array([51e3, 49e3])[:wheels], wheel_radius_m=0.46)
    return wv.RailView(step=step, dt_s=dt, node_x_m=x, node_displacement_m=w, pad_x_m=pad_x,
                       pad_force_N=force, load_x_m=1.2, **kw)


def test_rail_line_is_the_exaggerated_deflection():
    v = _view()
    for scale in (1.0, 1000.0):
        line = wv.rail_line(v, scale)
        assert line.shape == (N_NODES, 3)
        np.testing.assert_array_equal(line[:, 0], v.node_x_m)
        np.testing.assert_allclose(line[:, 2], -scale * v.node_displacement_m)   # z up
    pads = wv.pad_points(v, 1000.0)
    assert pads.shape == (N_PADS, 3)
    # under the drawn rail where each pad stands
    np.testing.assert_allclose(pads[:, 2] - wv.rail_line(v, 1000.0)[::2, 2],
                               -(wv.RAIL_WIDTH_M + wv.PAD_SIZE_M[2]) / 2)


def test_pad_colours_are_monotone_in_force():
    f = np.array([0.0, 10e3, 50e3, 99e3, 100e3, 150e3])
    rgba = wv.force_colours(f, 100e3)
    assert rgba.shape == (6, 4) and np.all((rgba >= 0) & (rgba <= 1))
    assert np.all(np.diff(rgba[:, 0]) >= 0) and np.all(np.diff(rgba[:, 2]) <= 0)
    assert np.all(np.diff(rgba[:5, 0]) > 0), "distinct forces below the top, distinct colours"
    np.testing.assert_array_equal(rgba[0, :3], (0.0, 0.15, 1.0))     # blue at 0 N
    np.testing.assert_array_equal(rgba[-1], rgba[-2])                # red at and beyond max
    np.testing.assert_array_equal(wv.force_colours([np.nan], 1.0)[0], (0.5, 0.5, 0.5, 1.0))


def test_stamp_is_the_simulated_time_exactly():
    assert _view(step=12345, dt=2.5e-5).stamp() == (0, 308_625_000)
    assert _view(step=40_000 * 3 + 1, dt=2.5e-5).stamp() == (3, 25_000)


def test_marker_array_rail_pads_and_wheels():
    from visualization_msgs.msg import Marker

    from railpad_sim.ros import markers
    v = _view(step=40_001, wheels=2)
    msg = markers.marker_array(v, "track", 500.0, 100e3)
    clear, rail, pads, *wheels = msg.markers
    assert clear.action == Marker.DELETEALL         # an ended pass's wheels go
    assert rail.type == Marker.LINE_STRIP and len(rail.points) == N_NODES
    assert rail.points[4].z == pytest.approx(-500.0 * v.node_displacement_m[4])
    assert pads.type == Marker.CUBE_LIST and len(pads.points) == len(pads.colors) == N_PADS
    reds = [c.r for c in pads.colors]
    assert reds == sorted(reds) and reds[0] == 0.0 and reds[-1] == 1.0
    assert [w.type for w in wheels] == [Marker.SPHERE] * 2 and [w.id for w in wheels] == [0, 1]
    assert wheels[0].pose.position.x == 1.5 and wheels[0].scale.x == pytest.approx(0.92)
    for m in msg.markers:
        assert m.header.frame_id == "track"
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 25_000)
    # no pass: rail and pads only
    assert len(markers.marker_array(_view(), "f", 1.0, 1.0).markers) == 3
    assert markers.contact_force(_view(), "f") is None
    force = markers.contact_force(v, "track")
    assert force.wrench.force.z == 51e3 and force.header.stamp.sec == 1


def test_point_cloud_one_point_per_pad():
    from sensor_msgs.msg import PointField

    from railpad_sim.ros import markers
    v = _view(step=80_000)
    cloud = markers.point_cloud(v, "rail_frame")
    assert cloud.header.frame_id == "rail_frame" and cloud.header.stamp.sec == 2
    assert (cloud.height, cloud.width) == (1, N_PADS) and not cloud.is_bigendian
    assert [f.name for f in cloud.fields] == list(wv.CLOUD_FIELDS)
    assert all(f.datatype == PointField.FLOAT32 and f.count == 1 for f in cloud.fields)
    assert cloud.point_step == 20 and cloud.row_step == 20 * N_PADS
    pts = np.frombuffer(bytes(cloud.data), dtype=wv.CLOUD_DTYPE)
    np.testing.assert_allclose(pts["x"], v.pad_x_m, rtol=1e-7)
    np.testing.assert_allclose(pts["z"], -v.node_displacement_m[::2], rtol=1e-6)
    np.testing.assert_allclose(pts["displacement_m"], v.node_displacement_m[::2], rtol=1e-6)
    np.testing.assert_allclose(pts["force_N"], v.pad_force_N, rtol=1e-7)
    lp = markers.load_point(v, "rail_frame")
    assert lp.point.x == 1.2 and lp.point.z == pytest.approx(-1e-3)


class _Port:
    def __init__(self):
        self.views = []

    def view(self, view):
        self.views.append(view)

    def __getattr__(self, name):        # every other Port method: recorded nowhere
        return lambda *a, **k: None


def test_the_runner_shows_the_track_and_a_pass():
    """publish.visualization: a view at every array publication, of what is stepped."""
    from railpad_sim.io.wire.wheels import WheelCommand
    from railpad_sim.sweep import track_changes
    from railpad_sim.sweep.track_runner import TrackRunner
    flat = {"track.bays": 40, "publish.visualization": True, "load.static_N": 50e3,
            "real_time_factor": 0.0}
    sim = track_changes.build(flat)
    port = _Port()
    runner = TrackRunner(sim, flat, port)
    runner.advance(10)
    runner.publish_due(force=True)
    v = port.views[-1]
    assert v.step == 10 and v.wheel_x_m.size == 0
    np.testing.assert_array_equal(v.node_displacement_m, sim.node_displacement_m())
    assert v.displacement_at(v.load_x_m) == pytest.approx(sim.node_displacement_m()[
        sim.model.load_node])
    runner.wheel_command(WheelCommand(50e3, 20.0, 0.0))
    runner.advance(5)
    runner.publish_due(force=True)
    v = port.views[-1]
    assert v.step == 5 and v.wheel_x_m.size == 1 and v.wheel_contact_force_N[0] > 0
    runner.read_settings({**flat, "publish.visualization": False})
    n = len(port.views)
    runner.publish_due(force=True)
    assert len(port.views) == n, "shown with publish.visualization false"


def test_visualization_parameters_are_checked():
    assert Publishing().visualization is False and Publishing().frame_id == "track"
    with pytest.raises(ConfigError, match="publish.frame_id"):
        Publishing(frame_id="")
    with pytest.raises(ConfigError, match="publish.frame_id"):
        Publishing(frame_id="a b")
    with pytest.raises(ConfigError, match="publish.marker_force_max_N"):
        Publishing(marker_force_max_N=0.0)


def test_node_publishes_markers_and_cloud_over_dds(exe):
    """The installed track_node with publish.visualization true: a MarkerArray and a
    PointCloud2 arrive (reliable depth 1, as RViz subscribes), in the frame asked for, stamped
    at a step of the simulated time, the size of the default track."""
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import PointCloud2
    from visualization_msgs.msg import MarkerArray

    from railpad_sim.model.track import TrackModel
    from railpad_sim.ros import qos
    from ros_helpers import private_namespace, start_node, stop_node
    ns = private_namespace("viz")
    proc = start_node(exe("track_node"), "-p", "real_time_factor:=0.0", "-p",
                      "publish.visualization:=true", "-p", "publish.frame_id:=rail", ns=ns)
    got: dict = {}
    both = threading.Event()

    def keep(name, msg):
        got.setdefault(name, msg)
        if len(got) == 2:
            both.set()
    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node(f"viz_client_{private_namespace('c')[1:]}")
    node.create_subscription(MarkerArray, ns + "/rail/markers", lambda m: keep("markers", m),
                             qos.VIEW)
    node.create_subscription(PointCloud2, ns + "/rail/cloud", lambda m: keep("cloud", m),
                             qos.VIEW)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=lambda: executor.spin_until_future_complete(
        rclpy.task.Future(), timeout_sec=180.0), daemon=True)
    spin.start()
    try:
        assert both.wait(180.0), f"only {sorted(got)} arrived"
        published = {name for name, _ in node.get_publisher_names_and_types_by_node(
            "track_node", ns)}
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out
    model = TrackModel()
    markers, cloud = got["markers"], got["cloud"]
    rail = [m for m in markers.markers if m.ns == "rail"][0]
    pads = [m for m in markers.markers if m.ns == "pads"][0]
    assert len(rail.points) == model.n_nodes and len(pads.colors) == model.n_pads
    assert cloud.width == model.n_pads and cloud.header.frame_id == rail.header.frame_id == "rail"
    for h in (rail.header, cloud.header):
        ns_ = h.stamp.sec * 1_000_000_000 + h.stamp.nanosec
        assert ns_ % 25_000 == 0, "not at a step of dt 25 us"
    # the RViz config and the Foxglove layout name only topics this node publishes
    for name, topics in _viewer_topics(_installed_config_dir()).items():
        missing = {t for t in topics if ns + t not in published}
        assert not missing, f"{name} names {sorted(missing)}, not published by track_node"


def test_viewer_files_are_installed_and_parse():
    """config/railpad_sim.rviz (YAML) and config/foxglove_layout.json are installed beside
    track.yaml, as in the source tree, and show the markers, the cloud and the two plots."""
    from railpad_sim.io.wire import view
    here = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config")
    folder = _installed_config_dir()
    for name in VIEWER_FILES:
        path = os.path.join(folder, name)
        assert os.path.isfile(path), f"{name} is not installed in {folder}"
        assert open(path).read() == open(os.path.join(here, name)).read(), "reinstall"
    topics = _viewer_topics(folder)
    want = {"/" + t for t in view.TOPICS}
    assert topics[VIEWER_FILES[0]] == want
    assert want <= topics[VIEWER_FILES[1]]
