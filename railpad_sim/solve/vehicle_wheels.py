"""A vehicle on Hertz contacts as attached bodies of the rail: HertzWheels generalised.

The vehicle (:class:`railpad_sim.model.vehicle.VehicleModel`) is ``M q'' + C q' + K q = f_g -
P^T F``: n dofs, k wheelsets ``y_w = P q``, each on a Hertz contact ``F_j = C_H max(delta_j,
0)^1.5`` with ``delta = y_w - w(x_j) + r(x_j)`` (as :mod:`railpad_sim.solve.wheels`: ``w`` the
rail under wheelset j, ``r`` the roughness height there, positive up).

Within a Bathe sub-step (``q' = alpha q + b_v``, ``q'' = alpha q' + b_a``) the vehicle's
equation is linear in q: ``A q = g - P^T F`` with ``A = alpha^2 M + alpha C + K`` and ``g = f_g -
M (alpha b_v + b_a) - C b_v`` known. It condenses exactly to the wheelsets: ``y_w = y_0 - S F``
with ``y_0 = P A^-1 g`` and ``S = P A^-1 P^T`` (k x k, symmetric positive definite; ``A^-1 P^T``
and S precomputed per sub-step rule). For a trial rail displacement ``w`` the contacts then
satisfy the k coupled equations ``delta + S F(delta) = e``, ``e = y_0 - (w - r)``: the gradient
of the strictly convex ``Phi(delta) = 1/2 (delta - e)^T S^-1 (delta - e) + sum (2/5) C_H
max(delta_j, 0)^2.5``, so the solution is unique. It is found by Newton from each wheelset's
own scalar solution (``s_j delta + C_H delta^1.5 = s_j e_j``, ``s_j = 1 / S_jj``: the
monotone Newton of HertzWheels), with the step halved while ``Phi`` would rise (it never does
in practice: the wheelsets of a bogie are coupled through it only weakly over a sub-step).

The integrator sees the contact forces ``G = -F`` on the rail rows and the tangent ``dG/dw =
K_c (I + S K_c)^-1`` (``K_c = diag(1.5 C_H delta^0.5)``), of which the diagonal goes into the
band: the residual is exact, so the left-out couplings between wheelsets only cost iterations
(in practice none: they are ~1e-6 of the diagonal at 25 us). With nothing above the wheels
(:meth:`VehicleModel.independent_wheels`: M diagonal, C = K = 0, f_g the prescribed loads) S is
``diag(1 / (m alpha^2))`` and this is :class:`~railpad_sim.solve.wheels.HertzWheels` to
rounding (tested). The compiled stepper (:mod:`railpad_sim.solve.backends.compiled`,
``_vehicle_trial``) carries out the same algorithm in its kernel.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from railpad_sim.model.vehicle import VehicleModel
from railpad_sim.solve.system import SubStep
from railpad_sim.solve.wheels import HertzWheels, contact_compression

#: Newton on the coupled contacts stops when no compression changes by more than this share
#: of the largest (or of 1 nm)
CONTACT_RTOL = 1e-14


class VehicleWheels(HertzWheels):
    """A vehicle's wheelsets on Hertz springs (:class:`~railpad_sim.solve.system.AttachedBodies`).

    ``vehicle`` (:class:`VehicleModel`) above the wheels; ``wheels``
    (:class:`~railpad_sim.solve.moving.WheelSet`) gives the wheelsets' positions (offsets the
    vehicle's) and their static loads (the vehicle's, through its suspension), ``points``,
    ``roughness`` and ``rail_offset_m`` as for :class:`HertzWheels`. State: ``q, q', q''`` (m,
    rad and rates) of every vehicle dof, measured from ``q_static`` (the vehicle's static
    position on a rigid support, wheelsets at 0: :meth:`VehicleModel.static_state`), so that the
    large static deflections of the suspension (~0.2 m) do not enter every sub-step's
    ``alpha^2 M q`` (a rounding of 1e-16 of them grows, over thousands of steps, to 1e-10 m);
    the vehicle's load is then ``P^T P_static`` (``f``; gravity less the suspension's static
    forces) and its total position ``q_static + q``. ``y`` (the wheelsets', = their ``q``),
    ``delta_m``, counters as HertzWheels.
    """

    def __init__(self, vehicle: VehicleModel, wheels, points, hertz_constant_N_per_m15: float,
                 roughness=None, rail_offset_m: np.ndarray | None = None):
        if wheels.n_wheels != vehicle.n_wheels or not np.allclose(
                wheels.offsets_m, vehicle.wheel_offsets_m, rtol=0, atol=1e-9):
            raise ValueError("the wheel set's offsets are not the vehicle's wheelsets'")
        super().__init__(wheels, points, vehicle.wheel_mass_kg, hertz_constant_N_per_m15,
                         roughness, rail_offset_m)
        self.vehicle = vehicle
        n = vehicle.n_dofs
        self.M, self.Cv, self.K = vehicle.mass, vehicle.damping, vehicle.stiffness
        self.q_static = vehicle.static_state(np.zeros(vehicle.n_wheels))
        self.f = vehicle.selection.T @ vehicle.static_wheel_loads_N()
        self.Psel = vehicle.selection
        self.wdofs = vehicle.wheel_dofs
        self.q, self.qd, self.qdd = np.zeros(n), np.zeros(n), np.zeros(n)
        self.q_mid, self.qd_mid = np.zeros(n), np.zeros(n)
        self._rules: dict[tuple[int, float], tuple] = {}
        self._vtrial: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.contact_iterations = 0      # coupled Newton iterations beyond the scalar start

    def _rule(self, rule: SubStep):
        """``(chol(A), A^-1 P^T, S, S^-1, 1/diag(S))`` of a sub-step rule (cached)."""
        key = (rule.index, rule.alpha)
        got = self._rules.get(key)
        if got is None:
            a = rule.alpha
            A = a * a * self.M + a * self.Cv + self.K
            chol = cho_factor(A, lower=True)
            X = cho_solve(chol, self.Psel.T)
            S = self.Psel @ X
            S = 0.5 * (S + S.T)
            got = self._rules[key] = (chol, X, S, np.linalg.inv(S), 1.0 / np.diag(S))
        return got

    # -- AttachedBodies -------------------------------------------------------------------------
    def start(self, w, wd, t) -> None:
        """Static contact: every wheelset presses with its static load (gravity through the
        suspension), the vehicle in static equilibrium above it, moving with the rail."""
        r, off = self._geometry(t)
        self.delta_m = (self.P / self.C) ** (2.0 / 3.0)
        self.y = w + off - r + self.delta_m
        self.q = self._relative_static(self.y)
        self.qd = self.Psel.T @ np.asarray(wd, dtype=float)
        self._accelerate()
        self.in_contact = self.delta_m > 0
        self._vtrial = None

    def _relative_static(self, y) -> np.ndarray:
        """``q`` (from ``q_static``) in static equilibrium with the wheelsets held at ``y``:
        ``K_bb q_b = -K_bw y``."""
        v = self.vehicle
        b, w = v.body_dofs, v.wheel_dofs
        q = np.zeros(v.n_dofs)
        q[w] = y
        if b.size:
            q[b] = np.linalg.solve(self.K[np.ix_(b, b)], -self.K[np.ix_(b, w)] @ q[w])
        return q

    def _accelerate(self) -> None:
        F = self.force(self.delta_m)
        rhs = self.f - self.Cv @ self.qd - self.K @ self.q - self.Psel.T @ F
        self.qdd = np.linalg.solve(self.M, rhs)
        self.yd, self.ydd = self.qd[self.wdofs], self.qdd[self.wdofs]

    def restart(self) -> None:
        """Make the accelerations consistent with the current ``q, q'`` and contacts."""
        self._accelerate()

    def _contacts(self, S, Sinv, sdiag, e):
        """The compressions of ``delta + S F(delta) = e`` (see the module docstring)."""
        C = self.C
        d = contact_compression(sdiag, sdiag * e, C)
        if d.size == 1:
            return d

        def phi(x):
            u = x - e
            xp = np.maximum(x, 0.0)
            return 0.5 * u @ Sinv @ u + 0.4 * C * np.sum(xp * xp * np.sqrt(xp))

        for _ in range(50):
            xp = np.maximum(d, 0.0)
            kc = 1.5 * C * np.sqrt(xp)
            g = d + S @ (C * xp * np.sqrt(xp)) - e
            step = np.linalg.solve(np.eye(d.size) + S * kc[None, :], g)
            scale = max(float(np.max(np.abs(d))), 1e-9)
            if float(np.max(np.abs(step))) <= CONTACT_RTOL * scale:
                break
            self.contact_iterations += 1
            h, p0 = 1.0, phi(d)
            while h > 1e-6 and phi(d - h * step) > p0 + 1e-12 * abs(p0):
                h *= 0.5
            d = d - h * step
        return d

    def evaluate(self, w, t, rule: SubStep):
        r, off = self._geometry(t)
        a = rule.alpha
        bv = rule.beta(self.q, self.qd, self.q_mid)          # q' = a q + bv
        ba = rule.beta(self.qd, self.qdd, self.qd_mid)       # q'' = a q' + ba
        chol, X, S, Sinv, sdiag = self._rule(rule)
        g = self.f - self.M @ (a * bv + ba) - self.Cv @ bv
        q0 = cho_solve(chol, g)
        e = q0[self.wdofs] - (w + off - r)
        delta = self._contacts(S, Sinv, sdiag, e)
        F = self.force(delta)
        kc = 1.5 * self.C * np.sqrt(np.maximum(delta, 0.0))
        if delta.size == 1:
            tangent = kc / (1.0 + S[0, 0] * kc)
        else:   # diag of K_c (I + S K_c)^-1 = diag of [(I + K_c S)^-1 K_c]^T
            B = np.eye(delta.size) + S * kc[None, :]
            tangent = np.diag(np.linalg.solve(B.T, np.diag(kc)).T).copy()
        q = q0 - X @ F
        qd = a * q + bv
        self._vtrial = (q, qd, a * qd + ba, delta)
        return -F, tangent

    def commit(self, rule: SubStep) -> None:
        assert self._vtrial is not None, "commit() without evaluate()"
        q, qd, qdd, delta = self._vtrial
        if rule.index == 0:
            self.q_mid, self.qd_mid = q, qd
            return
        contact = delta > 0
        self.losses_of_contact += self.in_contact & ~contact
        self.q, self.qd, self.qdd, self.delta_m, self.in_contact = q, qd, qdd, delta, contact
        w = self.wdofs
        self.y, self.yd, self.ydd = q[w], qd[w], qdd[w]

    # -- outputs --------------------------------------------------------------------------------
    @property
    def body_rows(self) -> int:
        """Rows of :meth:`recorded` after the first two that hold the body accelerations."""
        nb = self.vehicle.body_dofs.size
        return -(-nb // self.vehicle.n_wheels)

    def recorded(self) -> np.ndarray:
        """``(2 + b, k)``: as HertzWheels' (each wheelset's displacement ``y`` and contact
        compression, m), then the bodies' and bogies' accelerations (m/s^2, rad/s^2; the
        vehicle's :attr:`~VehicleModel.body_dofs` in order) packed row by row into ``b =``
        :attr:`body_rows` rows of k (zeros after the last): :func:`body_accelerations` unpacks
        them."""
        k, nb = self.vehicle.n_wheels, self.vehicle.body_dofs.size
        acc = np.zeros(self.body_rows * k)
        acc[:nb] = self.qdd[self.vehicle.body_dofs]
        return np.vstack([self.y, self.delta_m, acc.reshape(-1, k)])


def body_accelerations(vehicle: VehicleModel, recorded: np.ndarray) -> np.ndarray:
    """``(r, n_b)`` body and bogie accelerations from ``r`` rows of
    :meth:`VehicleWheels.recorded` (``(r, 2 + b, k)``)."""
    r = recorded.shape[0]
    return recorded[:, 2:, :].reshape(r, -1)[:, :vehicle.body_dofs.size]
