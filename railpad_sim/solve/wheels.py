"""Wheels as unsprung masses on Hertzian contact springs: attached bodies of the rail.

Wheel j (mass ``m_j``, kg) carries its static load ``P_j`` (N, the vehicle's share above it,
constant: the primary suspension is soft against the contact). Its downward displacement
``y_j`` (m) is measured so that the contact just closes on the undeformed, smooth rail at
``y = 0``; the contact compression is ``delta = y - w(x_j) + r_j(x_j)`` with ``w`` the rail's
displacement under the wheel and ``r`` the rail roughness height there (m, positive up: a bump
compresses the contact). The contact force is Hertz's ``F = C_H delta^(3/2)`` for
``delta > 0`` and 0 otherwise (loss of contact; each contact -> no contact transition is counted).
Equations: ``m y'' + F = P`` for the wheel, ``N(x_j)^T F`` on the rail.

Within a Bathe sub-step (``y' = alpha y + b_v``, ``y'' = alpha y' + b_a``) the wheel equation is
``s delta + C_H delta^1.5 = g - s (w - r)`` with ``s = m alpha^2``: solved exactly for the
trial ``w`` (Newton from above on a convex increasing function: monotone, a few iterations),
so the integrator sees the wheel as a local force ``G = -F`` on the rail row with tangent
``k_c s / (s + k_c)``, ``k_c = 1.5 C_H delta^0.5`` (:mod:`railpad_sim.solve.bathe`).

``C_H``: :func:`hertz_constant` from Hertz's theory of elliptical contact (Johnson, *Contact
Mechanics*, 1985, section 4.2) for a wheel of rolling radius R_w (transversely straight tread)
on a rail head of crown radius R_r, steel on steel. Default: R_w = 0.46 m and the 60E1 crown
radius 0.30 m, E = 210 GPa, nu = 0.3: :data:`DEFAULT_HERTZ_CONSTANT`.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from railpad_sim.model.roughness import table as roughness_table
from railpad_sim.solve.system import SubStep

#: a common wheel rolling radius (m) and the 60E1 rail's crown radius (m)
DEFAULT_WHEEL_RADIUS_M = 0.46
RAIL_60E1_CROWN_RADIUS_M = 0.30
STEEL_E_PA, STEEL_NU = 210e9, 0.3


def hertz_constant(wheel_radius_m: float = DEFAULT_WHEEL_RADIUS_M,
                   rail_crown_radius_m: float = RAIL_60E1_CROWN_RADIUS_M,
                   E_Pa: float = STEEL_E_PA, nu: float = STEEL_NU) -> float:
    """``C_H`` (N/m^1.5) of ``F = C_H delta^1.5`` for a wheel on a rail, both of (E, nu).

    Relative curvatures ``A = 1 / (2 R_w)`` (rolling direction), ``B = 1 / (2 R_r)``
    (across). The contact ellipse's eccentricity e (``m = e^2``) solves
    ``max(A,B)/min(A,B) = (E(m) / (1 - m) - K(m)) / (K(m) - E(m))``; then with
    ``1/E* = 2 (1 - nu^2) / E`` and the smaller curvature ``A'``:
    ``a^3 = 3 F (K - E) / (2 pi A' E* m)`` and ``delta = A' m a^2 K / (K - E)``
    (so ``delta ~ F^(2/3)``). For ``R_w = R_r = R`` (crossed cylinders: a sphere of radius R
    on a plane) it is ``(4/3) E* sqrt(R)``.
    """
    for name, value in (("wheel_radius_m", wheel_radius_m),
                        ("rail_crown_radius_m", rail_crown_radius_m), ("E_Pa", E_Pa)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is not allowed: a finite number > 0")
    if not 0 <= nu < 0.5:
        raise ValueError(f"nu = {nu!r} is not allowed: 0 <= nu < 0.5")
    Estar = E_Pa / (2 * (1 - nu * nu))
    A, B = sorted((0.5 / wheel_radius_m, 0.5 / rail_crown_radius_m))
    ratio = B / A
    if ratio - 1 < 1e-9:
        R_eff = 0.5 / A
        return 4.0 / 3.0 * Estar * math.sqrt(R_eff)

    def mismatch(m):
        K, E = ellipk(m), ellipe(m)
        return (E / (1 - m) - K) / (K - E) - ratio

    m = brentq(mismatch, 1e-12, 1 - 1e-15, xtol=1e-16, rtol=1e-15)
    K, E = ellipk(m), ellipe(m)
    F = 1.0
    a = (3 * F * (K - E) / (2 * math.pi * A * Estar * m)) ** (1 / 3)
    delta = A * m * a * a * K / (K - E)
    return F / delta ** 1.5


DEFAULT_HERTZ_CONSTANT = hertz_constant()


def contact_compression(s: np.ndarray, b: np.ndarray, C: float) -> np.ndarray:
    """The compression ``delta`` (m, k) of ``s delta + C max(delta, 0)^1.5 = b`` per wheel
    (``s > 0`` N/m): ``b / s`` where ``b <= 0`` (no contact), else Newton from above on the
    convex increasing left side (from ``min(b / s, (b / C)^(2/3))``: monotone, a few
    iterations, to 1e-15 of delta)."""
    delta = np.where(b > 0, np.minimum(b / s, (np.maximum(b, 0) / C) ** (2 / 3)), b / s)
    pos = b > 0
    if pos.any():
        d, bb, ss = delta[pos], b[pos], s[pos]
        for _ in range(60):
            sq = np.sqrt(d)
            step = (ss * d + C * d * sq - bb) / (ss + 1.5 * C * sq)
            d = d - step
            if np.all(np.abs(step) <= 1e-15 * d):
                break
        delta[pos] = d
    return delta


class HertzWheels:
    """Wheels on Hertz springs as :class:`~railpad_sim.solve.system.AttachedBodies` of the rail.

    ``wheels`` (:class:`~railpad_sim.solve.moving.WheelSet`) gives positions and static loads,
    ``points`` (:class:`~railpad_sim.solve.moving.RailPoints`) the rail rows, ``roughness(x, t)``
    the rail height (m, positive up) under each wheel (``(k,)`` for positions ``(k,)``).
    ``rail_offset_m``: a free-dof displacement added to the band's (a linearised track steps the
    displacement about its static state; the contact sees the total). State per wheel: ``y, y',
    y''`` (m, m/s, m/s^2). Counters: ``losses_of_contact`` per wheel, ``in_contact`` now;
    ``contact_force_N``, ``delta_m`` of the committed state.
    """

    def __init__(self, wheels, points, mass_kg, hertz_constant_N_per_m15: float,
                 roughness=None, rail_offset_m: np.ndarray | None = None):
        self.wheels, self.points = wheels, points
        k = wheels.n_wheels
        self.mass_kg = np.broadcast_to(np.asarray(mass_kg, dtype=float), (k,)).copy()
        if np.any(~np.isfinite(self.mass_kg)) or np.any(self.mass_kg <= 0):
            raise ValueError(f"mass_kg = {mass_kg!r} is not allowed: finite and > 0 kg")
        C = float(hertz_constant_N_per_m15)
        if not (math.isfinite(C) and C > 0):
            raise ValueError(f"hertz_constant = {C!r} is not allowed: a finite number > 0 "
                             "N/m^1.5")
        self.C = C
        self.P = wheels.loads
        self.roughness = roughness
        self.rail_offset = rail_offset_m
        self.span = points.span
        self.y = np.zeros(k)
        self.yd = np.zeros(k)
        self.ydd = np.zeros(k)
        self.y_mid = np.zeros(k)
        self.yd_mid = np.zeros(k)
        self.delta_m = np.zeros(k)
        self.in_contact = np.ones(k, dtype=bool)
        self.losses_of_contact = np.zeros(k, dtype=np.int64)
        #: the last evaluate()'s (y, y', y'', delta), committed by commit()
        self._trial: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        #: (t, dofs, weights, roughness, rail offset) of the last time asked for
        self._rows_t: tuple[float, np.ndarray, np.ndarray, np.ndarray, Any] | None = None

    # -- geometry at time t -------------------------------------------------------------------
    def table(self, times_s: np.ndarray):
        """The geometry at every time of ``times_s`` (m,): rows ``dofs, weights`` (m, k, 4),
        roughness ``r`` (m, k) and rail offset ``off`` (m, k) under each wheel (m)."""
        t = np.asarray(times_s, dtype=float)
        x = self.wheels.positions_at(t)
        m, k = x.shape
        dofs, weights = self.points.rows(x.reshape(-1))
        dofs, weights = dofs.reshape(m, k, -1), weights.reshape(m, k, -1)
        r = np.zeros((m, k)) if self.roughness is None else \
            roughness_table(self.roughness, x, t)
        off = np.zeros((m, k)) if self.rail_offset is None else \
            np.sum(weights * self.rail_offset[np.maximum(dofs, 0)], axis=-1)
        return dofs, weights, r, off

    def _at(self, t: float):
        at = self._rows_t
        if at is None or at[0] != t:
            dofs, weights, r, off = self.table(np.array([t]))
            at = self._rows_t = (t, dofs[0], weights[0], r[0], off[0])
        return at

    def rows(self, t: float):
        at = self._at(t)
        return at[1], at[2]

    def _geometry(self, t: float):
        at = self._at(t)
        return at[3], at[4]

    def force(self, delta):
        """Hertz contact force (N) at compression ``delta`` (m): 0 for ``delta <= 0``."""
        d = np.maximum(delta, 0.0)
        return self.C * d * np.sqrt(d)

    def points_moved(self, points) -> None:
        """The rail points are now ``points`` (or the same ones, moved: a travelling window's
        shift, :mod:`railpad_sim.solve.window`): rows are taken from them from now on; the
        wheels' own state stays."""
        self.points, self.span = points, points.span
        self._rows_t = None

    # -- AttachedBodies -------------------------------------------------------------------------
    def start(self, w, wd, t) -> None:
        """Static contact: the wheel presses with its load, moving with the rail (y' = w')."""
        r, off = self._geometry(t)
        self.delta_m = (self.P / self.C) ** (2.0 / 3.0)
        self.y = w + off - r + self.delta_m
        self.yd = np.array(wd, dtype=float)
        self.ydd = (self.P - self.force(self.delta_m)) / self.mass_kg
        self.in_contact = self.delta_m > 0
        self._trial = None

    def evaluate(self, w, t, rule: SubStep):
        r, off = self._geometry(t)
        a = rule.alpha
        bv = rule.beta(self.y, self.yd, self.y_mid)          # y' = a y + bv
        ba = rule.beta(self.yd, self.ydd, self.yd_mid)       # y'' = a y' + ba
        s = self.mass_kg * a * a
        g = self.P - self.mass_kg * (a * bv + ba)
        b = g - s * (w + off - r)                             # s delta + C delta^1.5 = b
        delta = contact_compression(s, b, self.C)
        F = self.force(delta)
        kc = 1.5 * self.C * np.sqrt(np.maximum(delta, 0.0))
        y = delta + w + off - r
        self._trial = (y, a * y + bv, a * (a * y + bv) + ba, delta)
        return -F, kc * s / (s + kc)

    def commit(self, rule: SubStep) -> None:
        assert self._trial is not None, "commit() without evaluate()"
        y, yd, ydd, delta = self._trial
        if rule.index == 0:
            self.y_mid, self.yd_mid = y, yd
            return
        contact = delta > 0
        self.losses_of_contact += self.in_contact & ~contact
        self.y, self.yd, self.ydd, self.delta_m, self.in_contact = y, yd, ydd, delta, contact

    def current_force(self) -> np.ndarray:
        return -self.force(self.delta_m)

    def recorded(self) -> np.ndarray:
        """``(2, k)``: each wheel's displacement ``y`` and contact compression ``delta`` (m),
        committed (the contact force is :meth:`force` of ``delta``)."""
        return np.array([self.y, self.delta_m])

    # -- outputs --------------------------------------------------------------------------------
    @property
    def contact_force_N(self) -> np.ndarray:
        return self.force(self.delta_m)
