"""An independent solution of the continuous Timoshenko rail on discrete pads: the exact dynamic
stiffness of each span, the reference of the report's page ``timoshenko`` and of
``test/test_verification_models.py``.

Written from the Timoshenko beam equations only: nothing here calls the rail elements of
:mod:`railpad_sim.model.components` (the :class:`~railpad_sim.model.components.Rail` is read for its
parameters alone). Between two pads the rail obeys, for a harmonic motion ``exp(i w t)``, the
first-order system in ``y = (w, theta, M, Q)`` (displacement, cross-section rotation, bending
moment ``EI theta'``, shear force ``kappa G A (w' - theta)``)::

    w' = theta + Q / kGA,  theta' = M / EI,  M' = -Q - rho I w^2 theta,  Q' = -m w^2 w,

solved exactly by ``y(x) = expm(A x) y(0)``; the span's dynamic stiffness maps its end
displacements ``(w, theta)`` to the end forces ``(-Q, -M)`` at its left and ``(Q, M)`` at its right
end. Spans are joined at the pads (complex stiffness on ``w``); simply supported ends
(``w = 0``, rotation free). Units SI.
"""
from __future__ import annotations

import numpy as np


def _expm(A: np.ndarray) -> np.ndarray:
    """exp(A) of a small matrix: scaling and squaring of an order-16 Taylor polynomial (the
    scaled norm <= 1/2: truncation below 1e-20; a few plain products, no library routine)."""
    s = max(0, int(np.ceil(np.log2(max(np.abs(A).sum(axis=1).max(), 1e-300) * 2))))
    X = A / 2.0 ** s
    term = np.eye(A.shape[0])
    out = term.copy()
    for k in range(1, 17):
        term = term @ X / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def span_dynamic_stiffness(rail, length_m: float, omega: float) -> np.ndarray:
    """Exact dynamic stiffness (4 x 4, dofs w1, theta1, w2, theta2; N/m, N, N m) of a uniform
    Timoshenko span of ``length_m`` at ``omega`` (rad/s)."""
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    kGA, rI = rail.shear_stiffness_N, rail.rotary_inertia
    w2, L = omega * omega, float(length_m)
    # in the dimensionless state (w, theta L, M L^2 / EI, Q L^3 / EI) over s = x / L the system
    # is well scaled (its entries O(1) to O(100)); y = D^-1 z
    A = np.array([[0.0, 1.0, 0.0, EI / (kGA * L * L)],
                  [0.0, 0.0, 1.0, 0.0],
                  [0.0, -rI * w2 * L * L / EI, 0.0, -1.0],
                  [-m * w2 * L ** 4 / EI, 0.0, 0.0, 0.0]])
    D = np.array([1.0, L, L * L / EI, L ** 3 / EI])
    T = _expm(A) * D[None, :] / D[:, None]
    Tuu, Tus, Tsu, Tss = T[:2, :2], T[:2, 2:], T[2:, :2], T[2:, 2:]
    # s0 = Tus^-1 (uL - Tuu u0), sL = Tsu u0 + Tss s0; s = (M, Q), forces ordered (Q, M)
    inv = np.linalg.inv(Tus)
    S0 = np.hstack([-inv @ Tuu, inv])                     # s0 in terms of (u0, uL)
    SL = np.hstack([Tsu, np.zeros((2, 2))]) + Tss @ S0     # sL in terms of (u0, uL)
    P = np.array([[0.0, 1.0], [1.0, 0.0]])
    return np.vstack([-P @ S0, P @ SL])


def point_receptance(rail, pad_spacing_m: float, bays: int, pad_N_per_m, frequency_Hz,
                     load_offset_m: float = 0.0) -> np.ndarray:
    """Receptance (m/N, complex) at the load of a simply supported Timoshenko rail on ``bays``
    bays with a pad of complex stiffness ``pad_N_per_m(omega)`` (N/m) at every bay boundary
    (the end pads on the rigid end supports), the load over the middle pad or
    ``load_offset_m`` (0 < offset < d) to its right, exact between the pads."""
    d = float(pad_spacing_m)
    x_load = bays // 2 * d + load_offset_m
    xs = np.arange(bays + 1) * d
    if load_offset_m:
        xs = np.sort(np.append(xs, x_load))
    pad_node = np.isclose(np.mod(xs + 1e-9, d), 0.0, atol=1e-6) | np.isclose(
        np.mod(xs + 1e-9, d), d, atol=1e-6)
    n = xs.size
    iload = int(np.argmin(np.abs(xs - x_load)))
    keep = np.setdiff1d(np.arange(2 * n), [0, 2 * (n - 1)])     # w = 0 at both ends
    out = []
    for f in np.atleast_1d(frequency_Hz):
        w = 2 * np.pi * float(f)
        D = np.zeros((2 * n, 2 * n), dtype=complex)
        cache = {}
        for e in range(n - 1):
            L = round(xs[e + 1] - xs[e], 12)
            if L not in cache:
                cache[L] = span_dynamic_stiffness(rail, L, w)
            s = slice(2 * e, 2 * e + 4)
            D[s, s] += cache[L]
        kp = pad_N_per_m(w)
        for i in np.flatnonzero(pad_node):
            D[2 * i, 2 * i] += kp
        F = np.zeros(2 * n, dtype=complex)
        F[2 * iload] = 1.0
        u = np.linalg.solve(D[np.ix_(keep, keep)], F[keep])
        out.append(u[np.searchsorted(keep, 2 * iload)])
    return np.array(out)
