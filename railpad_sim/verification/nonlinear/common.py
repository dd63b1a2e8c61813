"""What the nonlinear-pad cases share: their tolerances (each argued in its case's ``why``), the
track and stepper they build, the load shapes, the error-against-dt figure."""
from __future__ import annotations

import math

import numpy as np

from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import nonlinear
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import PointLoad
from railpad_sim.solve.static import solve_static

from .. import nonlinear_reference as ref

# -- tolerances (each argued in its case's ``why``) --------------------------------------------

#: 1. the oscillator: error ratio per halving of dt, largest error at the coarsest step,
#: Richardson's error as a fraction of the finest one, the reference's own error
OSC_RATIO_RANGE = (3.6, 4.4)
OSC_ERROR_MAX = 0.01
OSC_RICHARDSON_FRACTION = 0.1
OSC_REFERENCE_RTOL = 1e-8
#: 2. the nonlinear track: error ratio per halving of dt, largest error at 40 steps a period
TRACK_RATIO_RANGE = (3.5, 4.5)
TRACK_ERROR_MAX = 0.01
#: 3. energy: undamped pulse work stored, drift while ringing, ringing kept; damped imbalance
#: and the least share of each dissipation
PULSE_WORK_RTOL = 3e-4
UNDAMPED_DRIFT_MAX = 1e-4
RINGING_MIN = 0.3
Z_HELD_RTOL = 1e-12
DAMPED_IMBALANCE_MAX = 1e-3
DASHPOT_SHARE_MIN = 0.3
RELAXATION_SHARE_MIN = 0.2
#: 4 and 7. settled to solve_static (relative to the largest displacement / preload); the bay
#: count's effect on the static state near the load
STATIC_RTOL = 1e-4
BAYS_RTOL = 1e-9
#: the pad force against the independent law at the pads' state: |F - F_ref| <= rtol F + atol
LAW_RTOL, LAW_ATOL_N = 1e-12, 1e-9
#: 5. lift-off: energy imbalance (elastic, damped), gain per episode (of the largest work),
#: pads off at once, the one-mass flight's gain (of its work)
LIFT_OFF_IMBALANCE_ELASTIC = 1e-4
LIFT_OFF_IMBALANCE_DAMPED = 1e-3
EPISODE_GAIN_MAX = 1e-4
LIFT_OFF_MIN_SEPARATED = 3
FLIGHT_GAIN_MAX = 0.01
#: 6. small amplitude: relaxation off, nonlinear against linearised; with the default tau, the
#: time-domain ratio against the frequency domain's; the effect's expected size; the paper's
#: receptances under the default tau; the lag it must show at 10 Hz; tau / 100 must move it
SMALL_AMPLITUDE_RTOL = 1e-4
SLS_MATCH = 3e-6
SLS_EFFECT_RANGE = (1e-5, 1e-3)
PAPER_AMPLITUDE_MAX = 1e-3
PAPER_PHASE_DEG_MAX = 0.1
PAPER_LAG_MIN_DEG = 1e-3
#: 7. the ramp's lag over (gamma - 1) tau
RAMP_LAG_RANGE = (0.5, 1.1)

PAPER_LOADS_N = (0.0, 25e3, 50e3, 75e3, 100e3)


def paper_law():
    return PadLaw()


def track(bays, law=None):
    return TrackModel(geometry=Geometry(bays=bays), pad=paper_law() if law is None else law)


def nonlinear_stepper(model, static_load_N, tau_s, dt_s, load):
    """A BatheStepper (the specification) on the nonlinear track, at rest in the static state
    of ``static_load_N`` with the pads relaxed there; ``load`` a scalar function of t (N) at the
    load dof (the whole load, static part included). Returns (stepper, nonlinear track, static
    state)."""
    s = solve_static(model, static_load_N)
    tr = nonlinear.build(model, s, tau_s)
    st = BatheStepper(tr.system(), dt_s, PointLoad(model.n_dofs, model.load_dof, load),
                      u0=s.u_m)
    return st, tr, s


def pulse(P0, P2, Tp):
    """P0 plus a sin^2 pulse of height P2 lasting Tp (s)."""
    return lambda t: P0 + (P2 * math.sin(math.pi * t / Tp) ** 2 if t < Tp else 0.0)


def windowed_harmonic(P0, P1, f0, t_on):
    """P0 + P1 sin(2 pi f0 t), the harmonic faded in by sin^2 over t_on (s)."""
    def load(t):
        w = math.sin(0.5 * math.pi * t / t_on) ** 2 if t < t_on else 1.0
        return P0 + P1 * w * math.sin(2 * math.pi * f0 * t)
    return load


def law_excess(law, pads, F):
    """max(|F - F_ref| - LAW_RTOL F_ref) (N) over the pads: F against the independent law."""
    mine = ref.total(law, pads.x, pads.xd, pads.z)
    return float(np.max(np.abs(F - mine) - LAW_RTOL * mine))


def error_vs_dt(fig, series, ylabel, title, extra=None):
    """Errors against dt on log axes, ``series`` {label: (dt, errors)}, with a slope-2 line
    through the first series' coarsest point; ``extra(ax)`` draws more."""
    ax = fig.subplots()
    for i, (label, (dts, e)) in enumerate(series.items()):
        ax.loglog(dts, e, "o-", color=f"C{i}", label=label)
    dts, e = next(iter(series.values()))
    dts = np.asarray(dts)
    ax.loglog(dts, e[0] * (dts / dts[0]) ** 2, "k--", label="slope 2")
    if extra:
        extra(ax)
    ax.set_xlabel("dt (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")


def within(x, bounds):
    return bounds[0] < x < bounds[1]


