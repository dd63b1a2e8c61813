"""The railpad law of Koroma, Hussein & Owen (paper section 2).

Static law (Eq. 1), fitted in kN and mm about the clip/rail preload ``p_c``::

    p(u) = a1 u + a3 u^3 + a5 u^5 + a7 u^7      [p in kN, u in mm]

``u`` is the pad compression measured from the equilibrium at the clip/rail preload (positive =
compressed further), ``p`` the force added to that preload, so the pad's total force is
``clip_preload_N + p``. All methods here take and return SI units (m, N, N/m, N s/m).

Dynamic stiffness (Eq. 3) ``gamma k_t + i w c`` with preload-dependent damping (Eq. 4)
``c = c0 (1 + beta^r)``, ``beta = (p_total - p_c) / p_c``. The fit of Eq. 4 was made on preloads of
20 to 80 kN, i.e. ``beta >= 0``; for a pad unloaded below ``p_c`` (``beta < 0``, which happens to
pads a few bays from a load) ``beta^r`` has no real value, and we take ``max(beta, 0)``: damping
stays at ``c0``. The difference from any odd extension is below ``|beta|^r``, i.e. under 1 % of
``c0`` for the 5 % unloading the paper's Table 1 shows.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.model.params import ParamGroup, param

_MM_PER_M = 1e3
_N_PER_KN = 1e3


class LawFormulas:
    """The law's formulas, elementwise: for :class:`PadLaw` (scalar coefficients) and for
    :class:`PadLaws` (one coefficient per pad, arrays of equal length)."""

    a1_kN_per_mm: Any
    a3_kN_per_mm3: Any
    a5_kN_per_mm5: Any
    a7_kN_per_mm7: Any
    clip_preload_N: Any
    damping_c0_N_s_per_m: Any
    damping_exponent_r: Any
    damping_reference_preload_N: Any
    dynamic_factor_gamma: Any

    # -- static law, SI ---------------------------------------------------------------------
    def _coefficients(self):
        return (self.a1_kN_per_mm, self.a3_kN_per_mm3, self.a5_kN_per_mm5, self.a7_kN_per_mm7)

    def force_N(self, u_m):
        """Force added to the clip preload (N) at compression ``u_m`` (m) from that equilibrium."""
        x = np.asarray(u_m, dtype=float) * _MM_PER_M
        a1, a3, a5, a7 = self._coefficients()
        x2 = x * x
        return _N_PER_KN * x * (a1 + x2 * (a3 + x2 * (a5 + x2 * a7)))

    def total_force_N(self, u_m):
        """Total pad force (N): clip preload plus :meth:`force_N`."""
        return self.clip_preload_N + self.force_N(u_m)

    def tangent_stiffness_N_per_m(self, u_m):
        """Tangent stiffness dp/du (N/m) at compression ``u_m`` (m)."""
        x2 = (np.asarray(u_m, dtype=float) * _MM_PER_M) ** 2
        a1, a3, a5, a7 = self._coefficients()
        return _N_PER_KN * _MM_PER_M * (a1 + x2 * (3 * a3 + x2 * (5 * a5 + x2 * 7 * a7)))

    def secant_stiffness_N_per_m(self, u_m, u_ref_m=0.0):
        """Secant stiffness (p(u) - p(u_ref)) / (u - u_ref) (N/m); the tangent where they meet."""
        u = np.asarray(u_m, dtype=float)
        du = u - u_ref_m
        same = np.abs(du) < 1e-15
        safe = np.where(same, 1.0, du)
        ks = (self.force_N(u) - self.force_N(u_ref_m)) / safe
        return np.where(same, self.tangent_stiffness_N_per_m(u), ks)

    # -- damping and dynamic stiffness --------------------------------------------------------
    def damping_N_s_per_m(self, preload_N):
        """Damping c = c0 (1 + max(beta, 0)^r) (N s/m) of a pad under total preload (N)."""
        beta = (np.asarray(preload_N, dtype=float) - self.damping_reference_preload_N) \
            / self.damping_reference_preload_N
        return self.damping_c0_N_s_per_m * (1.0 + np.maximum(beta, 0.0) ** self.damping_exponent_r)

    def dynamic_stiffness_N_per_m(self, u_m, omega_rad_s):
        """Complex dynamic stiffness gamma k_t + i w c (N/m) of a pad statically compressed u_m."""
        kt = self.tangent_stiffness_N_per_m(u_m)
        c = self.damping_N_s_per_m(self.total_force_N(u_m))
        return self.dynamic_factor_gamma * kt + 1j * np.asarray(omega_rad_s) * c


@dataclasses.dataclass(frozen=True)
class PadLaw(ParamGroup, LawFormulas):
    """Railpad static law and damping; defaults are the paper's studded rubber pad."""

    section = "pad"

    a1_kN_per_mm: float = param(20.00, "linear coefficient a1 of p(u) (kN/mm = MN/m)",
                                low=0.0, low_open=True, high=1e4)
    a3_kN_per_mm3: float = param(3.94, "cubic coefficient a3 of p(u) (kN/mm^3)",
                                 low=-1e4, high=1e4)
    a5_kN_per_mm5: float = param(-1.78, "quintic coefficient a5 of p(u) (kN/mm^5)",
                                 low=-1e4, high=1e4)
    a7_kN_per_mm7: float = param(3.28, "septic coefficient a7 of p(u) (kN/mm^7)",
                                 low=-1e4, high=1e4)
    clip_preload_N: float = param(20.36e3, "preload of each pad by clips and rail weight (N)",
                                  low=0.0, low_open=True, high=1e6)
    damping_c0_N_s_per_m: float = param(14.66e3, "damping c0 at the reference preload (N s/m)",
                                        low=0.0, high=1e8)
    damping_exponent_r: float = param(1.74, "exponent r of the preload influence on damping (-)",
                                      low=0.0, low_open=True, high=10.0)
    damping_reference_preload_N: float = param(20.36e3, "reference preload p_c of Eq. 4 (N)",
                                               low=0.0, low_open=True, high=1e6)
    dynamic_factor_gamma: float = param(3.4, "factor gamma on the tangent stiffness in the "
                                        "dynamic stiffness (-)", low=0.0, low_open=True,
                                        high=100.0)

    def __post_init__(self):
        super().__post_init__()
        # p'(u) is a cubic in s = u^2; the law is strictly increasing iff it has no root s >= 0.
        g = [7 * self.a7_kN_per_mm7, 5 * self.a5_kN_per_mm5, 3 * self.a3_kN_per_mm3,
             self.a1_kN_per_mm]
        while g and g[0] == 0.0:
            g.pop(0)
        roots = np.roots(g) if len(g) > 1 else np.array([])
        bad = [r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and r.real >= 0]
        if bad:
            u_mm = float(np.sqrt(min(bad)))
            raise ConfigError(
                "pad.a1_kN_per_mm..a7_kN_per_mm7",
                (self.a1_kN_per_mm, self.a3_kN_per_mm3, self.a5_kN_per_mm5, self.a7_kN_per_mm7),
                f"a strictly increasing law p(u) (its tangent a1 + 3 a3 u^2 + 5 a5 u^4 + "
                f"7 a7 u^6 must stay > 0 for all u; it vanishes at |u| = {u_mm:.3g} mm)")


class PadLaws(LawFormulas):
    """One :class:`PadLaw` per pad, held as arrays of its fields (``laws[i]`` the i-th pad's):
    the same formulas, elementwise over pads, for a track whose pads differ. Arguments of the
    methods are per-pad arrays of the same length (or scalars)."""

    def __init__(self, laws: Sequence[PadLaw]):
        self.laws = tuple(laws)
        if not self.laws:
            raise ValueError("PadLaws needs at least one law")
        for f in dataclasses.fields(PadLaw):
            setattr(self, f.name, np.array([getattr(law, f.name) for law in self.laws]))

    def __len__(self) -> int:
        return len(self.laws)

    def subset(self, index) -> PadLaws:
        """The laws of the pads ``index`` (an index array), in that order."""
        return PadLaws([self.laws[int(i)] for i in np.asarray(index).ravel()])
