"""Page: the travelling window against the long fixed track (issue 29)."""
from __future__ import annotations

import dataclasses

import numpy as np

from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import Dip, WheelFlat
from railpad_sim.model.track import Geometry
from railpad_sim.solve import vehicle_pass, window
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.track_config import TrackConfig

from ..case import Case, Outcome, Page, Table

#: the issue's tolerance: contact force within 1 % of the fixed run's largest, every pad's peak
#: force (of the pads the wheel passed over) within 1 % of the fixed run's
TOL_PCT = 1.0
TOLERANCE = (f"{TOL_PCT:g} % of the fixed run's largest contact force, and of each pad's "
             "peak force (the pads passed over)")
V = 100 / 3.6
START_M = 40.0
WHY = ("The fixed track is the reference: the same pads, wheel and integrator on the whole "
       "configured track, the wheel at least 50 bays from its simply supported ends, so that "
       "what the window changes is only the track beyond its own ends (absorbing, tuned to "
       "100 Hz, with sponge layers) and the shift. Both errors fall off with the window's "
       "length (the table of window lengths); 1 % is the issue's bound, an order above what "
       "30 bays reach, and a wrong shift (a missing pad state, a bay shifted by the wrong "
       "number of dofs, a kick at the back end) shows at once as kN in the contact force.")


def config(bays: int, support: Support = Support(), features=()) -> TrackConfig:
    return TrackConfig(geometry=Geometry(bays=bays), support=support,
                       pad_dynamics=PadDynamics(dynamic_model="nonlinear"),
                       features=parse_features(list(features)))


def pass_spec(distance_m: float, n_bays: int = window.REAL_TIME_BAYS, roughness=None,
              every: int = 10) -> vehicle_pass.PassSpec:
    wheels = WheelSet((0.0,), (100e3,), START_M, SpeedProfile.constant(V))
    extra = {} if roughness is None else {"roughness": roughness}
    return vehicle_pass.PassSpec(wheels, end_m=START_M + distance_m, output_every=every,
                                 window_bays=n_bays, **extra)


def compare(cfg: TrackConfig, spec: vehicle_pass.PassSpec):
    """(fixed result, window result, contact force deviation %, envelope deviation %): the
    largest contact-force difference over the fixed run's largest contact force, and the
    largest pad-peak difference relative to each pad's fixed peak over the pads the wheel
    passed over."""
    a = vehicle_pass.run(cfg, dataclasses.replace(spec, window_bays=0))
    b = vehicle_pass.run(cfg, spec)
    F = a.contact_force_N
    dF = 100 * float(np.max(np.abs(b.contact_force_N - F)) / np.max(np.abs(F)))
    x, end = a.pad_x_m, a.wheel_x_m[-1, 0]
    seen = (x >= spec.wheels.start_m - spec.wheels.offsets_m[-1]) & (x <= end)
    dP = 100 * float(np.max(np.abs(b.pad_peak_force_N[seen] - a.pad_peak_force_N[seen])
                            / a.pad_peak_force_N[seen]))
    return a, b, dF, dP


def _outcome(label: str, cfg: TrackConfig, spec: vehicle_pass.PassSpec) -> Outcome:
    a, b, dF, dP = compare(cfg, spec)

    def figure(fig):
        ax = fig.add_subplot(211)
        x = a.wheel_x_m[:, 0]
        ax.plot(x, a.contact_force_N[:, 0] / 1e3, label="fixed track")
        ax.plot(x, b.contact_force_N[:, 0] / 1e3, "--",
                label=f"window of {spec.window_bays} bays")
        ax.set_ylabel("contact force (kN)")
        ax.legend(loc="best")
        ax2 = fig.add_subplot(212)
        ax2.plot(x, (b.contact_force_N[:, 0] - a.contact_force_N[:, 0]), lw=0.8)
        ax2.set_xlabel("wheel position (m)")
        ax2.set_ylabel("window - fixed (N)")
    return Outcome(
        dF <= TOL_PCT and dP <= TOL_PCT,
        f"{label}: contact force within {dF:.3g} % of the fixed track's largest "
        f"({a.contact_force_N.max() / 1e3:.1f} kN), pad-force envelope within {dP:.3g} % "
        f"({spec.window_bays} bays against {cfg.geometry.bays})",
        Table(["quantity", "fixed track", "window"],
              [["peak contact force (kN)", f"{a.contact_force_N.max() / 1e3:.3f}",
                f"{b.contact_force_N.max() / 1e3:.3f}"],
               ["peak pad force (kN)", f"{np.nanmax(a.pad_peak_force_N) / 1e3:.3f}",
                f"{np.nanmax(b.pad_peak_force_N) / 1e3:.3f}"],
               ["losses of contact", str(int(a.losses_of_contact.sum())),
                str(int(b.losses_of_contact.sum()))],
               ["wall time (s)", f"{a.wall_s:.2f}", f"{b.wall_s:.2f}"]]),
        figure, {"contact_deviation_pct": dF, "envelope_deviation_pct": dP})


def run_smooth(size: str) -> Outcome:
    dist = 100.0 if size == "full" else 20.0
    return _outcome(f"smooth rail, {dist:g} m", config(300), pass_spec(dist))


def run_dip(size: str) -> Outcome:
    return _outcome("0.3 mm x 0.4 m dip", config(200),
                    pass_spec(25.0, roughness=Dip(0.3e-3, 0.4, START_M + 12.0), every=2))


def run_flat(size: str) -> Outcome:
    return _outcome("0.3 mm x 50 mm wheel flat", config(200),
                    pass_spec(25.0, roughness=WheelFlat(0.3e-3, 0.05, START_M + 11.05),
                              every=2))


HANGING = {"kind": "hanging_sleeper", "positions_m": [START_M + 14.0], "gap_m": 0.3e-3}


def run_hanging(size: str) -> Outcome:
    return _outcome("ballasted, a sleeper hanging 0.3 mm", config(
        200, Support(type="ballasted"), [HANGING]), pass_spec(25.0))


LENGTHS = (20, 30, 40)


def run_lengths(size: str) -> Outcome:
    rows, metrics = [], {}
    cfg = config(200)
    roughness = WheelFlat(0.3e-3, 0.05, START_M + 5.05)
    for n in LENGTHS:
        _, _, dF, dP = compare(cfg, pass_spec(10.0, n, roughness, every=2))
        rows.append([str(n), f"{dF:.3g}", f"{dP:.3g}"])
        metrics[f"contact_deviation_{n}_bays_pct"] = dF
    devs = [metrics[f"contact_deviation_{n}_bays_pct"] for n in LENGTHS]
    preset = metrics[f"contact_deviation_{window.REAL_TIME_BAYS}_bays_pct"]
    return Outcome(preset <= TOL_PCT and all(b < a for a, b in zip(devs, devs[1:])),
                   "contact force deviation " + ", ".join(
                       f"{n} bays {metrics[f'contact_deviation_{n}_bays_pct']:.3g} %"
                       for n in LENGTHS) + " (0.3 mm wheel flat, 10 m)",
                   Table(["window (bays)", "contact force (%)", "envelope (%)"], rows),
                   None, metrics)


PAGE = Page(
    id="travelling_window",
    title="A track window that travels with the vehicle",
    intro=("A pass simulated on a window of N bays with absorbing ends and sponge layers that "
           "shifts by one bay whenever the wheel has advanced one (railpad-sim pass "
           "--window-bays N, --real-time for N = 30), against the same pass on the whole "
           "configured track: 100 kN Hertz wheel, 600 kg, nonlinear pads, 100 km/h, "
           "dt 25 us."),
    cases=(
        Case("smooth", "smooth rail, 100 m (tiny: 20 m) on a 180 m track",
             "the same pass on the whole fixed track", TOLERANCE, WHY, run_smooth),
        Case("dip", "a 0.3 mm x 0.4 m rail dip, 25 m on a 120 m track",
             "the same pass on the whole fixed track", TOLERANCE, WHY, run_dip),
        Case("wheel_flat", "a 0.3 mm x 50 mm wheel flat (an impact every revolution)",
             "the same pass on the whole fixed track", TOLERANCE, WHY, run_flat),
        Case("hanging_sleeper", "ballasted track, a sleeper hanging 0.3 mm above its ballast "
             "(the window rebuilt at every shift while it is inside)",
             "the same pass on the whole fixed track", TOLERANCE, WHY, run_hanging),
        Case("window_length", "window lengths 20, 30, 40 bays over a wheel flat",
             "the same pass on the whole fixed track", f"{TOL_PCT:g} % of the largest contact "
             f"force at the preset's {window.REAL_TIME_BAYS} bays, and falling with the "
             "length",
             WHY, run_lengths),
    ))
