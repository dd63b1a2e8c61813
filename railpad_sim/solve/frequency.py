"""Frequency-domain steady state: the direct FE solution and the continuous-beam reference.

Receptances are complex, displacement over force (m/N), for a load ``P1 exp(i w t)``; their
argument is the phase of the displacement relative to the load (negative = lagging).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_banded

from railpad_sim.model import banded
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Rail, TrackModel
from railpad_sim.solve.system import DynamicSystem


def fe_receptance(system: DynamicSystem, dof: int, frequency_Hz, diagonal=None,
                  response_dof: int | None = None, ends=None) -> np.ndarray:
    """Direct solve of ``(K - w^2 M + i w C + D(w)) U = e_dof`` (m/N) at each frequency (Hz).

    Returns ``U[dof]`` per frequency: the point receptance of the linear FE model; with
    ``response_dof``, ``U[response_dof]``: the transfer receptance to that dof. ``diagonal``,
    if given, is ``(dofs, d(omega))``: a complex stiffness ``d(omega)`` (N/m, one per dof) added
    on those dofs' diagonal, e.g. pads whose stiffness depends on frequency. ``ends``, if given,
    is ``ends(omega)``: a complex lower band added (the absorbing ends,
    :meth:`railpad_sim.solve.linear.LinearTrack.end_band`).
    """
    out_dof = dof if response_dof is None else response_dof
    rhs = np.zeros(system.n_dofs)
    rhs[dof] = 1.0
    return fe_response(system, rhs, None, frequency_Hz, diagonal, ends)[:, out_dof]


def fe_response(system: DynamicSystem, load: np.ndarray, outputs: np.ndarray | None,
                frequency_Hz, diagonal=None, ends=None) -> np.ndarray:
    """Complex amplitudes ``outputs @ U`` (m per unit load; all of U if ``outputs`` is None)
    of the steady response ``U`` to the load vector ``load`` (N, on the free dofs) at each
    frequency (Hz): shape (frequencies, outputs). ``diagonal`` and ``ends`` as in
    :func:`fe_receptance`."""
    f = np.atleast_1d(np.asarray(frequency_Hz, dtype=float))
    bw = system.bandwidth
    probe = ends(2 * np.pi * f[0]) if ends is not None and f.size else None
    if probe is not None:
        bw = max(bw, probe.shape[0] - 1)
    rhs = np.asarray(load, dtype=complex)
    n_out = system.n_dofs if outputs is None else outputs.shape[0]
    if outputs is not None:
        outputs = sp.csr_matrix(outputs)    # a few shape-function entries per row
    out = np.empty((f.size, n_out), dtype=complex)
    K, M, C = (banded.to_general(_widen(b, bw)) for b in
               (system.stiffness_band, system.mass_band, system.damping_band))
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        A = K - w * w * M + 1j * w * C
        if diagonal is not None:
            A[bw, diagonal[0]] += diagonal[1](w)
        if ends is not None:
            e = ends(w)
            if e is not None:
                A += banded.to_general(_widen_complex(e, bw))
        U = solve_banded((bw, bw), A, rhs, check_finite=False)
        out[i] = U if outputs is None else outputs @ U
    return out


def _widen_complex(ab: np.ndarray, bw: int) -> np.ndarray:
    out = np.zeros((bw + 1, ab.shape[1]), dtype=complex)
    out[:ab.shape[0]] = ab
    return out


def _widen(ab: np.ndarray, bw: int) -> np.ndarray:
    out = np.zeros((bw + 1, ab.shape[1]))
    out[:ab.shape[0]] = ab
    return out


def continuous_beam_receptance(rail: Rail, foundation_stiffness_N_per_m2: float,
                               foundation_damping_N_s_per_m2: float, frequency_Hz) -> np.ndarray:
    """Point receptance (m/N) of an infinite Euler-Bernoulli beam on a Kelvin-Voigt foundation.

    ``EI w'''' + m w'' + c_f w' + k_f w = delta(x) exp(i w t)``. By the Fourier transform in x,
    ``W(0) = (1/2 pi) int dxi / (EI xi^4 + D)`` with ``D = k_f + i w c_f - m w^2``, which
    evaluates to ``1 / (2 sqrt(2) EI a^3)``, ``a = (D / EI)^(1/4)`` on the principal branch
    (``Im D > 0`` for ``c_f > 0`` keeps D off the branch cut). This is the paper's FTM reference
    solution.
    """
    w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_Hz, dtype=float))
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    D = foundation_stiffness_N_per_m2 + 1j * w * foundation_damping_N_s_per_m2 - m * w * w
    a = (D.astype(complex) / EI) ** 0.25
    return 1.0 / (2.0 * np.sqrt(2.0) * EI * a ** 3)


def smeared_foundation(pad: PadLaw, pad_spacing_m: float) -> tuple[float, float]:
    """Continuous foundation equivalent to unloaded pads: (gamma a1 / d, c0 / d) per metre."""
    k = pad.dynamic_factor_gamma * pad.a1_kN_per_mm * 1e6 / pad_spacing_m
    c = pad.damping_N_s_per_m(pad.damping_reference_preload_N) / pad_spacing_m
    return float(k), float(c)


def cut_on_frequency_Hz(rail: Rail, pad: PadLaw, pad_spacing_m: float) -> float:
    """f_co = sqrt(gamma a1 / (m d)) / 2 pi (Hz), the paper's section 4.2 estimate."""
    k, _ = smeared_foundation(pad, pad_spacing_m)
    return float(np.sqrt(k / rail.mass_per_length_kg_per_m) / (2 * np.pi))


def bending_wave(model: TrackModel, frequency_Hz: float) -> tuple[float, float] | None:
    """(group velocity (m/s), attenuation (1/m)) of the bending wave the load sends along the
    rail, at one frequency; None below the cut-on (``m w^2 <= k_f``), where no wave propagates
    and the field around the load is a near field that builds up without travelling.

    The rail on its unloaded pads, smeared into a continuous Kelvin-Voigt foundation (see
    :func:`smeared_foundation`): the free wave ``exp(i (w t - k x))`` has ``EI k^4 = m w^2 - k_f -
    i w c_f``. With ``c_f > 0`` the right side stays in the lower half-plane, so the principal
    fourth root is the propagating, least attenuated wave (``Re k > 0``, ``Im k < 0``): group
    velocity ``dw / d Re k``, amplitude ``exp(Im k x)`` after a distance x. An estimate for the
    discretely supported track, whose dispersion it follows above the cut-on and below the
    pinned-pinned frequency.
    """
    rail, g = model.rail, model.geometry
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    kf, cf = smeared_foundation(model.pad, g.pad_spacing_m)
    w = 2 * np.pi * float(frequency_Hz)
    if m * w * w <= kf:
        return None
    k = complex((m * w * w - kf - 1j * w * cf) / EI) ** 0.25
    dk_dw = ((2 * m * w - 1j * cf) / (4 * EI * k ** 3)).real     # from d(EI k^4) = d(m w^2 ...)
    return 1.0 / dk_dw, abs(k.imag)


def timoshenko_beam_receptance(rail: Rail, foundation_N_per_m2, frequency_Hz,
                               x_m: float = 0.0) -> np.ndarray:
    """Receptance (m/N) at distance ``x_m`` from a harmonic point load of an infinite
    Timoshenko beam on a continuous foundation of complex stiffness ``s(w)`` per length.

    ``foundation_N_per_m2`` is a number or a function of omega (rad/s) giving ``s`` (N/m^2):
    Kelvin-Voigt ``k_f + i w c_f``, or a two-layer foundation (:func:`two_layer_foundation`).
    Equations (``exp(i w t)``, ``psi`` the section rotation)::

        kGA (w'' - psi') - s w + m w^2 w = -F delta(x)
        EI psi'' + kGA (w' - psi) + rho I w^2 psi = 0

    By the Fourier transform in x the response is ``(1/2 pi) int (EI xi^2 + G') / P(xi^2)``
    with ``G' = kGA - rho I w^2`` and ``P(eta) = kGA EI eta^2 + (EI (s - m w^2) - kGA rho I w^2)
    eta + (s - m w^2) G'``, whose two roots ``eta_j = -beta_j^2`` are the beam's two wavenumbers
    ``k_j = -i beta_j`` (``Re beta_j > 0``: waves decaying away from the load). By residues
    ``W(x) = sum_j A_j exp(-beta_j |x|) / (2 beta_j)``, ``A_j = (EI eta_j + G') / (kGA EI
    (eta_j - eta_other))``. Euler-Bernoulli (``kGA -> inf``, ``rho I = 0``) reduces to
    :func:`continuous_beam_receptance`; use that one for ``theory: euler_bernoulli``.
    """
    out = []
    for _w, beta, A in _timoshenko_waves(rail, foundation_N_per_m2, frequency_Hz):
        out.append(np.sum(A * np.exp(-beta * abs(x_m)) / (2 * beta)))
    return np.array(out)


def timoshenko_wavenumbers(rail: Rail, foundation_N_per_m2, frequency_Hz) -> np.ndarray:
    """The two free wavenumbers ``k_j = -i beta_j`` (1/m, ``exp(i (w t - k x))`` for x > 0)
    per frequency (shape (n, 2)) of the Timoshenko beam on the foundation; ``-Im k`` is the
    amplitude decay per metre, ``8.686 |Im k|`` dB/m."""
    return np.array([-1j * beta for _, beta, _ in
                     _timoshenko_waves(rail, foundation_N_per_m2, frequency_Hz)])


def _timoshenko_waves(rail, foundation, frequency_Hz):
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    kGA = rail.shear_coefficient * rail.shear_modulus_Pa * rail.section_area_m2
    rI = rail.rotary_inertia_kg_m
    for fi in np.atleast_1d(np.asarray(frequency_Hz, dtype=float)):
        w = 2 * np.pi * fi
        s = complex(foundation(w) if callable(foundation) else foundation)
        D = s - m * w * w
        Gp = kGA - rI * w * w
        eta = np.roots([kGA * EI, EI * D - kGA * rI * w * w, D * Gp]).astype(complex)
        beta = np.sqrt(-eta)
        beta = np.where(beta.real < 0, -beta, beta)
        A = (EI * eta + Gp) / (kGA * EI * (eta - eta[::-1]))
        yield w, beta, A


def two_layer_foundation(pad_N_per_m: complex | Callable, sleeper_mass_kg: float,
                         ballast_N_per_m: complex | Callable, spacing_m: float):
    """``s(omega)`` (N/m^2) of pads on sleepers on ballast smeared over the spacing: the pad
    ``k_p`` in series with the sleeper mass on the ballast ``k_b``,
    ``s = k_p (k_b - w^2 m_s) / (k_p + k_b - w^2 m_s) / d``. ``k_p, k_b`` are complex numbers
    or functions of omega (e.g. ``k + i w c``)."""
    def s(w):
        kp = pad_N_per_m(w) if callable(pad_N_per_m) else pad_N_per_m
        kb = (ballast_N_per_m(w) if callable(ballast_N_per_m) else ballast_N_per_m) \
            - w * w * sleeper_mass_kg
        return kp * kb / (kp + kb) / spacing_m
    return s


def continuous_receptance(rail: Rail, foundation_N_per_m2, frequency_Hz,
                          x_m: float = 0.0) -> np.ndarray:
    """Receptance (m/N) at ``x_m`` from the load of the infinite rail of ``rail.theory`` on a
    continuous foundation ``s(omega)`` (N/m^2, a number or a function): Timoshenko by
    :func:`timoshenko_beam_receptance`, Euler-Bernoulli by its ``kGA -> inf`` limit,
    ``W(x) = exp(-a|x|/sqrt2) (cos + sin)(a x / sqrt 2) / (2 sqrt 2 EI a^3)`` in complex form,
    ``a = (D / EI)^(1/4)``."""
    if rail.timoshenko:
        return timoshenko_beam_receptance(rail, foundation_N_per_m2, frequency_Hz, x_m)
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    out = []
    for fi in np.atleast_1d(np.asarray(frequency_Hz, dtype=float)):
        w = 2 * np.pi * fi
        s = complex(foundation_N_per_m2(w) if callable(foundation_N_per_m2)
                    else foundation_N_per_m2)
        # EI xi^4 + D: roots xi^2 = +- i sqrt(D / EI); beta_j = sqrt(-eta_j), Re > 0
        D = s - m * w * w
        r = np.sqrt(D / EI + 0j)
        eta = np.array([1j * r, -1j * r])
        beta = np.sqrt(-eta)
        beta = np.where(beta.real < 0, -beta, beta)
        A = 1.0 / (EI * (eta - eta[::-1]))
        out.append(np.sum(A * np.exp(-beta * abs(x_m)) / (2 * beta)))
    return np.array(out)
