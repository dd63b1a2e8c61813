"""Moving loads: wheels at axle spacings rolling along the rail, spread with the Hermite shapes.

A point on the rail at ``x`` (m from the left end) lies in element ``e = floor(x / L)`` at
``xi = x / L - e`` (0..1). The rail's displacement there is ``w(x) = N(x) . u`` with the
Hermite shape functions of the beam element (:func:`hermite`, dofs ``w1, theta1, w2, theta2``,
``theta = dw/dx``), and a vertical force ``P`` there has the consistent nodal forces and moments
``N(x)^T P`` (the work-equivalent load: virtual work ``P dw(x)``). So a load anywhere, not only
on nodes, enters the model exactly as the element's own interpolation does.

Wheels (:class:`WheelSet`) are at fixed offsets behind the leading wheel, all travelling in +x.
The leading wheel's position follows a :class:`SpeedProfile`: a constant speed or a time table
of speeds (linear in time between entries, held after the last), integrated exactly.

Units: m, s, m/s, N.
"""
from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.model.track import TrackModel
from railpad_sim.solve.loads import Load


def hermite(xi: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions ``N`` (-, m) and their slopes ``dN/dx`` (1/m, -) at ``xi`` (k,) in an
    element of length ``L`` (m): both ``(k, 4)``, columns ``w1, theta1, w2, theta2``."""
    xi = np.asarray(xi, dtype=float)
    x2, x3 = xi * xi, xi * xi * xi
    N, dN = np.empty(xi.shape + (4,)), np.empty(xi.shape + (4,))
    N[..., 0], N[..., 1] = 1 - 3 * x2 + 2 * x3, L * (xi - 2 * x2 + x3)
    N[..., 2], N[..., 3] = 3 * x2 - 2 * x3, L * (x3 - x2)
    dN[..., 0], dN[..., 1] = (-6 * xi + 6 * x2) / L, 1 - 4 * xi + 3 * x2
    dN[..., 2], dN[..., 3] = (6 * xi - 6 * x2) / L, 3 * x2 - 2 * xi
    return N, dN


class RailPoints:
    """Points anywhere on the rail of a :class:`~railpad_sim.model.track.TrackModel`: their rows
    ``N(x)`` on the free dofs, displacements, slopes and consistent load vectors."""

    def __init__(self, model: TrackModel):
        self.model = model
        self.L = model.geometry.element_length_m
        self.length_m = model.n_elements * self.L
        e = np.arange(model.n_elements)
        w, th, _ = model.dof_map     # global (w, theta) per node (a ballasted track's sleeper
        globals_ = np.stack([w[e], th[e], w[e + 1], th[e + 1]], axis=1)    # dofs between)
        self.element_dofs = np.vectorize(model.free_index)(globals_).astype(np.int64)
        self.span = int(np.max(self.element_dofs.max(axis=1)
                               - np.where(self.element_dofs >= 0, self.element_dofs,
                                          self.element_dofs.max(axis=1)[:, None]).min(axis=1)))
        #: hinged elements: the rail inside them is N T (the condensed shape functions)
        self.transforms = model.element_shape_transforms()

    def _shapes(self, e, xi):
        N, dN = hermite(xi, self.L)
        for ei, T in self.transforms.items():
            at = e == ei
            if at.any():
                N[at], dN[at] = N[at] @ T, dN[at] @ T
        return N, dN

    def _locate(self, x_m):
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        if np.any(~np.isfinite(x)) or np.any(x < 0) or np.any(x > self.length_m):
            bad = float(x[~np.isfinite(x) | (x < 0) | (x > self.length_m)][0])
            raise ValueError(f"rail position {bad!r} m is not allowed: 0 to {self.length_m:g} m")
        s = x / self.L
        e = np.minimum(np.floor(s).astype(np.int64), self.model.n_elements - 1)
        return e, s - e

    def rows(self, x_m) -> tuple[np.ndarray, np.ndarray]:
        """(dofs, weights), both ``(k, 4)``: ``w(x_j) = sum_r weights[j, r] u[dofs[j, r]]``
        (dofs -1 and weight 0 at the two constrained end displacements)."""
        e, xi = self._locate(x_m)
        N, _ = self._shapes(e, xi)
        dofs = self.element_dofs[e]
        return dofs, np.where(dofs >= 0, N, 0.0)

    def slope_rows(self, x_m) -> tuple[np.ndarray, np.ndarray]:
        """(dofs, weights) of the rail slope ``dw/dx`` (-) at ``x``."""
        e, xi = self._locate(x_m)
        _, dN = self._shapes(e, xi)
        dofs = self.element_dofs[e]
        return dofs, np.where(dofs >= 0, dN, 0.0)

    def displacement(self, u: np.ndarray, x_m) -> np.ndarray:
        """Rail displacement (m, downwards) at ``x`` from a free-dof vector."""
        dofs, w = self.rows(x_m)
        return np.sum(w * u[np.maximum(dofs, 0)], axis=1)

    def slope(self, u: np.ndarray, x_m) -> np.ndarray:
        """Rail slope ``dw/dx`` (-) at ``x`` from a free-dof vector."""
        dofs, w = self.slope_rows(x_m)
        return np.sum(w * u[np.maximum(dofs, 0)], axis=1)

    def load_vector(self, x_m, forces_N) -> np.ndarray:
        """``sum_j N(x_j)^T P_j`` (N, N m): consistent nodal forces and moments of point forces
        ``P_j`` (N, downwards) at ``x_j``."""
        dofs, w = self.rows(x_m)
        P = np.broadcast_to(np.asarray(forces_N, dtype=float), (dofs.shape[0],))
        out = np.zeros(self.model.n_dofs)
        ok = dofs >= 0
        np.add.at(out, dofs[ok], (w * P[:, None])[ok])
        return out


def point_load_vector(model: TrackModel, x_m, forces_N) -> np.ndarray:
    """Consistent load vector (N, N m) of point forces (N) at rail positions ``x_m`` (m)."""
    return RailPoints(model).load_vector(x_m, forces_N)


@dataclasses.dataclass(frozen=True)
class SpeedProfile:
    """The leading wheel's speed: constant ``speed_m_s``, or a time table ``times_s`` (from 0,
    increasing) / ``speeds_m_s`` (all > 0), linear in between and held after the last entry."""

    times_s: tuple[float, ...]
    speeds_m_s: tuple[float, ...]
    # derived in __post_init__: the table as arrays and the distance at every table time (m)
    _t: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)
    _v: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)
    _s: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    @classmethod
    def constant(cls, speed_m_s: float) -> SpeedProfile:
        return cls((0.0,), (float(speed_m_s),))

    def __post_init__(self):
        t = np.asarray(self.times_s, dtype=float)
        v = np.asarray(self.speeds_m_s, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.size != v.size:
            raise ConfigError("speed", (self.times_s, self.speeds_m_s),
                              "a speed (m/s) or a table of (time s, speed m/s) pairs")
        for j, vj in enumerate(v):
            if not (math.isfinite(vj) and vj > 0):
                raise ConfigError(f"speed[{j}]", float(vj), "a finite speed > 0 m/s (wheels "
                                  "roll in +x; a stop would end the pass)")
        if not (t[0] == 0.0 and np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
            raise ConfigError("speed times", tuple(t.tolist()),
                              "times (s) starting at 0 and strictly increasing")
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_v", v)
        # distance travelled at every table time
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        object.__setattr__(self, "_s", s)

    @property
    def is_constant(self) -> bool:
        return self._t.size == 1

    def speed(self, t_s: float) -> float:
        """Speed (m/s) at time ``t_s``."""
        return float(np.interp(t_s, self._t, self._v))

    def speeds(self, t_s: np.ndarray) -> np.ndarray:
        """:meth:`speed` at every time of an array (m/s)."""
        return np.interp(np.asarray(t_s, dtype=float), self._t, self._v)

    def distance(self, t_s: float) -> float:
        """Distance (m) travelled from t = 0 to ``t_s`` (>= 0)."""
        t, v, s = self._t, self._v, self._s
        i = int(np.searchsorted(t, t_s, side="right")) - 1
        if i >= t.size - 1:
            return float(s[-1] + v[-1] * (t_s - t[-1]))
        tau = t_s - t[i]
        acc = (v[i + 1] - v[i]) / (t[i + 1] - t[i])
        return float(s[i] + v[i] * tau + 0.5 * acc * tau * tau)

    def distances(self, t_s: np.ndarray) -> np.ndarray:
        """:meth:`distance` at every time of an array (the same arithmetic, element by element)."""
        t, v, s = self._t, self._v, self._s
        ts = np.asarray(t_s, dtype=float)
        out = s[-1] + v[-1] * (ts - t[-1])
        i = np.searchsorted(t, ts, side="right") - 1
        within = i < t.size - 1
        if within.any():
            j = np.clip(i, 0, t.size - 2)
            tau = ts - t[j]
            acc = (v[j + 1] - v[j]) / (t[j + 1] - t[j])
            out = np.where(within, s[j] + v[j] * tau + 0.5 * acc * tau * tau, out)
        return out

    def time_to(self, distance_m: float) -> float:
        """Time (s) at which ``distance_m`` (>= 0) has been travelled."""
        t, v, s = self._t, self._v, self._s
        i = int(np.searchsorted(s, distance_m, side="right")) - 1
        if i >= t.size - 1:
            return float(t[-1] + (distance_m - s[-1]) / v[-1])
        acc = (v[i + 1] - v[i]) / (t[i + 1] - t[i])
        ds = distance_m - s[i]
        if abs(acc) < 1e-15:
            return float(t[i] + ds / v[i])
        return float(t[i] + (-v[i] + math.sqrt(v[i] ** 2 + 2 * acc * ds)) / acc)


@dataclasses.dataclass(frozen=True)
class WheelSet:
    """Wheels on one rail: ``offsets_m`` behind the leading wheel (first 0, increasing; the axle
    spacings are their differences), static ``loads_N`` per wheel (N, downwards), the leading
    wheel starting at ``start_m`` (m from the rail's left end) and moving per ``speed``."""

    offsets_m: tuple[float, ...]
    loads_N: tuple[float, ...]
    start_m: float
    speed: SpeedProfile

    def __post_init__(self):
        o = np.asarray(self.offsets_m, dtype=float)
        if o.ndim != 1 or o.size < 1 or o[0] != 0.0 or np.any(np.diff(o) <= 0) \
                or not np.all(np.isfinite(o)):
            raise ConfigError("wheels", tuple(o.tolist()), "axle offsets (m) behind the leading "
                              "wheel: 0 first, then strictly increasing")
        if len(self.loads_N) != o.size:
            raise ConfigError("load", tuple(self.loads_N), f"one static load (N) per wheel "
                              f"({o.size})")
        for j, p in enumerate(self.loads_N):
            if not (math.isfinite(p) and p >= 0):
                raise ConfigError(f"load[{j}]", p, "a finite static wheel load >= 0 N")

    @cached_property
    def _offsets(self) -> np.ndarray:
        return np.asarray(self.offsets_m, dtype=float)

    @property
    def n_wheels(self) -> int:
        return len(self.offsets_m)

    @property
    def loads(self) -> np.ndarray:
        return np.asarray(self.loads_N, dtype=float)

    def positions(self, t_s: float) -> np.ndarray:
        """Every wheel's position (m from the rail's left end) at time ``t_s``."""
        return self.start_m + self.speed.distance(t_s) - self._offsets

    def positions_at(self, times_s: np.ndarray) -> np.ndarray:
        """Every wheel's position (m) at every time of ``times_s`` (m,): ``(m, k)``, as
        :meth:`positions` row by row."""
        d = self.speed.distances(np.asarray(times_s, dtype=float))
        return (self.start_m + d)[:, None] - self._offsets[None, :]


class MovingForces(Load):
    """Prescribed wheel forces (the wheels' static loads) at their moving positions, spread on
    the element under each with the Hermite shapes: ``f(t) = sum_j N(x_j(t))^T P_j``, minus an
    optional constant ``offset`` vector (the static load vector a linearised track carries)."""

    def __init__(self, points: RailPoints, wheels: WheelSet, offset: np.ndarray | None = None):
        self.points, self.wheels = points, wheels
        self.n_dofs = points.model.n_dofs
        self.offset = offset

    def nodal(self, t: float) -> np.ndarray:
        f = self.points.load_vector(self.wheels.positions(t), self.wheels.loads)
        return f if self.offset is None else f - self.offset
