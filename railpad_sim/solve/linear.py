"""The track linearised about a static state: what both dynamic solvers consume.

About the static equilibrium ``u0`` the dynamic displacement ``w = u - u0`` obeys
``M w'' + C w' + K w = P(t) - P0`` with ``K = K_B + B^T diag(gamma k_t) B`` and
``C = C_B + B^T diag(c) B`` (``B w`` the pad compressions: rail minus sleeper, the rail alone on
the slab, where C is diagonal; ``K_B, C_B`` the rail and the ballast), ``k_t`` and ``c`` taken at
each pad's preload (paper Eq. 3-4, 10). The static load is carried by ``u0``; only the load's
change from ``P0`` drives ``w``. This is the paper's model: the pads respond to the dynamic load
with their preloaded dynamic stiffness, not with the static law.

Absorbing ends add a frequency-dependent complex stiffness at the end nodes
(:meth:`LinearTrack.end_band`): exact in the frequency domain; in the time domain a harmonic run
at ``f0`` uses it at ``f0`` (:meth:`LinearTrack.system_at`: real part in K, imaginary part over
``omega0`` in C), which is exact for the steady state at ``f0``.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.model.track import TrackModel
from railpad_sim.solve.static import StaticState
from railpad_sim.solve.system import DynamicSystem, add_pair_tangent, local

#: frequency (Hz) absorbing ends are tuned to in a time-domain run without a harmonic load
NON_HARMONIC_TUNING_HZ = 100.0


@dataclasses.dataclass(frozen=True)
class LinearTrack:
    """A track model, the static state it is linearised about and the resulting system."""

    model: TrackModel
    static: StaticState
    system: DynamicSystem   # linear: M, C (pads, ballast), K; SI units; without the ends' terms
    pad_stiffness_N_per_m: np.ndarray  # gamma k_t per pad (N/m)
    pad_damping_N_s_per_m: np.ndarray  # c per pad (N s/m)

    @property
    def load_dof(self) -> int:
        return self.model.load_dof

    def end_band(self, omega: float) -> np.ndarray | None:
        """Complex lower band of the absorbing ends' dynamic stiffness at ``omega`` (rad/s),
        None on simply supported ends."""
        return self.model.end_band(omega)

    def system_at(self, frequency_Hz: float) -> DynamicSystem:
        """The time-domain system for a harmonic load at ``frequency_Hz``: :attr:`system` itself
        on simply supported ends; with absorbing ends, their dynamic stiffness at that frequency
        (at :data:`NON_HARMONIC_TUNING_HZ` for 0) as a stiffness and a dashpot."""
        return tuned_ends(self.model, self.system, frequency_Hz)

    def pad_forces_N(self, w: np.ndarray, w_dot: np.ndarray) -> np.ndarray:
        """Total force in every pad (N): preload plus gamma k_t x + c x' of its compression."""
        wp = self.model.pad_compressions_m(w)
        vp = self.model.pad_compressions_m(w_dot)
        if wp.ndim > 1:
            return self.static.preload_N[:, None] + self.pad_stiffness_N_per_m[:, None] * wp \
                + self.pad_damping_N_s_per_m[:, None] * vp
        return self.static.preload_N + self.pad_stiffness_N_per_m * wp \
            + self.pad_damping_N_s_per_m * vp


def tuned_ends(model: TrackModel, system: DynamicSystem, frequency_Hz: float) -> DynamicSystem:
    """``system`` with the absorbing ends' dynamic stiffness ``D`` at ``frequency_Hz`` as a
    spring, a mass and a dashpot on each end node (unchanged on simply supported ends):
    ``D = K_e - w0^2 M_e + i w0 C_e`` exactly at ``w0``, with ``K_e`` the positive and
    ``-w0^2 M_e`` the negative part of ``Re D`` (eigen-split) and ``C_e = Im D / w0`` (positive
    semi-definite: the semi-infinite track only takes energy). All three are positive
    semi-definite, so the tuned system is stable and passive at every frequency; it is exact
    in the steady state at ``w0`` and an approximation of the infinite track elsewhere."""
    if not model.absorbing:
        return system
    f = float(frequency_Hz) if frequency_Hz and frequency_Hz > 0 else NON_HARMONIC_TUNING_HZ
    omega = 2 * math.pi * f
    Ks, Ms, Cs = [], [], []
    for D in model.end_impedances(omega):
        lam, V = np.linalg.eigh((D.real + D.real.T) / 2)
        Ks.append((V * np.maximum(lam, 0.0)) @ V.T)
        Ms.append((V * np.maximum(-lam, 0.0)) @ V.T / omega ** 2)
        Ci = (D.imag + D.imag.T) / 2 / omega
        lc, Vc = np.linalg.eigh(Ci)
        Cs.append((Vc * np.maximum(lc, 0.0)) @ Vc.T)     # rounding below zero: clipped
    bw = max(system.bandwidth, model.bandwidth)
    K = _widen(system.stiffness_band, bw) + model.end_band_of(Ks)
    M = _widen(system.mass_band, bw) + model.end_band_of(Ms)
    C = _widen(system.damping_band, bw) + model.end_band_of(Cs)
    return DynamicSystem(M, C, K, system.internal)


def _widen(ab: np.ndarray, bw: int) -> np.ndarray:
    out = np.zeros((bw + 1, ab.shape[1]))
    out[:ab.shape[0]] = ab
    return out


def linearise(model: TrackModel, static: StaticState) -> LinearTrack:
    """Linearise the track about ``static`` (paper section 3.4.2); every pad by its own law."""
    pad = model.pad_laws
    k_pad = pad.dynamic_factor_gamma * static.stiffness_N_per_m
    c_pad = pad.damping_N_s_per_m(static.preload_N)
    pads = model.supported_pads
    top, bottom = model.pad_pairs
    K = model.beam_stiffness_band.copy()
    add_pair_tangent(K, top, bottom, k_pad[pads])
    C = model.structure_damping_band
    if model.ballasted:
        C = _widen(C, model.bandwidth)
    else:
        C = C.copy()
    add_pair_tangent(C, top, bottom, c_pad[pads])
    for F in model.static_forces:      # contacts at their static state (a hanging sleeper)
        x0 = local(static.u_m, F.top, F.bottom)
        add_pair_tangent(K, F.top, F.bottom, F.tangent_at_rest(x0))
        add_pair_tangent(C, F.top, F.bottom, F.damping_at_rest(x0))
    return LinearTrack(model=model, static=static,
                       system=DynamicSystem(model.mass_band, C, K),
                       pad_stiffness_N_per_m=k_pad, pad_damping_N_s_per_m=c_pad)
