"""Railpads that follow their nonlinear law along the motion: a nonlinear standard linear solid.

Each pad has its compression ``x`` (m, from the clip-preload equilibrium, positive = compressed
further, as in :mod:`railpad_sim.model.pad`) and an internal *relaxed* compression ``z`` with
``dz/dt = (x - z) / tau``. Its elastic force (N, total, clip preload included) is

    F_e = P_clip + p(z) + gamma [p(x) - p(z)]  =  P_clip + gamma p(x) - (gamma - 1) p(z)

and its total force ``F = F_e + c(F_e) dx/dt`` with the paper's damping law ``c`` (Eq. 4) taken at
the instantaneous elastic force. Held still, ``z -> x`` and ``F -> P_clip + p(x)``: the static
law (Tables 1-2). Fast increments about a state held long enough stiffen by gamma:
``dF = gamma k_t(x) dx + c dx/dt``, the paper's dynamic stiffness (Eq. 3). In between, about a
preload the pad's complex stiffness is ``k_t [gamma - (gamma - 1) / (1 + i w tau)] + i w c``
(:func:`incremental_stiffness`). The model is passive: with ``P`` the antiderivative of ``p``,
``psi(x, z) = gamma P(x) - (gamma - 1) [p(z) (x - z) + P(z)]`` is a free energy with
``dpsi/dx = F_e - P_clip`` and dissipation ``(gamma - 1) p'(z) (x - z)^2 / tau >= 0``.

No tension: where ``F`` would fall below zero the rail has lifted off the pad; the pad then
carries no force (unilateral contact) until ``F`` is positive again (re-contact). The clip
preload still acts on the rail. While separated, ``z`` is held (its rate is zero): the rail's
``x`` is no longer the pad's compression, and relaxing ``z`` towards it would let an unloaded pad
store energy it returns at re-contact. The cost: an unloaded pad does not relax during a
separation, an error of order (separation time / tau), negligible for separations much
shorter than ``tau``.

``tau`` (``pad.relaxation_time_s``) is where the rubber's rate dependence sits: increments
faster than about ``1 / (2 pi tau)`` see ``gamma k_t``, slower ones ``k_t``. ``tau = inf``
switches relaxation off (``z`` stays at its start value).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.model.pad import PadLaw
from railpad_sim.model.params import ParamGroup, param

DYNAMIC_MODELS = ("linearised", "nonlinear")

#: the pad law's fitted range of pad preloads (N), paper section 2 (Eq. 4 fitted on 20-80 kN)
FITTED_PRELOAD_N = (20e3, 80e3)

#: relative excess ``beta = (F_e - p_c) / p_c`` (-) below which the damping law's power term is
#: taken as 0 (``c = c0``, ``dc/dF_e = 0``): there ``c0 beta^r < 1e-20 c0`` and the tangent's
#: ``dc/dF_e`` term moves it by < 1e-15 relative. Pads far from the load sit at beta ~ 0 up to
#: rounding; this spares them the power (exp and log), in this law and in its compiled copy
#: (:mod:`railpad_sim.solve.backends.compiled`)
DAMPING_BETA_MIN = 1e-12


@dataclasses.dataclass(frozen=True)
class PadDynamics(ParamGroup):
    """How the pads act in the time domain."""

    section = "pad"

    dynamic_model: str = param(
        "linearised", "linearised: pads act with gamma k_t + i w c about the static state (the "
        "paper's model); nonlinear: every pad follows its law along the motion (standard linear "
        "solid, no tension)", choices=DYNAMIC_MODELS)
    relaxation_time_s: float = param(
        20.0, "relaxation time tau of the nonlinear pad (s): held loads relax to the static law "
        "over about tau, faster increments stiffen by gamma; from 1 us (1 / tau must stay "
        "finite and far above any step's rate) to 1e12 s (relaxation off)", low=1e-6, high=1e12)


def incremental_stiffness(kt_N_per_m, c_N_s_per_m, omega_rad_s, gamma: float, tau_s: float):
    """Complex stiffness (N/m) of the nonlinear pad for small increments about a held preload."""
    iwt = 1j * np.asarray(omega_rad_s) * tau_s
    relax = 0.0 if math.isinf(tau_s) else (gamma - 1) / (1 + iwt)
    return np.asarray(kt_N_per_m) * (gamma - relax) + 1j * np.asarray(omega_rad_s) * c_N_s_per_m


class NonlinearPads:
    """The pads as an :class:`~railpad_sim.solve.system.InternalForce` on the rail dofs above them.

    The local force is ``F - P_clip`` (N): the equation of motion is written about the
    clip-preload equilibrium, where the clip force and the pad's preload cancel.
    Counters: ``separations`` (contact -> separated events, all pads, over the run), ``separated``
    (pads separated now), ``max_elastic_N`` / ``min_elastic_N`` (extremes of ``F_e`` in contact),
    ``peak_N`` (every pad's largest total force at the end of a step, over the run: the accepted
    trial's, 0 where separated).
    """

    def __init__(self, law: PadLaw, top_dofs, tau_s: float, bottom_dofs=None):
        self.law = law
        self.top = np.asarray(top_dofs, dtype=np.int64)
        self.bottom = (np.full(self.top.size, -1, dtype=np.int64) if bottom_dofs is None
                       else np.asarray(bottom_dofs, dtype=np.int64))
        tau = float(tau_s)
        if not tau > 0:
            raise ValueError(f"tau_s = {tau_s!r} is not allowed: > 0 (inf: no relaxation)")
        self.tau_s = tau
        self.inv_tau = 0.0 if math.isinf(tau) else 1.0 / tau
        k = self.top.size
        self.x = np.zeros(k)       # committed compression (m)
        self.xd = np.zeros(k)      # committed compression rate (m/s)
        self.z = np.zeros(k)       # committed relaxed compression (m)
        self.z_mid = np.zeros(k)   # relaxed compression at the end of the first sub-step
        self.contact = np.ones(k, dtype=bool)
        self.separations = 0
        self.max_elastic_N = -np.inf
        self.min_elastic_N = np.inf
        #: the last evaluate()'s (x, x', z, elastic force, contact, force), committed by commit()
        self._trial: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                           np.ndarray] | None = None
        self.peak_N = np.full(k, -np.inf)
        self._committed: tuple | None = None

    # -- the law ----------------------------------------------------------------------------
    def _damping(self, fe):
        law = self.law
        pc = law.damping_reference_preload_N
        beta = (fe - pc) / pc
        beta = np.where(beta > DAMPING_BETA_MIN, beta, 0.0)      # c = c0 below it
        r = law.damping_exponent_r
        c = law.damping_c0_N_s_per_m * (1.0 + beta ** r)
        with np.errstate(divide="ignore", invalid="ignore"):
            dc = np.where(beta > 0, law.damping_c0_N_s_per_m * r * beta ** (r - 1) / pc, 0.0)
        return c, dc

    def _forces(self, x, xd, z, dz_dx):
        law, g = self.law, self.law.dynamic_factor_gamma
        px, pz = law.force_N(x), law.force_N(z)
        fe = law.clip_preload_N + g * px - (g - 1) * pz
        dfe = g * law.tangent_stiffness_N_per_m(x) - (g - 1) * law.tangent_stiffness_N_per_m(z) \
            * dz_dx
        c, dc = self._damping(fe)
        total = fe + c * xd
        contact = total > 0
        f = np.where(contact, total, 0.0) - law.clip_preload_N
        kt = np.where(contact, dfe * (1.0 + dc * xd), 0.0)
        ct = np.where(contact, c, 0.0)
        return f, kt, ct, fe, contact

    # -- InternalForce ------------------------------------------------------------------------
    def start(self, x, xd) -> None:
        """The pads relaxed at their present compression (``z = x``), as in a static state."""
        self.x, self.xd = np.array(x, dtype=float), np.array(xd, dtype=float)
        self.z = self.x.copy()
        self.z_mid = self.z.copy()
        _, _, _, fe, contact = self._forces(self.x, self.xd, self.z, 0.0)
        self.contact = contact
        self._trial = None

    def evaluate(self, x, xd, rule):
        zd0 = np.where(self.contact, (self.x - self.z) * self.inv_tau, 0.0)
        bz = rule.beta(self.z, zd0, self.z_mid)
        # in contact (x - z) / tau = alpha z + bz, solved for z; dz/dx = (1/tau) / (alpha + 1/tau)
        denom = rule.alpha + self.inv_tau
        z = (x * self.inv_tau - bz) / denom
        f, kt, ct, fe, contact = self._forces(x, xd, z, self.inv_tau / denom)
        # separated: z is held (rate 0), so an unloaded pad neither stores nor returns energy
        z = np.where(contact, z, -bz / rule.alpha)
        self._trial = (np.array(x), np.array(xd), z, fe, contact, f)
        return f, kt, ct

    def commit(self, rule) -> None:
        assert self._trial is not None, "commit() without evaluate()"
        x, xd, z, fe, contact, f = self._trial
        if rule.index == 0:
            self.z_mid = z
            return
        self.peak_N = np.maximum(self.peak_N, f + self.law.clip_preload_N)
        self.separations += int(np.count_nonzero(self.contact & ~contact))
        self.x, self.xd, self.z, self.contact = x, xd, z, contact
        self.remember_force(f)
        if contact.any():
            self.max_elastic_N = max(self.max_elastic_N, float(fe[contact].max()))
            self.min_elastic_N = min(self.min_elastic_N, float(fe[contact].min()))

    def current_force(self) -> np.ndarray:
        """Local force (N, ``F - P_clip``) at the committed state: the accepted trial's (0 total
        where it separated), or computed from ``x, xd, z`` once they are set otherwise (start,
        or assigned)."""
        c, key = self._committed, (self.x, self.xd, self.z)
        if c is None or any(a is not b for a, b in zip(c[0], key)):
            c = self._committed = (key, self._forces(self.x, self.xd, self.z, 0.0)[0])
        return c[1]

    def remember_force(self, f: np.ndarray) -> None:
        """Take ``f`` (N) as the local force of the present ``x, xd, z`` (an integrator's
        accepted trial); assigning any of the three makes :meth:`current_force` compute again."""
        self._committed = ((self.x, self.xd, self.z), np.array(f, dtype=float))

    def force_at_rest(self, x) -> np.ndarray:
        return self.law.force_N(x)

    # -- outputs ------------------------------------------------------------------------------
    def total_force_N(self) -> np.ndarray:
        """Total force (N) in every pad at the committed state: 0 where separated."""
        return self.current_force() + self.law.clip_preload_N

    def recorded(self) -> np.ndarray:
        """What a stepper records after every step (``internal=True``): :meth:`total_force_N`."""
        return self.total_force_N()

    @property
    def separated(self) -> int:
        return int(np.count_nonzero(~self.contact))

    def extrapolation(self) -> str | None:
        """Where the elastic force left the law's fitted preload range, or None."""
        lo, hi = FITTED_PRELOAD_N
        parts = []
        if self.max_elastic_N > hi:
            parts.append(f"up to {self.max_elastic_N / 1e3:.1f} kN (fitted to {hi / 1e3:g} kN)")
        if self.min_elastic_N < 0.5 * lo:
            parts.append(f"down to {self.min_elastic_N / 1e3:.1f} kN in contact")
        return "; ".join(parts) or None
