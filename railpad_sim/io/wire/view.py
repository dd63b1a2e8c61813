"""What track_node shows a ROS user (``publish.visualization``), as plain numpy: the geometry of
``rail/markers`` (visualization_msgs/MarkerArray), the points of ``rail/cloud``
(sensor_msgs/PointCloud2), the load point and the contact force, and the header stamp in
simulated time. :mod:`railpad_sim.ros.markers` turns these into the rclpy messages; nothing here
imports rclpy.

Axes follow REP 103 in the frame ``publish.frame_id``: x along the rail from its left end (m), z
up. The rail's displacement w (m) is positive downwards, as on ``rail/displacement``; drawn, a
point of the rail is at z = -scale w, ``scale`` = ``publish.marker_displacement_scale`` (the
exaggeration; the cloud's z is -w itself, unscaled).
"""
from __future__ import annotations

import dataclasses

import numpy as np

MARKERS_TOPIC = "rail/markers"
CLOUD_TOPIC = "rail/cloud"
LOAD_POINT_TOPIC = "load_point/displacement"
CONTACT_FORCE_TOPIC = "wheel/contact_force"
#: every topic of the visualisation (the RViz config and Foxglove layout name only these and
#: the node's other topics)
TOPICS = (MARKERS_TOPIC, CLOUD_TOPIC, LOAD_POINT_TOPIC, CONTACT_FORCE_TOPIC)

#: the fields of a cloud point, in order: position (m; z = -w, up) and the pad's values
CLOUD_FIELDS = ("x", "y", "z", "displacement_m", "force_N")
CLOUD_DTYPE = np.dtype([(name, "<f4") for name in CLOUD_FIELDS])

#: drawn sizes (m): the rail line's width, a pad's cube (along, across, height)
RAIL_WIDTH_M = 0.07
PAD_SIZE_M = (0.15, 0.3, 0.05)


@dataclasses.dataclass(frozen=True)
class RailView:
    """The rail now: what is stepped (the fixed-load track, or a wheel pass's track) at its
    ``step`` of ``dt_s``; the wheel arrays are empty when no pass runs."""
    step: int
    dt_s: float
    node_x_m: np.ndarray
    node_displacement_m: np.ndarray
    pad_x_m: np.ndarray
    pad_force_N: np.ndarray
    load_x_m: float
    wheel_x_m: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    wheel_displacement_m: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    wheel_contact_force_N: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    wheel_radius_m: float = 0.46

    def stamp(self) -> tuple[int, int]:
        """(sec, nanosec) of simulated time ``step x dt_s``, split exactly (as /clock)."""
        sec, nanosec = divmod(int(round(self.step * self.dt_s * 1e9)), 1_000_000_000)
        return sec, nanosec

    def displacement_at(self, x_m) -> np.ndarray:
        """The rail's displacement (m, down) at positions ``x_m`` (linear between nodes; the
        pads and the load point stand on nodes)."""
        return np.interp(np.asarray(x_m, dtype=float), self.node_x_m, self.node_displacement_m)


def rail_line(view: RailView, scale: float) -> np.ndarray:
    """(n, 3): the deflected rail, one point per node, exaggerated by ``scale``."""
    x = np.asarray(view.node_x_m, dtype=float)
    return np.column_stack([x, np.zeros_like(x), -scale * np.asarray(view.node_displacement_m)])


def pad_points(view: RailView, scale: float) -> np.ndarray:
    """(m, 3): a pad's centre, under the rail where it stands (exaggerated as the line)."""
    x = np.asarray(view.pad_x_m, dtype=float)
    z = -scale * view.displacement_at(x) - RAIL_WIDTH_M / 2 - PAD_SIZE_M[2] / 2
    return np.column_stack([x, np.zeros_like(x), z])


def wheel_points(view: RailView, scale: float) -> np.ndarray:
    """(k, 3): a wheel's centre, one radius above where it stands on the drawn rail (its own
    displacement, exaggerated as the rail's)."""
    x = np.asarray(view.wheel_x_m, dtype=float)
    z = -scale * np.asarray(view.wheel_displacement_m, dtype=float) + view.wheel_radius_m
    return np.column_stack([x, np.zeros_like(x), z + RAIL_WIDTH_M / 2])


def force_colours(force_N, force_max_N: float) -> np.ndarray:
    """(m, 4) RGBA in [0, 1]: blue at 0 N (or a separated pad) to red at ``force_max_N`` and
    beyond; red rises and blue falls with the force (monotone), NaN shown grey."""
    f = np.asarray(force_N, dtype=float)
    t = np.clip(np.nan_to_num(f, nan=0.0) / force_max_N, 0.0, 1.0)
    rgba = np.column_stack([t, 0.15 * np.ones_like(t), 1.0 - t, np.ones_like(t)])
    rgba[np.isnan(f)] = (0.5, 0.5, 0.5, 1.0)
    return rgba


def cloud_points(view: RailView) -> np.ndarray:
    """One point per pad (a structured array of :data:`CLOUD_DTYPE`): x its position, z = -w of
    the rail there (m, up; unscaled), ``displacement_m`` w (down, as ``rail/displacement``),
    ``force_N`` the pad's force (as ``pads/force``)."""
    x = np.asarray(view.pad_x_m, dtype=float)
    w = view.displacement_at(x)
    out = np.zeros(x.size, dtype=CLOUD_DTYPE)
    out["x"], out["z"], out["displacement_m"] = x, -w, w
    out["force_N"] = view.pad_force_N
    return out


def load_point(view: RailView) -> tuple[float, float, float]:
    """(x, y, z) of the load point: its position, z = -w (m, up; unscaled)."""
    return float(view.load_x_m), 0.0, float(-view.displacement_at(view.load_x_m))
