"""An independent statement of the nonlinear pad law, the reference of the report's page
``nonlinear_pads`` (:mod:`railpad_sim.verification.pages.nonlinear_pads`) and of
``test/test_nonlinear_pads.py``.

Written from the docstrings of :mod:`railpad_sim.model.pad` and
:mod:`railpad_sim.model.pad_dynamics`
only: nothing here calls :class:`railpad_sim.model.pad_dynamics.NonlinearPads` or the pad law's
methods (the :class:`~railpad_sim.model.pad.PadLaw` is read for its parameters alone). Units SI.

- static law ``p(x) = a1 X + a3 X^3 + a5 X^5 + a7 X^7`` (kN, ``X`` the compression in mm), its
  antiderivative ``P`` and tangent ``p'``;
- damping ``c(F_e) = c0 (1 + max((F_e - p_c) / p_c, 0)^r)``;
- elastic force ``F_e = P_clip + gamma p(x) - (gamma - 1) p(z)``, total
  ``F = max(F_e + c(F_e) x', 0)`` (no tension), local force on the rail ``F - P_clip``;
- relaxed compression ``z' = (x - z) / tau``;
- free energy ``psi(x, z) = gamma P(x) - (gamma - 1) [p(z) (x - z) + P(z)]`` and the
  dissipation rates ``c x'^2`` (dashpot) and ``(gamma - 1) p'(z) (x - z)^2 / tau`` (relaxation).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from railpad_sim.model.banded import matvec


def _coef(law):
    return law.a1_kN_per_mm, law.a3_kN_per_mm3, law.a5_kN_per_mm5, law.a7_kN_per_mm7


def p(law, x):
    """Static law p(x) (N) at compression x (m) from the clip-preload equilibrium."""
    a1, a3, a5, a7 = _coef(law)
    X = np.asarray(x, dtype=float) * 1e3
    return 1e3 * (a1 * X + a3 * X ** 3 + a5 * X ** 5 + a7 * X ** 7)


def dp(law, x):
    """p'(x) (N/m)."""
    a1, a3, a5, a7 = _coef(law)
    X = np.asarray(x, dtype=float) * 1e3
    return 1e6 * (a1 + 3 * a3 * X ** 2 + 5 * a5 * X ** 4 + 7 * a7 * X ** 6)


def P(law, x):
    """Antiderivative of p with P(0) = 0 (J): int_0^x p = int_0^X p_kN(X') dX' (kN mm = J)."""
    a1, a3, a5, a7 = _coef(law)
    X = np.asarray(x, dtype=float) * 1e3
    return a1 * X ** 2 / 2 + a3 * X ** 4 / 4 + a5 * X ** 6 / 6 + a7 * X ** 8 / 8


def damping(law, fe):
    """c(F_e) (N s/m) at the elastic force F_e (N)."""
    pc = law.damping_reference_preload_N
    beta = np.maximum((np.asarray(fe, dtype=float) - pc) / pc, 0.0)
    return law.damping_c0_N_s_per_m * (1.0 + beta ** law.damping_exponent_r)


def elastic(law, x, z):
    g = law.dynamic_factor_gamma
    return law.clip_preload_N + g * p(law, x) - (g - 1) * p(law, z)


def total(law, x, xd, z):
    """Total pad force F (N), 0 where the pad has lifted off."""
    fe = elastic(law, x, z)
    return np.maximum(fe + damping(law, fe) * xd, 0.0)


def psi(law, x, z):
    """Free energy of a pad in contact (J), with d psi / dx = F_e - P_clip."""
    g = law.dynamic_factor_gamma
    return g * P(law, x) - (g - 1) * (p(law, z) * (x - z) + P(law, z))


def dashpot_power(law, x, xd, z):
    """c(F_e) x'^2 (W) of a pad in contact."""
    return damping(law, elastic(law, x, z)) * xd ** 2


def relaxation_power(law, x, z, tau):
    """(gamma - 1) p'(z) (x - z)^2 / tau (W)."""
    g = law.dynamic_factor_gamma
    return (g - 1) * dp(law, z) * (x - z) ** 2 / tau


def oscillator_reference(law, mass_kg, k_lin, c_lin, tau, load, t_eval, x0=0.0,
                         rtol=1e-10, method="Radau"):
    """One mass on one pad (and a linear spring k_lin, dashpot c_lin in parallel):
    ``m x'' + c_lin x' + k_lin x + F - P_clip = load(t)``, ``z' = (x - z) / tau``, from rest at
    ``x0`` with the pad relaxed there (``z = x0``). Returns x(t_eval) (m)."""
    inv_tau = 0.0 if np.isinf(tau) else 1.0 / tau

    def rhs(t, y):
        x, v, z = y
        f = total(law, x, v, z) - law.clip_preload_N
        return [v, (load(t) - c_lin * v - k_lin * x - f) / mass_kg, (x - z) * inv_tau]

    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), [x0, 0.0, x0], method=method, rtol=rtol,
                    atol=[1e-16, 1e-13, 1e-16], t_eval=t_eval)
    assert sol.success, sol.message
    return sol.y[0]


def track_energy(model, u, v, z, pad_dofs, law=None):
    """(kinetic, rail strain, pad free energy) (J) of the track: ``1/2 v'Mv``, ``1/2 u'K_B u``
    and the sum of psi over the pads on ``pad_dofs`` (``u`` from the clip-preload equilibrium)."""
    law = model.pad if law is None else law
    ke = 0.5 * v @ matvec(model.mass_band, v)
    se = 0.5 * u @ matvec(model.beam_stiffness_band, u)
    return ke, se, float(np.sum(psi(law, u[pad_dofs], z)))


# -- lift-off: the pad's potential with its contact kink -------------------------------------
#
# Where ``F_e(x, z) < 0`` the pad has lifted off (whatever the dashpot does, a pad with negative
# elastic force cannot push), and the rail feels only the clip preload, ``-P_clip``. The
# potential of the force ``max(F_e, 0) - P_clip`` is
#
#     psi_c(x, z) = psi(x_c, z) - P_clip min(x - x*, 0),   x_c = max(x, x*),  F_e(x*, z) = 0,
#
# continuous with a continuous x-derivative ``max(F_e, 0) - P_clip``. Its z-derivative is
# ``-(gamma - 1) p'(z) (x_c - z)`` (the x* terms cancel as F_e(x*) = 0). The power the rail puts
# into a pad, ``(max(F_e + c x', 0) - P_clip) x'``, is therefore ``d psi_c / dt`` plus
#
#     [max(F_e + c x', 0) - max(F_e, 0)] x'  +  (gamma - 1) p'(z) (x_c - z) (x - z) / tau,
#
# the first term >= 0 in every case (contact or not), the second the relaxation's dissipation
# (equal to the in-contact one where x >= x*).


def contact_compression(law, z, iterations=40):
    """x* with F_e(x*, z) = 0 (m): where a pad of relaxed compression z touches the rail."""
    g = law.dynamic_factor_gamma
    z = np.asarray(z, dtype=float)
    target = ((g - 1) * p(law, z) - law.clip_preload_N) / g      # p(x*) = target
    x = np.array(z, dtype=float)
    for _ in range(iterations):                # p strictly increasing and smooth: Newton
        dx = (p(law, x) - target) / dp(law, x)
        x = x - dx
        if np.max(np.abs(dx), initial=0.0) < 1e-16:
            break
    return x


def psi_contact(law, x, z, xs=None):
    """psi_c (J) per pad: the free energy with the lift-off kink (``xs``: contact_compression(z)
    if already known)."""
    xs = contact_compression(law, z) if xs is None else xs
    return psi(law, np.maximum(x, xs), z) - law.clip_preload_N * np.minimum(x - xs, 0.0)


def dissipation_contact(law, x, xd, z, tau, xs=None):
    """Dissipation rate (W) per pad, relative to psi_c (>= 0 for a passive pad). ``z`` relaxes
    only in contact (total force > 0); a separated pad holds it (rate 0, no relaxation term).
    ``xs``: contact_compression(z) if already known."""
    g = law.dynamic_factor_gamma
    fe = elastic(law, x, z)
    total_force = fe + damping(law, fe) * xd
    d = (np.maximum(total_force, 0.0) - np.maximum(fe, 0.0)) * xd
    if not np.isinf(tau):
        xc = np.maximum(x, contact_compression(law, z) if xs is None else xs)
        d = d + np.where(total_force > 0, (g - 1) * dp(law, z) * (xc - z) * (x - z) / tau, 0.0)
    return d
