"""The mesh rule: how many rail elements per bay a frequency needs.

Rule: the element length ``L = d / q`` must not exceed ``lambda(f_max) / N`` with ``lambda`` the
shortest bending wavelength of the *free* rail at the highest frequency asked for (Euler-
Bernoulli ``2 pi (EI / (m w^2))^(1/4)``) and ``N = ELEMENTS_PER_WAVELENGTH = 16``, and at least
q = 14 from 0.95 of the pinned-pinned frequency on (:data:`PINNED_PINNED_ELEMENTS`); Timoshenko:
``q >= f / 100 Hz`` up to 2000 Hz, refused above (see :data:`TIMOSHENKO_HZ_PER_ELEMENT`). The
free rail's wave is shorter than the supported one's, so the rule errs on the safe side of the
foundation. Calibrated against a converged mesh (q = 32 Euler-Bernoulli, q = 64 Timoshenko),
slab and ballasted, 0 and 100 kN, load over a pad and at mid-span, load point and 1.35 m and 3 m
away: for Euler-Bernoulli N = 16 keeps every receptance within 0.5 % of the converged one below the
pinned-pinned resonance; the lightly damped peak itself needs q >= 14
(:data:`PINNED_PINNED_ELEMENTS`). Timoshenko
elements converge as O(L^2) on the supported track (see :data:`TIMOSHENKO_HZ_PER_ELEMENT`),
hence a frequency rule. Checked by test_mesh_rule against q = 16 (Euler-Bernoulli) and q = 64
(Timoshenko).

:func:`refine` returns a config whose mesh satisfies the rule (the configured ``q`` times the
smallest integer that does, so every node, the load's included, stays a node) or raises
ConfigError naming the limit: ``track.elements_per_bay`` is at most 64.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.solve.frequency import timoshenko_wavenumbers

ELEMENTS_PER_WAVELENGTH = 16.0            # Euler-Bernoulli
#: Euler-Bernoulli near the pinned-pinned resonance (free wavelength 2 d there): its lightly
#: damped peak needs q >= 14 (L = lambda / 28) once f_max reaches 0.95 f_pp. Measured against
#: q = 32 and 64 (40 bays, absorbing ends, slab and ballasted, 0 and 100 kN, load over a pad
#: and at mid-span, at the load and 1.35 m and 3 m away): the N = 16 rule's q = 8-10 misses
#: 0.5 % first at the peak (1422 Hz: q = 8 2.1 %, q = 10 0.87 %), q = 12 0.55 %, q = 14 0.29 %
#: (the verification page `timoshenko`, case `mesh_rule`), on whole-hertz frequencies: at f_pp
#: itself a mid-span load drives an undamped mode (its nodes at the pads, which do not move),
#: whose response is unbounded, so no mesh is within 0.5 % within a fraction of a hertz of it.
PINNED_PINNED_ELEMENTS = 14
PINNED_PINNED_FRACTION = 0.95
#: Timoshenko (interdependent-interpolation stiffness, mean of consistent and lumped mass,
#: :func:`railpad_sim.model.components.rail_element`): the free rail's waves converge as O(L^4), but
#: the supported track's as O(L^2) (the complex Floquet wavenumber of a bay: q = 4 -> 16 cuts
#: its error 16-fold). The cause: at a pad the shear force jumps, so the rail's slope has a kink
#: [w'] = F_pad / kappa G A, and the lumped half of the mass misses the inertia
#: (m L^2 / 12) [w'] omega^2 there, which only a smooth field cancels. Adding it back as
#: -omega^2 (m L^2 / 12 kappa G A) F_pad restores O(L^4) (q = 4 -> 8: 17x at 974 Hz), but it
#: is a frequency-dependent complex term (the pad's damping enters F_pad) that the time-domain
#: system cannot carry, so it is not applied: both domains step the same discrete model. Measured
#: highest error over 50-2000 Hz against q = 64 (slab and
#: ballasted, 0 and 100 kN, load over a pad and at mid-span, at the load and 1.35 m and 3 m
#: away): q = 8: first 0.5 % miss at 888 Hz, q = 12: 1445 Hz, q = 16: none (max 0.45 %),
#: q = 20: max 0.28 %. Rule: q >= f / 100 Hz, so q = 20 at the limit, 1.8x inside 0.5 %; not
#: calibrated above TIMOSHENKO_LIMIT_HZ, so refused there.
TIMOSHENKO_HZ_PER_ELEMENT = 100.0
TIMOSHENKO_LIMIT_HZ = 2000.0
MAX_ELEMENTS_PER_BAY = 64


def free_wavenumber(rail, frequency_Hz: float) -> float:
    """Largest real wavenumber (rad/m) of the free rail at ``frequency_Hz``."""
    w = 2 * math.pi * float(frequency_Hz)
    if rail.timoshenko:
        return float(np.max(np.abs(timoshenko_wavenumbers(rail, 0.0, [frequency_Hz]).real)))
    return (rail.mass_per_length_kg_per_m * w * w / rail.bending_stiffness_N_m2) ** 0.25


def pinned_pinned_Hz(rail, pad_spacing_m: float) -> float:
    """The Euler-Bernoulli rail's pinned-pinned frequency (Hz): the free bending wave of
    wavelength 2 d, ``(pi / d)^2 sqrt(EI / m) / 2 pi``."""
    return (math.pi / pad_spacing_m) ** 2 * math.sqrt(
        rail.bending_stiffness_N_m2 / rail.mass_per_length_kg_per_m) / (2 * math.pi)


def max_frequency_Hz(rail, element_length_m: float, pad_spacing_m: float = 0.6) -> float:
    """Highest frequency (Hz) the rule allows for elements of ``element_length_m``."""
    q = pad_spacing_m / element_length_m
    if rail.timoshenko:
        return min(TIMOSHENKO_HZ_PER_ELEMENT * q, TIMOSHENKO_LIMIT_HZ)
    lo, hi = 1.0, 1e6
    k_max = 2 * math.pi / (ELEMENTS_PER_WAVELENGTH * element_length_m)
    if free_wavenumber(rail, hi) > k_max:
        for _ in range(80):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if free_wavenumber(rail, mid) <= k_max else (lo, mid)
    else:
        lo = hi
    if q < PINNED_PINNED_ELEMENTS - 1e-9:
        lo = min(lo, PINNED_PINNED_FRACTION * pinned_pinned_Hz(rail, pad_spacing_m))
    return lo


def required_elements_per_bay(rail, pad_spacing_m: float, frequency_Hz: float) -> int:
    """Smallest q the rule allows at ``frequency_Hz`` (Timoshenko: more than the limit above
    TIMOSHENKO_LIMIT_HZ)."""
    if rail.timoshenko:
        if frequency_Hz > TIMOSHENKO_LIMIT_HZ:
            return MAX_ELEMENTS_PER_BAY + 1
        return max(1, math.ceil(frequency_Hz / TIMOSHENKO_HZ_PER_ELEMENT - 1e-9))
    k = free_wavenumber(rail, frequency_Hz)
    need = max(1, math.ceil(ELEMENTS_PER_WAVELENGTH * k * pad_spacing_m / (2 * math.pi) - 1e-9))
    if frequency_Hz >= PINNED_PINNED_FRACTION * pinned_pinned_Hz(rail, pad_spacing_m):
        need = max(need, PINNED_PINNED_ELEMENTS)
    return need


def refine(config, frequency_Hz: float, even: bool = False):
    """``config`` with ``track.elements_per_bay`` a multiple of the configured one (even, with
    ``even``) that meets the rule at ``frequency_Hz``; the config itself if it does."""
    g = config.geometry
    need = required_elements_per_bay(config.rail, g.pad_spacing_m, frequency_Hz)
    q = g.elements_per_bay
    factor = max(1, math.ceil(need / q))
    while even and (q * factor) % 2:
        factor += 1
    if q * factor > MAX_ELEMENTS_PER_BAY:
        limit = max_frequency_Hz(config.rail, g.pad_spacing_m / (
            MAX_ELEMENTS_PER_BAY // q * q), g.pad_spacing_m)
        raise ConfigError("track.elements_per_bay", q * factor,
                          f"at most {MAX_ELEMENTS_PER_BAY}: {frequency_Hz:g} Hz needs more for "
                          f"0.5 % accuracy (the mesh rule, rail.theory {config.rail.theory}); "
                          f"frequencies up to {limit:.0f} Hz are allowed")
    if factor == 1:
        return config
    return dataclasses.replace(config, geometry=dataclasses.replace(
        g, elements_per_bay=q * factor))
