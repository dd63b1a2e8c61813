"""Page: the nonlinear railpads (:mod:`railpad_sim.model.pad_dynamics`) in the time domain.

Every reference here is independent of :class:`railpad_sim.model.pad_dynamics.NonlinearPads`: the
pad law, its free energy and its dissipation are restated in
:mod:`railpad_sim.verification.nonlinear_reference` from the docstrings alone; solve_ivp,
solve_static, the linearised model and the frequency-domain solve are the other references.

The functions below compute and return the measured numbers (no judging); the cases judge them
with the module's tolerances, and ``test/test_nonlinear_pads.py`` asserts the same numbers
against the same tolerances at the full size's arguments (the defaults here). The pure-Python
stepper costs 0.5-1 ms a step, so the ``tiny`` size runs shorter histories.
"""
from __future__ import annotations

from railpad_sim.verification.nonlinear.common import (
    DAMPED_IMBALANCE_MAX,
    EPISODE_GAIN_MAX,
    FLIGHT_GAIN_MAX,
    LIFT_OFF_IMBALANCE_DAMPED,
    LIFT_OFF_IMBALANCE_ELASTIC,
    OSC_ERROR_MAX,
    OSC_RATIO_RANGE,
    OSC_REFERENCE_RTOL,
    OSC_RICHARDSON_FRACTION,
    PAPER_AMPLITUDE_MAX,
    PAPER_PHASE_DEG_MAX,
    PULSE_WORK_RTOL,
    RAMP_LAG_RANGE,
    SLS_MATCH,
    SMALL_AMPLITUDE_RTOL,
    STATIC_RTOL,
    TRACK_ERROR_MAX,
    TRACK_RATIO_RANGE,
    UNDAMPED_DRIFT_MAX,
)
from railpad_sim.verification.nonlinear.convergence import run_oscillator, run_track_order
from railpad_sim.verification.nonlinear.energy import run_energy, run_static_step
from railpad_sim.verification.nonlinear.figure import (
    FIGURE_HARMONIC_GROWTH_MIN,
    FIGURE_SMALL_FUNDAMENTAL_MAX,
    FIGURE_SMALL_HARMONIC_MAX,
    run_figure_nonlinear,
)
from railpad_sim.verification.nonlinear.lift_off import run_lift_off
from railpad_sim.verification.nonlinear.limits import (
    NEWTON_EFFECT_MAX,
    run_newton_tolerance,
    run_slow_ramp,
    run_small_amplitude,
)

from ..case import Case, Page

PAGE = Page(
    id="nonlinear_pads",
    title="Nonlinear pads in the time domain",
    intro=("The nonlinear railpads of railpad_sim.model.pad_dynamics (the static law scaled by the "
           "dynamic factor gamma about a relaxed compression z with z' = (x - z) / tau, the "
           "load-dependent damping c(F_e), no tension: lift-off and re-contact) stepped with "
           "the Bathe scheme. The references are independent of the model's code: the pad law, "
           "its free energy and dissipation restated in "
           "railpad_sim/verification/nonlinear_reference.py from the docstrings, solve_ivp, "
           "solve_static, the linearised model and the frequency-domain solve. "
           "test/test_nonlinear_pads.py asserts the same numbers at the full size."),
    cases=(
        Case("oscillator", "One pad, one mass against solve_ivp (step and harmonic)",
             "independent solution: solve_ivp (Radau at rtol 1e-10, itself checked against "
             "DOP853 at rtol 1e-12) on the independent pad law; convergence order 2",
             f"error ratio {OSC_RATIO_RANGE[0]:g} to {OSC_RATIO_RANGE[1]:g} per halving of dt, "
             f"error < {OSC_ERROR_MAX:g} at 200 steps, Richardson below "
             f"{OSC_RICHARDSON_FRACTION:g} of the finest error, reference's own error < "
             f"{OSC_REFERENCE_RTOL:g}",
             "M x'' + C x' + K x + F_pad - P_clip = f(t), tau = 4 ms (comparable to the ~10 ms "
             "period, so z moves a lot); a 0 -> 80 kN step (F_e overshoots to 136 kN, c(F_e) "
             "triples) and 50 kN +- 30 kN at 120 Hz. The integrator is second order: 3.6-4.4 "
             "allows the O(dt^3) term at 50-200 steps a period, and Richardson's "
             "(4 u_{dt/4} - u_{dt/2}) / 3 far closer to the reference than u_{dt/4} shows that "
             "the whole difference is the integrator's O(dt^2) error, no model mismatch (a wrong "
             "gamma, damping at the total force, z advanced by another rule leave an O(1) floor: "
             "ratios -> 1). Tiny: 0.02 s instead of 0.04 s at the same steps, the DOP853 "
             "solution as the reference (no cross-check).", run_oscillator),
        Case("track_order", "Second-order convergence of the nonlinear track",
             "convergence order 2 against Richardson's (4 u_{dt/8} - u_{dt/4}) / 3",
             f"error ratio {TRACK_RATIO_RANGE[0]:g} to {TRACK_RATIO_RANGE[1]:g}, error < "
             f"{TRACK_ERROR_MAX:g} at dt = 0.1 ms (40 steps a period)",
             "20 bays, 50 kN + 20 kN at 250 Hz, tau = 2 ms (F_e of 18-51 kN: well nonlinear, the "
             "damping crossing its p_c kink on the far pads), dt = 0.1 ms to 12.5 us. 3.5-4.5 "
             "admits the max norm's sampling of an oscillating error and the next order. The "
             "harmonic is faded in over 2 ms: switched on at once, its jump in dP/dt excites the "
             "mesh's unresolved modes, whose velocity the dashpots feed into the pad forces "
             "(ratios 2.5-3.2 until dt resolves them). Tiny: 5 ms instead of 10 ms.",
             run_track_order),
        Case("energy", "Energy: conserved with elastic pads, balanced with damped relaxing pads",
             "energy conservation and the dissipation of pad_dynamics' docstring, from the "
             "independent free energy psi(x, z) and dissipation rates",
             f"undamped: pulse work stored to {PULSE_WORK_RTOL:g}, drift < "
             f"{UNDAMPED_DRIFT_MAX:g} of it; damped: |W - stored - dashpots - relaxation| < "
             f"{DAMPED_IMBALANCE_MAX:g} of W, each dissipation a real share",
             "Undamped (c0 = 0, tau = inf), 20 bays at 50 kN, a sin^2 pulse of 30 kN for 5 ms, "
             "then free ringing at 10 us: Bathe's numerical loss is N (w dt)^4 / 144 over N "
             "steps (spectral radius 1 - (w dt)^4 / 288), 1e-4 over 10^4 steps at 550 Hz; the "
             "ringing energy sits just above the cut-on (measured drift ~1e-5). A force not the "
             "gradient of psi, a first-order sub-step or dt = 20 us break it. Damped (c0 = "
             "14.66 kN s/m, tau = 5 ms, dt = 20 us): trapezoidal quadratures O((w dt)^2 / 12) ~ "
             "1e-4; both dissipations carry a third or more, so leaving either out fails by far. "
             "Tiny: 1000 ringing steps instead of 10^4 and 30 ms of the damped run instead of "
             "60 ms (the drift check then bites on a wrong force gradient, not on the scheme's "
             "small loss).", run_energy),
        Case("static_step", "The 0 -> 100 kN static-load step settles to solve_static",
             "solve_static of the same model; the independent pad law at every step",
             f"{STATIC_RTOL:g} of the largest displacement and preload after 100 ms; pad "
             "forces >= 0, exactly 0 where (and only where) a pad is separated",
             "TrackSimulation with nonlinear pads at rest at 0 kN, then a 100 kN command (the "
             "load steps, the track follows), 60 bays (the static state near the load is the "
             "200 bays' to 1e-9: checked), tau = 2 ms: settling to 1e-4 takes ~9 creep times "
             "(at most gamma tau = 6.8 ms) plus the ringing's decay; 100 ms is ~15 (bound "
             "e^-15 ~ 3e-7). The same at both sizes.", run_static_step),
        Case("lift_off", "Lift-off and re-contact",
             "the independent law's force and contact flag; the energy E = KE + strain + "
             "sum psi_c (psi with the lift-off kink) against the work and the dissipation",
             f"force 0 while separated, > 0 in contact; every separation counted; |E + D - W| "
             f"< {LIFT_OFF_IMBALANCE_ELASTIC:g} (elastic), {LIFT_OFF_IMBALANCE_DAMPED:g} "
             f"(damped) of the work; gain per episode <= {EPISODE_GAIN_MAX:g}; one-mass flight "
             f"gain <= {FLIGHT_GAIN_MAX:.0%} of its work",
             "Elastic: a 120 kN upward pulse lifts up to 11 pads, twice in 14.5 ms (the system is "
             "conservative: trapezoidal work O(dt^2) ~2e-5; the contact kink costs a local error "
             "at the switching steps only). Damped: 50 kN + 120 kN at 50 Hz, the middle pads off "
             "once a cycle; z is held while separated, so the relaxation's rate jumps at each "
             "switch (3.4e-4 at 20 us): 1e-3. A gain at re-contact (an impulse, a z or x reset, "
             "energy from the clip) shows as E + D > W. The one-mass flight (~5 tau off the pad) "
             "found the gain of 2369 J on 64 J when z relaxed while separated. Tiny: the damped "
             "run for one cycle (1 episode) instead of two.", run_lift_off),
        Case("small_amplitude", "Small-amplitude limit and the default relaxation's effect",
             "the linearised model in the time domain (the same static state and step); the "
             "frequency-domain receptance with the SLS pads (incremental_stiffness)",
             f"relaxation off: nonlinear = linearised to {SMALL_AMPLITUDE_RTOL:g}; default "
             f"tau: within {SLS_MATCH:g} of the frequency domain's effect; on the paper's "
             f"receptances < {PAPER_AMPLITUDE_MAX:.1%} and {PAPER_PHASE_DEG_MAX:g} deg",
             "50 kN + 1 N at 200 Hz, 40 bays, 2000 steps of 25 us: at 1 N the law's curvature "
             "and the Newton tolerance leave ~5e-6; a gamma off or damping at another preload "
             "move it by percents. With the default tau = 20 s the effect is ~5e-5 at 200 Hz; "
             "the start-up and dispersion are common and cancel in the ratio, leaving ~1e-6. On "
             "the paper's model (200 bays, 0-100 kN) the effect is (gamma - 1) / (gamma w tau) "
             "of the pad stiffness, ~6e-4 at 10 Hz, partly carried by the rail; tau / 100 must "
             "break it. Tiny: 20 frequencies instead of 60.", run_small_amplitude),
        Case("slow_ramp", "The slow-ramp static limit",
             "solve_static of the present load; the creep lag (gamma - 1) tau of an SLS pad",
             f"lag {RAMP_LAG_RANGE[0]:g} to {RAMP_LAG_RANGE[1]:g} of (gamma - 1) tau during the "
             f"ramp; {STATIC_RTOL:g} of solve_static 40 tau after it",
             "0 -> 100 kN over 100 ms = 100 tau (tau = 1 ms), 40 bays, dt = 0.2 ms: "
             "quasi-static. The rail in parallel shortens the lag, the dashpots lengthen it, the "
             "pads' stiffening shortens it (measured 0.98 to 0.58); pads that do not relax give "
             "6-21, pads relaxing at once 0.13-0.25, tau / 2 0.35-0.61. 40 tau after the ramp "
             "(~13 creep times) the error is ~3e-7. The same at both sizes.", run_slow_ramp),
        Case("newton_tolerance", "The Newton criterion's relative part",
             "the same runs with the absolute criterion alone (integration.relative_tolerance "
             "0, residual 1e-6 N)",
             f"{NEWTON_EFFECT_MAX:g} of the dynamic amplitude (history) and of the steady "
             "fundamental",
             "100 kN + 10 or 30 kN at 100 and 250 Hz on the default track (200 bays, tau = 20 s)"
             ", 40 steps a period for 20 periods from the static state, on the compiled stepper. "
             "The relative part stops a sub-step at a residual of 1e-3 of the largest change of "
             "a pad's force over the step, about 2 pi / 40 of its amplitude: each step's "
             "displacement error is then below ~1.6e-4 of the amplitude, and the consistent "
             "tangent makes it smaller; 1e-4 bounds it against the scheme's own error at 40 steps"
             " a period (~3e-3, track_order). Tiny: two of the four runs, 5 periods.",
             run_newton_tolerance),
        Case("figure_nonlinear", "The figure of make figure-nonlinear",
             "the linearised receptance (frequency domain) at the figure's frequencies; the "
             "nonlinear points are the CLI's (--method time --pad-model nonlinear)",
             f"P1 = 1 kN: fundamental within {FIGURE_SMALL_FUNDAMENTAL_MAX:.1%} of the "
             f"linearised, harmonics below {FIGURE_SMALL_HARMONIC_MAX:.0%}; P1 = 30 kN: the peak"
             f" lower and the 2nd harmonic more than {FIGURE_HARMONIC_GROWTH_MIN:g} times the "
             "1 kN one",
             "P0 = 50 kN, the figure's grid (10-1000 Hz, 46 frequencies) at 1 and 30 kN. At 1 "
             "kN the pads hardly leave their tangent: the "
             "fundamental is the linearised receptance up to the time domain's own error at 40 "
             "steps a period (0.34 % on Figure 5), and the harmonics are of order P1 times the "
             "law's curvature (0.4 %). The 2nd harmonic grows about as P1 (30 times from 1 to 30 "
             "kN in the weakly nonlinear limit); a factor above 10 fails on a law without its "
             "cubic term or a harmonic fit that leaks the fundamental. The numbers of the figure"
             " (docs/models.md) are this case's metrics. Tiny: 125 and 225 Hz.",
             run_figure_nonlinear),
    ))
