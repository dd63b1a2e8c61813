"""Steady response of the nonlinear track to ``P0 + P1 sin(w t)``: fundamental and harmonics.

With nonlinear pads the response to a harmonic load is periodic but not sinusoidal. Over a
window of whole periods the load-point displacement is fitted by least squares to
``y0 + sum_k (A_k sin(k w t) + B_k cos(k w t))``, k = 1..3 (:func:`steady.fit_harmonics`):
the receptance of the fundamental is ``H1 = (A_1 + i B_1) / P1`` (m/N; the linearised
receptance in the limit P1 -> 0), and the 2nd and 3rd harmonic ratios are ``|Y_k| / |Y_1|``.
The settling rule is that of the linear time method (:class:`steady.SettlingCriteria`, the end
reflections waited for): the relative change of ``H1`` between windows one period apart.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from railpad_sim.solve import nonlinear
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import (
    ReceptanceView,
    SettlingCriteria,
    fit_harmonics,
    reflection_wait_periods,
)
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig

ORDERS = 3


@dataclasses.dataclass(frozen=True)
class HarmonicResponse(ReceptanceView):
    """Steady response at one (P0, P1, f): ``receptance_m_per_N`` of the fundamental (complex),
    ``harmonic_ratios`` (2nd, 3rd: amplitude over the fundamental's), ``mean_displacement_m``
    (y0), ``change`` of H1 at the deciding check, ``periods`` simulated, ``settled``,
    pad ``separations`` (events over the run), ``extrapolation`` of the pad law, if any."""

    static_load_N: float
    amplitude_N: float
    frequency_Hz: float
    receptance_m_per_N: complex
    harmonic_ratios: tuple[float, float]
    mean_displacement_m: float
    change: float
    periods: int
    settled: bool
    separations: int
    extrapolation: str | None = None   # where the pad law left its fitted range


def steady_response(config: TrackConfig, static_load_N: float, amplitude_N: float,
                    frequency_Hz: float, criteria: SettlingCriteria = SettlingCriteria()
                    ) -> HarmonicResponse:
    """Step the nonlinear track at ``1 / (steps_per_period f)`` from rest in the static state
    of P0 (pads relaxed there) until H1 settles or ``max_periods``."""
    if not (np.isfinite(frequency_Hz) and frequency_Hz > 0):
        raise ValueError(f"frequency_Hz = {frequency_Hz!r} is not allowed: a finite number > 0")
    if not (np.isfinite(amplitude_N) and amplitude_N != 0):
        raise ValueError(f"amplitude_N = {amplitude_N!r} is not allowed: finite and not 0")
    model = config.model()
    static = solve_static(model, static_load_N, config.newton)
    track = nonlinear.build(model, static, config.pad_dynamics.relaxation_time_s)
    system = track.system(frequency_Hz)
    pads = track.pads(system)
    spp = criteria.steps_per_period
    dt = 1.0 / (spp * frequency_Hz)
    dof = model.load_dof
    stepper = make_stepper(system, dt, HarmonicPointLoad(
        model.n_dofs, dof, amplitude_N, frequency_Hz, static_N=static_load_N),
        u0=static.u_m, **config.stepping.kwargs())
    window = criteria.window_periods
    first = max(criteria.min_periods, window + 1)
    wait = reflection_wait_periods(model, frequency_Hz, criteria)
    beyond = wait > criteria.max_periods
    first = max(first, min(int(np.ceil(wait)), criteria.max_periods))
    keep = (window + 1) * spp
    buf = np.empty(0)
    previous = None
    change = np.inf
    for period in range(1, criteria.max_periods + 1):
        buf = np.concatenate([buf, stepper.advance(spp, record_dofs=dof)])[-keep:]
        if period < first - 1:
            continue
        t = (stepper.n_steps - window * spp + 1 + np.arange(window * spp)) * dt
        coef, y0 = fit_harmonics(t, buf[-window * spp:], frequency_Hz, ORDERS)
        if previous is not None:
            change = abs(coef[0] - previous) / abs(coef[0])
            if period >= first and ((change <= criteria.tolerance and not beyond)
                                    or period == criteria.max_periods):
                break
        previous = coef[0]
    settled = change <= criteria.tolerance and not beyond
    ratios = (float(abs(coef[1]) / abs(coef[0])), float(abs(coef[2]) / abs(coef[0])))
    return HarmonicResponse(
        static_load_N=float(static_load_N), amplitude_N=float(amplitude_N),
        frequency_Hz=float(frequency_Hz), receptance_m_per_N=complex(coef[0] / amplitude_N),
        harmonic_ratios=ratios, mean_displacement_m=y0, change=float(change), periods=period,
        settled=bool(settled), separations=pads.separations, extrapolation=pads.extrapolation())
