"""track_node's visualisation (``publish.visualization``) as ROS messages: the one place where a
:class:`railpad_sim.io.wire.view.RailView` becomes ``rail/markers`` (MarkerArray),
``rail/cloud`` (PointCloud2), ``load_point/displacement`` (PointStamped) and
``wheel/contact_force`` (WrenchStamped, during a wheel pass). The geometry is
:mod:`railpad_sim.io.wire.view`'s; every header is stamped in simulated time (the time of what
is shown: the track's, or a running pass's own) in ``publish.frame_id``.
"""
from __future__ import annotations

from typing import Any, NamedTuple

from geometry_msgs.msg import Point, PointStamped, WrenchStamped
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from railpad_sim.io.wire import view as wire_view

from . import qos


class ViewPublishers(NamedTuple):
    markers: Any
    cloud: Any
    load_point: Any
    contact_force: Any


def publishers(make) -> ViewPublishers:
    """The four publishers, from ``make(msg_type, topic, qos)`` (the node's output factory)."""
    return ViewPublishers(make(MarkerArray, wire_view.MARKERS_TOPIC, qos.VIEW),
                          make(PointCloud2, wire_view.CLOUD_TOPIC, qos.VIEW),
                          make(PointStamped, wire_view.LOAD_POINT_TOPIC, qos.VIEW),
                          make(WrenchStamped, wire_view.CONTACT_FORCE_TOPIC, qos.VIEW))


def header(view: wire_view.RailView, frame_id: str) -> Header:
    h = Header(frame_id=frame_id)
    h.stamp.sec, h.stamp.nanosec = view.stamp()
    return h


def _points(xyz) -> list:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in xyz]


def marker_array(view: wire_view.RailView, frame_id: str, scale: float,
                 force_max_N: float) -> MarkerArray:
    """DELETEALL (so that wheels of an ended pass go), then the rail (LINE_STRIP, exaggerated by
    ``scale``), the pads (CUBE_LIST coloured by force up to ``force_max_N``) and, during a
    pass, one SPHERE per wheel (its diameter the rolling radius's)."""
    h = header(view, frame_id)
    clear = Marker(header=h, action=Marker.DELETEALL)
    rail = Marker(header=h, ns="rail", id=0, type=Marker.LINE_STRIP, action=Marker.ADD,
                  points=_points(wire_view.rail_line(view, scale)),
                  color=ColorRGBA(r=0.8, g=0.8, b=0.8, a=1.0))
    rail.scale.x = wire_view.RAIL_WIDTH_M
    rail.pose.orientation.w = 1.0
    pads = Marker(header=h, ns="pads", id=0, type=Marker.CUBE_LIST, action=Marker.ADD,
                  points=_points(wire_view.pad_points(view, scale)),
                  colors=[ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
                          for r, g, b, a in wire_view.force_colours(view.pad_force_N,
                                                                     force_max_N)])
    pads.scale.x, pads.scale.y, pads.scale.z = wire_view.PAD_SIZE_M
    pads.pose.orientation.w = 1.0
    markers = [clear, rail, pads]
    for i, (x, y, z) in enumerate(wire_view.wheel_points(view, scale)):
        wheel = Marker(header=h, ns="wheels", id=i, type=Marker.SPHERE, action=Marker.ADD,
                       color=ColorRGBA(r=0.2, g=0.9, b=0.2, a=0.9))
        wheel.pose.position.x, wheel.pose.position.y, wheel.pose.position.z = x, y, z
        wheel.pose.orientation.w = 1.0
        wheel.scale.x = wheel.scale.y = wheel.scale.z = 2.0 * view.wheel_radius_m
        markers.append(wheel)
    return MarkerArray(markers=markers)


def point_cloud(view: wire_view.RailView, frame_id: str) -> PointCloud2:
    """One point per pad (:func:`railpad_sim.io.wire.view.cloud_points`), dense, little-endian
    float32 fields x, y, z, displacement_m, force_N."""
    points = wire_view.cloud_points(view)
    dtype = wire_view.CLOUD_DTYPE
    fields = [PointField(name=name, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, name in enumerate(wire_view.CLOUD_FIELDS)]     # float32 each, packed
    return PointCloud2(header=header(view, frame_id), height=1, width=points.size,
                       fields=fields, is_bigendian=False, point_step=dtype.itemsize,
                       row_step=dtype.itemsize * points.size, data=points.tobytes(),
                       is_dense=True)


def load_point(view: wire_view.RailView, frame_id: str) -> PointStamped:
    """The load point: x its position, z = -w there (m, up)."""
    msg = PointStamped(header=header(view, frame_id))
    msg.point.x, msg.point.y, msg.point.z = wire_view.load_point(view)
    return msg


def contact_force(view: wire_view.RailView, frame_id: str) -> WrenchStamped | None:
    """The leading wheel's contact force during a pass: the rail's force on the wheel, up
    (force.z, N); None without a pass."""
    if view.wheel_contact_force_N.size == 0:
        return None
    msg = WrenchStamped(header=header(view, frame_id))
    msg.wrench.force.z = float(view.wheel_contact_force_N[0])
    return msg


def publish(pubs: ViewPublishers, view: wire_view.RailView, frame_id: str, scale: float,
            force_max_N: float) -> None:
    pubs.markers.publish(marker_array(view, frame_id, scale, force_max_N))
    pubs.cloud.publish(point_cloud(view, frame_id))
    pubs.load_point.publish(load_point(view, frame_id))
    force = contact_force(view, frame_id)
    if force is not None:
        pubs.contact_force.publish(force)
