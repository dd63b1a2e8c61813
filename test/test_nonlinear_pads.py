"""Nonlinear railpads in the time domain: the checks issue 12 demands ("Checks that must exist").

Every reference here is independent of :class:`railpad_sim.model.pad_dynamics.NonlinearPads`: the
pad law, its free energy and its dissipation are restated in
``railpad_sim/verification/nonlinear_reference.py`` from the docstrings alone; solve_ivp,
solve_static, the linearised model and the frequency-domain solve are the other references.
Each tolerance is argued where it is asserted.

The computations are the verification report's page ``nonlinear_pads``
(:mod:`railpad_sim.verification.pages.nonlinear_pads`): its functions return the measured
numbers, the tolerances are its module constants (defined once), and these tests call the
functions at the full size's arguments and assert on what they return.

Costs: the pure-Python stepper takes 0.5-1 ms a step here (mostly per-call overhead, so a
small track costs little less than a large one); the file takes ~20 s of CPU, 60-85 s wall
on a 2-core machine under a load average of 7-8. Tests that need the specification step with
BatheStepper itself; the TrackSimulation tests (4, 6) run whatever make_stepper picks (the
compiled band stepper when numba is there), and their checks hold for either.
"""

import pytest

from railpad_sim.verification.nonlinear import common as nl_common
from railpad_sim.verification.nonlinear import convergence as nl_convergence
from railpad_sim.verification.nonlinear import energy as nl_energy
from railpad_sim.verification.nonlinear import lift_off as nl_lift_off
from railpad_sim.verification.nonlinear import limits as nl_limits

# -- 1. one pad, one mass, against solve_ivp --------------------------------------------------

@pytest.mark.parametrize("case", sorted(nl_convergence.oscillator_cases()))
def test_one_pad_one_mass_against_solve_ivp(case):
    """M x'' + C x' + K x + F_pad - P_clip = f(t) with the pad's own damping (c0, c(F_e)) and a
    relaxation time of 4 ms (comparable to the 10 ms period, so z moves a lot), against Radau
    at rtol 1e-10 on the independent law. The integrator is second order: the error must fall
    by 4 per halving of dt (ratio 3.6-4.4 allows the O(dt^3) term at 50-200 steps a period;
    measured 3.98-4.00), and Richardson's (4 u_{dt/4} - u_{dt/2}) / 3 must be far closer to the
    reference than u_{dt/4} (below a tenth of its error; measured 0.7-1.2 %): then the whole
    difference is the integrator's O(dt^2) error, no model mismatch. A different force law
    (wrong gamma, damping taken at the total force, z advanced by another rule) leaves an O(1)
    floor there: ratios -> 1."""
    r = nl_convergence.oscillator_against_solve_ivp(case)
    # the reference's own error, against an explicit 8th-order method at rtol 1e-12: it must be
    # negligible (< 1e-8 of the motion) beside the finest Bathe error (~6e-5)
    assert r.reference_error < nl_common.OSC_REFERENCE_RTOL
    assert r.separations == 0
    lo, hi = nl_common.OSC_RATIO_RANGE
    assert all(lo < q < hi for q in r.ratios), (r.errors, r.ratios)
    # 200 steps: ~1e-3 (step), 3e-3 (harmonic)
    assert r.errors[0] < nl_common.OSC_ERROR_MAX, r.errors
    assert r.richardson < nl_common.OSC_RICHARDSON_FRACTION * r.errors[2], (r.richardson, r.errors)


# -- 2. second-order convergence of the nonlinear track ---------------------------------------

def test_nonlinear_track_converges_at_second_order():
    """20 bays, 50 kN static + 20 kN at 250 Hz from the static state, tau = 2 ms (relaxation
    active within the 10 ms run; F_e of 18-51 kN: well nonlinear, damping crossing its p_c
    kink on the far pads), runs at dt = 1e-4 (40 steps a period), dt/2, dt/4, dt/8. Reference:
    Richardson from dt/4 and dt/8, ``(4 u_{dt/8} - u_{dt/4}) / 3``, whose own error is of
    higher order, so the error ratios dt : dt/2 and dt/2 : dt/4 are those of the scheme (4 for
    second order; 3.5-4.5 admits the max-norm's sampling of an oscillating error and the next
    order, as in test_stepper). Compared: the load-point displacement history and the middle
    pad's force history (its dashpot part carries the velocity).

    The harmonic is faded in over 2 ms: a harmonic switched on at t = 0 has a jump in dP/dt
    that excites the mesh's unresolved modes (up to ~16 kHz), whose velocity the pad dashpots
    feed into the pad forces; their error then falls like dt^1.4 (ratios 2.5-3.2) until dt
    resolves them, while the displacement still converges at second order."""
    r = nl_convergence.track_convergence()
    assert r.separations == 0
    lo, hi = nl_common.TRACK_RATIO_RANGE
    for q, e in r.errors.items():
        assert all(lo < x < hi for x in r.ratios[q]), (q, e, r.ratios[q])
        assert e[0] < nl_common.TRACK_ERROR_MAX, e       # ~3e-3 at 40 steps a period


# -- 3. energy --------------------------------------------------------------------------------

def test_energy_is_conserved_with_elastic_undamped_pads():
    """No dissipation anywhere (c0 = 0, tau = inf, no rail damping), 20 bays: the track, at rest
    in the static state of P0 = 50 kN (pads relaxed there, z fixed from then on), gets a
    sin^2 pulse of +30 kN lasting Tp = 5 ms and then rings freely for 10^4 steps of 10 us.

    Energy: H = 1/2 v'Mv + 1/2 u'K_B u + sum psi(x, z) - P0 u_load, psi from the independent
    law (its x-derivative is the pad's local force when z is fixed). After the pulse H - H(0)
    must stay equal to the pulse's work, W = int (P - P0) du (trapezoidal, O(dt^2) ~ 3e-5).

    Why Bathe's numerical dissipation is below 1e-4 here: for gamma = 0.5 its spectral radius
    is 1 - (w dt)^4 / 288 (measured on one dof, see nl_energy.bathe_decay), an energy loss of
    N (w dt)^4 / 144 over N steps: 1e-4 over 10^4 steps for w dt = 0.035, i.e. 550 Hz at
    dt = 10 us. The pulse's force spectrum (main lobe to 2 / Tp = 400 Hz, side lobes falling as
    f^-3) puts the ringing energy just above the cut-on (~220-300 Hz): measured drift ~8e-6.
    A first-order or wrong-weighted second sub-step, a force that is not the gradient of psi
    (e.g. a wrong gamma on p(z)), or dt = 20 us (16x the loss) all break it."""
    r = nl_energy.undamped_energy()
    assert abs(r.stored_error) < nl_common.PULSE_WORK_RTOL    # the pulse's work, stored (~3e-5)
    assert r.z_change <= nl_common.Z_HELD_RTOL
    assert r.separations == 0
    # the energy is there to be lost: the track rings to the end (kinetic energy ~ W at times)
    assert r.ringing > nl_common.RINGING_MIN
    assert r.drift < nl_common.UNDAMPED_DRIFT_MAX, r.drift


def test_bathe_numerical_dissipation_is_fourth_order():
    # the estimate the energy test argues with: 1 - rho = (w dt)^4 / 288 for small w dt
    for w_dt in (0.02, 0.05, 0.1):
        assert nl_energy.bathe_decay(w_dt) == pytest.approx(w_dt ** 4 / 288, rel=0.01)


def test_energy_balance_with_damped_relaxing_pads():
    """The paper's damping (c0 = 14.66 kN s/m, c(F_e)) and tau = 5 ms, 20 bays, the same pulse
    from the static state of 50 kN, 3000 steps of 20 us (60 ms): the input work must equal the
    stored energy plus the two dissipations of pad_dynamics' docstring, each integrated along
    the run (trapezoidal): dashpots sum c(F_e) x'^2, relaxation sum (gamma - 1) p'(z) (x - z)^2
    / tau, both from the independent law at the stepper's state (x, x', z). Tolerance 1e-3 of
    the input at every step: the quadratures are O((w dt)^2 / 12) ~ 1e-4, the scheme's own
    loss ~1e-5 (measured imbalance ~1e-4). Both dissipations carry a third or more of the
    input here, so leaving either out, or a z that relaxes by another rule than the one psi
    is the free energy of, fails by far."""
    r = nl_energy.damped_balance()
    assert r.separations == 0
    assert r.dashpot_share > nl_common.DASHPOT_SHARE_MIN             # both matter
    assert r.relaxation_share > nl_common.RELAXATION_SHARE_MIN
    assert r.imbalance < nl_common.DAMPED_IMBALANCE_MAX, r.imbalance


# -- 4. the 0 -> 100 kN step in TrackSimulation ------------------------------------------------

def test_static_load_step_in_track_simulation_settles_to_solve_static():
    """The issue's case: TrackSimulation with nonlinear pads at rest at 0 kN, then a command of
    100 kN (restart_from_rest false: the load steps, the track follows). 60 bays: the static
    deflection under 100 kN has died out (exp(-beta x), 1 / beta ~ 1 m) long before the ends
    at 18 m, so the static state near the load is that of the default 200 bays (checked below
    to 1e-9), and the check, the dynamic state against solve_static *of the same model*,
    does not depend on the bay count. tau = 2 ms: the static limit is the fixed point z = x
    whatever tau, but settling to 1e-4 takes ~9 creep times (at most gamma tau = 6.8 ms)
    plus the ringing's decay; 100 ms is ~15 creep times (bound e^-15 ~ 3e-7). With the default
    20 s it would take ~10 minutes of simulated time.

    All along: no pad force below zero, a zero force exactly where (and only where) a pad is
    separated, and the force agrees with the independent law at the pads' state."""
    r = nl_energy.static_step()
    assert r.min_force_N >= 0.0
    assert r.separated_force_max_N == 0.0 and r.contact_force_min_N > 0.0
    assert r.law_excess_N <= nl_common.LAW_ATOL_N
    assert r.u_error < nl_common.STATIC_RTOL
    assert r.force_error < nl_common.STATIC_RTOL
    assert r.t_end_s == pytest.approx(0.1)
    # the bay count: the load point and the pads within 6 m of it as at 200 bays
    assert r.bays_u_error <= nl_common.BAYS_RTOL
    assert r.bays_preload_error <= nl_common.BAYS_RTOL


# -- 5. lift-off ------------------------------------------------------------------------------

@pytest.mark.parametrize("case", sorted(nl_lift_off.lift_off_cases()))
def test_lift_off_and_re_contact(case):
    """While a pad is separated (NonlinearPads.contact False) its force is exactly 0, and > 0
    in contact; the force and the contact flag agree with the independent law at the pads'
    state; every contact -> separated transition is counted; every episode ends in re-contact.

    Energy through lift-off: the pad's potential is psi_c (psi with the lift-off kink, see
    nonlinear_reference): the force max(F_e, 0) - P_clip is its gradient, so the elastic case
    is a conservative system whose energy E = 1/2 v'Mv + 1/2 u'K_B u + sum psi_c must equal the
    input work all through the bounces; with damping, E + D = W with D the integrated
    dissipation relative to psi_c (never negative). Tolerance 1e-4 of the input: the
    trapezoidal work and dissipation are O(dt^2) (~2e-5 measured), the contact kink costs a
    first-order local error at the switching steps only. A spurious gain at re-contact (a
    force impulse, a z or x reset, energy from the clip) would show as E + D above W; the
    issue's own criterion, E after re-contact <= E before lift-off + the work in between, is
    asserted per episode (E = KE + strain + sum psi, all pads in contact at both ends)."""
    r = nl_lift_off.lift_off(case)
    assert r.separated_force_max_N == 0.0 and r.contact_force_min_N > 0.0
    assert r.law_excess_N <= nl_common.LAW_ATOL_N
    assert r.contact_mismatches == 0
    assert r.min_dissipation >= -1e-9                        # passive
    assert r.separations == r.transitions > 0
    assert r.most_separated >= nl_common.LIFT_OFF_MIN_SEPARATED      # several pads off at once
    # With relaxation, z is held while a pad is separated, so its rate (and the relaxation's
    # dissipation) jumps at every lift-off and re-contact: a local error at each switching
    # step that shrinks with dt (measured 3.4e-4 at dt = 20 us, 1.0e-4 at 10 us), hence the
    # issue's damped bound 1e-3 there; the elastic case has no such jump (1e-4). A gain is
    # excluded per episode below.
    assert r.imbalance < nl_lift_off.lift_off_imbalance_max(case), r.imbalance
    assert r.episodes >= 2, r.episodes                       # re-contact, twice
    assert r.worst_gain <= nl_common.EPISODE_GAIN_MAX, r.worst_gain


def test_long_lift_off_does_not_create_energy():
    """One 30 kg mass on one elastic pad (c0 = 0) with tau = 1 ms, pulled up by a 40 kN sin^2
    pulse of 4 ms: the mass flies ~3 mm above the pad for ~4.7 ms (~5 tau). The issue's
    criterion: the energy after re-contact (1/2 m v^2 + psi(x, z)) may not exceed the energy
    before lift-off plus the work put in. Measured: a gain of 2369 J on 64 J of work in all
    (the z-rate term of the separated pad's free energy, (gamma - 1) p'(z) (x* - z) (x - z) /
    tau, turns negative once z < x*). With the default tau = 20 s (or tau = 50 ms) z moves by
    under 0.3 mm in such a flight and nothing is gained; the tolerance (1 % of the work) is far
    above the integrator's error at dt = 10 us (the kinked potential balances to 5e-2 J).
    Fixed by holding z while the pad is separated (pad_dynamics)."""
    r = nl_lift_off.long_flight()
    assert r.re_contacted and r.separations == 1
    assert r.gain_J <= nl_common.FLIGHT_GAIN_MAX * r.work_J, (r.gain_J, r.work_J)


# -- 6. small-amplitude limit -----------------------------------------------------------------

def test_small_amplitude_limit_equals_the_linearised_response():
    """P0 = 50 kN, P1 = 1 N at 200 Hz, 40 bays, dt = 25 us, 2000 steps (10 periods), both from
    the same static state at the same step: TrackSimulation 'linearised' against 'nonlinear'.

    Relaxation off (tau = 1e12 s): the nonlinear dynamic displacement (total minus static)
    equals the linearised one to 1e-4 of its amplitude (measured ~5e-6: the law's curvature at
    1 N and the Newton tolerance, 1e-6 N on 1 N). A pad force not reducing to gamma k_t dx +
    c dx' about the preload (a gamma off, damping at another preload) moves it by percents.

    Relaxation on (the default tau = 20 s): the harmonic fits over the last two periods give
    H_nl / H_lin (time) = H_sls / H_lin (frequency domain, the SLS pads) to 3e-6, against a
    relaxation effect of ~5e-5 at 200 Hz (3.4e-5 in amplitude, -1.8e-3 deg): the start-up
    transient and the scheme's dispersion are common to both runs and cancel in the ratio,
    leaving the Newton tolerance (~1e-6) and the relaxation's effect on the transient (~1e-9).
    Directly, H_nl matches the SLS receptance as closely as the linearised time response
    matches its own frequency-domain receptance (the settling and dispersion accuracy at this
    step, ~3e-5 and 0.005 deg), plus the same 3e-6."""
    r = nl_limits.small_amplitude()
    assert r.separations == 0
    assert r.amplitude_m > 1e-9                               # ~9e-9 m for 1 N
    assert r.off_deviation < nl_common.SMALL_AMPLITUDE_RTOL
    assert r.off_ratio_error < nl_common.SMALL_AMPLITUDE_RTOL
    lo, hi = nl_common.SLS_EFFECT_RANGE
    assert lo < abs(r.effect) < hi                            # ~3e-5 amplitude, -2e-3 deg
    assert abs(r.measured - r.effect) < nl_common.SLS_MATCH, (r.measured, r.effect)
    assert r.sls_error < r.own_accuracy + nl_common.SLS_MATCH


def test_default_relaxation_moves_the_paper_receptance_by_under_0p1_percent():
    """The paper's model (200 bays) at its five static loads, 10-1000 Hz: the SLS relaxation of
    the default tau = 20 s changes the linearised load-point receptance by under 0.1 % in
    amplitude and 0.1 deg in phase (its effect is (gamma - 1) / (gamma w tau) of the pad
    stiffness, ~6e-4 at 10 Hz, partly carried by the rail: measured <= 0.03 deg there). The
    check can fail: a 100 times shorter tau breaks it, and the effect is there (a lag)."""
    r = nl_limits.relaxation_effect()
    assert r.least_lag_deg > nl_common.PAPER_LAG_MIN_DEG            # relaxation adds loss: a lag
    assert r.short_tau_phase_deg > nl_common.PAPER_PHASE_DEG_MAX
    assert r.worst_amplitude < nl_common.PAPER_AMPLITUDE_MAX, r.worst_amplitude
    assert r.worst_phase_deg < nl_common.PAPER_PHASE_DEG_MAX, r.worst_phase_deg


# -- 7. static limit --------------------------------------------------------------------------

def test_slow_ramp_settles_to_solve_static():
    """0 -> 100 kN ramped over 100 ms = 100 tau (tau = 1 ms), then held 40 ms, 40 bays, dt =
    0.2 ms (the ramp's content is far below the track's ~220 Hz cut-on: quasi-static). During
    the ramp the track lags behind solve_static of the present load by about a creep lag: a
    linear SLS pad under a ramp lags (gamma - 1) tau, the rail in parallel shortens it, the
    dashpots lengthen it, the pads' stiffening with load shortens it (measured 0.98, 0.94,
    0.78, 0.58 of (gamma - 1) tau at 25-100 %; asserted 0.5-1.1: pads that do not relax give
    6-21, pads relaxing at once 0.13-0.25 (the dashpots alone), tau / 2 0.35-0.61). 40 tau after the
    ramp (~13 creep times) it has settled to solve_static to 1e-4 in every displacement and
    pad force (measured ~3e-7)."""
    r = nl_limits.slow_ramp()
    lo, hi = nl_common.RAMP_LAG_RANGE
    assert all(lo < q < hi for q in r.lag_ratios), r.lag_ratios
    assert r.u_error < nl_common.STATIC_RTOL
    assert r.force_error < nl_common.STATIC_RTOL
    assert r.separations == 0
