"""``exp`` and ``log`` in plain arithmetic, for the compiled kernels' vectorised loops.

Without Intel's SVML (not on the registries' numba), LLVM calls libm once per element for
``math.exp`` and ``math.log``, which keeps a loop over the pads scalar: the damping law's power
``beta^r`` was three quarters of a pad trial. These are the textbook reductions, written so
that LLVM vectorises them (bit casts, integer shifts, polynomials; no calls, no branches):

- :func:`log_pos`: ``x = 2^k m`` with ``m`` in [sqrt(2)/2, sqrt(2)), ``log m = 2 atanh(s)``,
  ``s = (m - 1) / (m + 1)``, the odd series to ``s^23`` (``s^2 < 0.0295``: the next term is
  below 1e-18 of the sum), ``k ln 2`` with ``ln 2`` split in two (Cody and Waite);
- :func:`exp_small`: ``y = n ln 2 + t``, ``|t| <= ln(2) / 2``, the Taylor series to ``t^13``
  (next term below 2e-17), times ``2^n`` built from its bits.

Accuracy (tested against ``math``): within 2 ulp over the ranges stated. Assumptions: ``log_pos``
takes positive normal finite ``x`` (others give a wrong finite number, not NaN); ``exp_small``
takes ``|y| < 708`` (larger ``y`` is clamped: ``exp(708)`` at most).
"""
from __future__ import annotations

import math

from railpad_sim.solve.backends.jit import AVAILABLE

LN2_HI = 6.93147180369123816490e-01    # ln 2 to 32 bits: n LN2_HI exact for |n| < 2^20
LN2_LO = 1.90821492927058770002e-10    # ln 2 - LN2_HI
INV_LN2 = 1.44269504088896338700e+00
ROUND = 6755399441055744.0             # 1.5 2^52: x + ROUND - ROUND rounds x to an integer
ROUND_BITS = 0x4338000000000000        # its bits: those of ROUND + k are ROUND_BITS + k
SQRT_HALF_BITS = 0x3FE6A09E667F3BCD    # sqrt(2) / 2
MANTISSA = 0x000FFFFFFFFFFFFF
#: 1 / q! for q = 12 .. 0 (Horner order)
_EXP_TAYLOR = tuple(1 / math.factorial(q) for q in range(12, -1, -1))

if AVAILABLE:
    from railpad_sim.solve.backends.jit import bits_f64, f64_bits, jit

    @jit(inline="always")
    def log_pos(x):  # pragma: no cover - compiled
        """Natural log of a positive normal finite float64 (see the module notes)."""
        ix = f64_bits(x) - SQRT_HALF_BITS
        k = ix >> 52                                    # arithmetic shift: x = 2^k m
        m = bits_f64((ix & MANTISSA) + SQRT_HALF_BITS)
        f = m - 1.0
        s = f / (2.0 + f)
        z = s * s
        R = 1 / 23
        R = R * z + 1 / 21
        R = R * z + 1 / 19
        R = R * z + 1 / 17
        R = R * z + 1 / 15
        R = R * z + 1 / 13
        R = R * z + 1 / 11
        R = R * z + 1 / 9
        R = R * z + 1 / 7
        R = R * z + 1 / 5
        R = R * z + 1 / 3
        R = R * z
        dk = bits_f64(k + ROUND_BITS) - ROUND            # float(k), without cvtsi2sd
        return dk * LN2_HI + ((2.0 * s + 2.0 * s * R) + dk * LN2_LO)

    @jit(inline="always")
    def exp_small(y):  # pragma: no cover - compiled
        """``exp(y)`` for ``|y| < 708`` (see the module notes)."""
        y = min(max(y, -708.0), 708.0)
        t_ = y * INV_LN2 + ROUND
        n = t_ - ROUND                                  # round(y / ln 2)
        t = (y - n * LN2_HI) - n * LN2_LO
        p = 1 / 6227020800
        for c in _EXP_TAYLOR:
            p = p * t + c
        ni = f64_bits(t_) - ROUND_BITS                  # n as an integer
        return p * bits_f64((ni + 1023) << 52)
