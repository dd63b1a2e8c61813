"""Page: rail joints (feature ``rail_joint``): reduced bending stiffness, a hinge, a dipped
joint's P2 force."""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.signal import butter, filtfilt

from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.moving import RailPoints, SpeedProfile, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig

from ..case import Case, Outcome, Page, Table

#: linear pads (a1 only) of the static cases
LAW = PadLaw(a1_kN_per_mm=20.0, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0, a7_kN_per_mm7=0.0)
LOAD_N = 80e3
BAYS = 40
#: the static joints: (feature keys, hinge?) at the loaded pad (12 m) and a bay beside it
JOINTS = (({"length_m": 1.2, "bending_stiffness_factor": 0.2}, False),
          ({"hinge": True}, True),
          ({"length_m": 0.6, "bending_stiffness_factor": 0.5, "hinge": True}, True))
JOINTS_AT_M = (12.0, 12.6)
DENSE_RTOL = 1e-9
DENSE_WHY = ("The same discrete model (Hermite elements with EI per element, one spring per "
             "pad) assembled independently here: the hinge as a node with two rotation dofs, "
             "one per side, instead of the track's static condensation of the left element's "
             "end rotation. They agree to rounding: a dense LU of a matrix of condition ~1e7 "
             "times 1e-16, plus the Newton stop (1e-6 N on 80 kN): 1e-9.")
#: Hetenyi's hinge: pads HINGE_D_M apart (the 0.6 m track's foundation modulus)
HINGE_D_M, HINGE_BAYS = 0.025, 1200
HETENYI_RTOL = 1e-3
HETENYI_WHY = ("Hetenyi (Beams on Elastic Foundation, 1946): a load P on a hinge of an "
               "infinite beam on a Winkler foundation k (N/m^2); each half is a semi-infinite "
               "beam loaded by P/2 at its free end, w(x) = (P beta / k) exp(-beta x) "
               "cos(beta x), beta = (k / 4 EI)^(1/4) = 1.07 /m, twice the continuous beam's "
               "deflection under the load. The model lumps the foundation into pads 25 mm "
               "apart: an error O((beta d)^2) = 7e-4 (about 0.33 (beta d)^2 measured at "
               "beta d = 0.1); the 15 m of track each side truncate by exp(-beta 15) = 1e-7.")


def joint_model(features, bays=BAYS, pad=LAW, **geometry) -> TrackModel:
    return TrackModel(geometry=Geometry(bays=bays, **geometry), pad=pad,
                      features=parse_features(features))


def dense_rail(model: TrackModel, load_N: float, ei, hinge_node=None) -> np.ndarray:
    """Rail displacement (m) per node of a slab track with linear pads (a1), bending stiffness
    ``ei[e]`` per element and a hinge at ``hinge_node`` (its left element's end rotation an
    extra dof), assembled densely here; the load at the load node, the end displacements
    fixed."""
    g = model.geometry
    L, q, nn = g.element_length_m, g.elements_per_bay, model.n_nodes
    n = 2 * nn + (1 if hinge_node is not None else 0)
    K = np.zeros((n, n))
    for e in range(nn - 1):
        k = ei[e] / L ** 3 * np.array([[12, 6 * L, -12, 6 * L],
                                       [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                       [-12, -6 * L, 12, -6 * L],
                                       [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        if e + 1 == hinge_node:
            dofs[3] = n - 1
        K[np.ix_(dofs, dofs)] += k
    kpad = np.broadcast_to(np.asarray(model.pad_laws.a1_kN_per_mm) * 1e6, (model.n_pads,))
    for i in range(model.n_pads):
        K[2 * q * i, 2 * q * i] += kpad[i]
    f = np.zeros(n)
    f[2 * model.load_node] = load_N
    keep = np.setdiff1d(np.arange(n), [0, 2 * (nn - 1)])
    u = np.zeros(n)
    u[keep] = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    return u[0:2 * nn:2]


@functools.cache
def dense_rows() -> tuple:
    rows = []
    for keys, hinge in JOINTS:
        for at in JOINTS_AT_M:
            m = joint_model([{"kind": "rail_joint", "position_m": at, **keys}])
            w = m.node_displacements_m(solve_static(m, LOAD_N).u_m)
            ei = [r.bending_stiffness_N_m2 for r in m.layout.rails]
            node = int(round(at / m.geometry.element_length_m)) if hinge else None
            ref = dense_rail(m, LOAD_N, ei, node)
            rows.append((keys, at, float(np.max(np.abs(w - ref)) / np.max(np.abs(ref))),
                         float(w[m.load_node]), float(ref[m.load_node])))
    return tuple(rows)


def run_dense(size: str) -> Outcome:
    rows = dense_rows()
    worst = max(r[2] for r in rows)
    table = Table(["joint", "at (m)", "load point: track / dense (mm)", "largest difference"],
                  [[", ".join(f"{k} {v}" for k, v in keys.items()), f"{at:g}",
                    f"{w * 1e3:.6f} / {ref * 1e3:.6f}", f"{e:.1e}"]
                   for keys, at, e, w, ref in rows])
    return Outcome(worst <= DENSE_RTOL, f"largest relative difference {worst:.1e} over "
                   f"{len(rows)} joints and positions, allowed {DENSE_RTOL:g}", table,
                   metrics={"max_relative_difference": worst})


@functools.cache
def hetenyi() -> dict:
    """The hinge on dense pads against Hetenyi's closed form: model, w, reference."""
    d, bays = HINGE_D_M, HINGE_BAYS
    soft = dataclasses.replace(LAW, a1_kN_per_mm=LAW.a1_kN_per_mm * d / 0.6)
    m = joint_model([{"kind": "rail_joint", "position_m": bays * d / 2, "hinge": True}],
                    bays=bays, pad=soft, pad_spacing_m=d, elements_per_bay=1)
    w = m.node_displacements_m(solve_static(m, LOAD_N).u_m)
    k = soft.a1_kN_per_mm * 1e6 / d
    beta = (k / (4 * m.rail.bending_stiffness_N_m2)) ** 0.25
    x = m.node_x_m - m.load_x_m
    ref = LOAD_N * beta / k * np.exp(-beta * np.abs(x)) * np.cos(beta * np.abs(x))
    u = joint_model([], bays=bays, pad=soft, pad_spacing_m=d, elements_per_bay=1)
    wu = u.node_displacements_m(solve_static(u, LOAD_N).u_m)
    return dict(model=m, x=x, w=w, ref=ref, uniform=wu, beta=beta,
                error=float(np.max(np.abs(w - ref)) / ref[m.load_node]),
                ratio=float(w[m.load_node] / wu[u.load_node]))


def run_hetenyi(size: str) -> Outcome:
    h = hetenyi()
    x, w, ref = h["x"], h["w"], h["ref"]

    def figure(fig):
        ax = fig.subplots()
        near = np.abs(x) < 4
        ax.plot(x[near], w[near] * 1e3, label="track with a hinge")
        ax.plot(x[near], ref[near] * 1e3, "--", label="Hetenyi, hinge on a Winkler beam")
        ax.plot(x[near], h["uniform"][near] * 1e3, ":", label="continuous rail")
        ax.set_xlabel("x from the hinge (m)")
        ax.set_ylabel("rail displacement (mm)")
        ax.invert_yaxis()
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return Outcome(h["error"] <= HETENYI_RTOL,
                   f"largest difference {h['error']:.1e} of the load point's deflection "
                   f"(beta d = {h['beta'] * HINGE_D_M:.3f}), allowed {HETENYI_RTOL:g}; the "
                   f"hinge deflects {h['ratio']:.4f} x the continuous rail (closed form 2)",
                   figure=figure, metrics={"max_relative_difference": h["error"],
                                           "hinge_over_continuous": h["ratio"]})


# -- the dipped joint's P2 force --------------------------------------------------------------
#: ballasted track, linear stiff pads (a1 only), joint at a node in mid-bay
P2_PAD = PadLaw(a1_kN_per_mm=200.0, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0, a7_kN_per_mm7=0.0)
P2_JOINT_M, P2_ALPHA_RAD, P2_HALF_LENGTH_M = 12.3, 0.005, 2.4
P2_LOAD_N, P2_WHEEL_KG = 100e3, 600.0
P2_SPEEDS_M_S = {"tiny": (10.0, 40.0), "full": (10.0, 20.0, 30.0, 40.0, 50.0)}
#: the equivalent track (Jenkins' K_T, M_T, C_T) fitted to the point dynamic stiffness here
FIT_HZ = (5.0, 120.0)
P2_RTOL = 0.15
P2_WHY = ("Jenkins et al. (1974, British Rail) derived P2 = P0 + 2 alpha v sqrt(Mu / (Mu + "
          "Mt)) [1 - Ct pi / (4 sqrt(Kt (Mu + Mt)))] sqrt(Kt Mu) from a lumped model: the "
          "unsprung mass Mu and an effective track mass Mt on the track's stiffness Kt and "
          "damping Ct, the contact rigid for P2, hit by a change 2 alpha v of vertical "
          "velocity. Here Kt, Mt, Ct are not BR's (150 MN/m, 245 kg, 55.8 kN s/m) but this "
          "track's: fitted to its point dynamic stiffness at the joint over 5-120 Hz, Re = Kt "
          "- w^2 Mt, Im = w Ct. The model has what the formula leaves out (a distributed "
          "rail, sleepers, a Hertz contact, the dip's two outer kinks 2.4 m away), and the "
          "formula's peak is its own approximation of the damped lumped response; nor is "
          "the track a single mass: the fit misses its dynamic stiffness by up to 25 % at the "
          "band's ends (its damping is not viscous), and the band moves the agreement by a "
          "few per cent (5-80 Hz: within 5.2 %); the "
          "formula is quoted as accurate to about 15 %, the tolerance on the dynamic "
          "increment P2 - P0. P2 is the peak after the joint of the contact force filtered "
          "at 3 f2 (4th-order Butterworth, zero phase: 1.5e-4 loss at f2), which removes P1. "
          "Trend: the increment is proportional to v (the formula's), its ratio to v within "
          "5 % over the speeds.")
TREND_RTOL = 0.05


def p2_config():
    feat = parse_features([{"kind": "rail_joint", "position_m": P2_JOINT_M,
                            "dip_angle_rad": P2_ALPHA_RAD,
                            "dip_half_length_m": P2_HALF_LENGTH_M}])
    return TrackConfig(geometry=Geometry(bays=BAYS, elements_per_bay=4),
                       support=Support(type="ballasted"), pad=P2_PAD,
                       pad_dynamics=PadDynamics(dynamic_model="nonlinear"), features=feat)


@functools.cache
def equivalent_track() -> tuple[float, float, float, float]:
    """(Kt N/m, Mt kg, Ct N s/m, largest relative misfit) of the track at the joint under
    the static wheel load, fitted over :data:`FIT_HZ`."""
    m = p2_config().model()
    st = solve_static(m, P2_LOAD_N,
                      load_vector=RailPoints(m).load_vector([P2_JOINT_M], [P2_LOAD_N]))
    dof = int(m.node_displacement_dofs[int(round(P2_JOINT_M / m.geometry.element_length_m))])
    f = np.linspace(*FIT_HZ, 47)
    D = 1 / fe_receptance(linearise(m, st).system, dof, f)
    w = 2 * np.pi * f
    K, M = np.linalg.lstsq(np.stack([np.ones_like(w), -w * w], 1), D.real, rcond=None)[0]
    C = float(np.mean(D.imag / w))
    misfit = float(np.max(np.abs(K - w * w * M + 1j * w * C - D) / np.abs(D)))
    return float(K), float(M), C, misfit


def jenkins_p2_N(v_m_s: float, alpha2_rad: float, P0_N: float, Mu: float, Mt: float,
                 Kt: float, Ct: float) -> float:
    """Jenkins' P2 (N) for a dipped joint of total angle ``alpha2_rad`` crossed at ``v``."""
    return P0_N + alpha2_rad * v_m_s * np.sqrt(Mu / (Mu + Mt)) * (
        1 - Ct * np.pi / (4 * np.sqrt(Kt * (Mu + Mt)))) * np.sqrt(Kt * Mu)


@functools.cache
def p2_pass(v_m_s: float) -> dict:
    """The pass at ``v``: x, contact force, filtered force, P1, P2 (N) and where."""
    Kt, Mt, _, _ = equivalent_track()
    start = P2_JOINT_M - P2_HALF_LENGTH_M - 0.9
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (P2_LOAD_N,), start,
                                          SpeedProfile.constant(v_m_s)),
                                 wheel_mass_kg=P2_WHEEL_KG, end_m=P2_JOINT_M + 1.0)
    r = vehicle_pass.run(p2_config(), spec)
    x, F = r.wheel_x_m[:, 0], r.contact_force_N[:, 0]
    f2 = np.sqrt(Kt / (P2_WHEEL_KG + Mt)) / (2 * np.pi)
    b, a = butter(4, 3 * f2 * 2 * spec.dt_s)
    Fl = filtfilt(b, a, F)
    after = x > P2_JOINT_M
    i2, i1 = np.argmax(np.where(after, Fl, -np.inf)), np.argmax(np.where(after, F, -np.inf))
    return dict(x=x, F=F, filtered=Fl, P2=float(Fl[i2]), P1=float(F[i1]),
                x2=float(x[i2] - P2_JOINT_M), x1=float(x[i1] - P2_JOINT_M), f2=float(f2),
                losses=int(r.losses_of_contact.sum()))


def p2_rows(size: str) -> list[dict]:
    Kt, Mt, Ct, _ = equivalent_track()
    rows = []
    for v in P2_SPEEDS_M_S[size]:
        p = p2_pass(v)
        ref = jenkins_p2_N(v, 2 * P2_ALPHA_RAD, P2_LOAD_N, P2_WHEEL_KG, Mt, Kt, Ct)
        rows.append(dict(v=v, **p, jenkins=float(ref),
                         error=float((p["P2"] - ref) / (ref - P2_LOAD_N))))
    return rows


def run_p2(size: str) -> Outcome:
    Kt, Mt, Ct, misfit = equivalent_track()
    rows = p2_rows(size)
    worst = max(abs(r["error"]) for r in rows)
    per_v = np.array([(r["P2"] - P2_LOAD_N) / r["v"] for r in rows])
    trend = float(np.ptp(per_v) / np.mean(per_v))
    p1_above = all(r["P1"] > r["P2"] and r["x1"] < r["x2"] for r in rows if r["v"] >= 30)
    table = Table(["v (m/s)", "P2 model (kN)", "P2 Jenkins (kN)", "increment error",
                   "P1 (kN) at (mm after the joint)", "P2 at (mm)"],
                  [[f"{r['v']:g}", f"{r['P2'] / 1e3:.2f}", f"{r['jenkins'] / 1e3:.2f}",
                    f"{r['error'] * 100:+.1f} %", f"{r['P1'] / 1e3:.1f} ({r['x1'] * 1e3:.0f})",
                    f"{r['x2'] * 1e3:.0f}"] for r in rows])

    def figure(fig):
        ax = fig.subplots()
        for r in rows:
            near = np.abs(r["x"] - P2_JOINT_M) < 0.4
            line, = ax.plot(r["x"][near] - P2_JOINT_M, r["F"][near] / 1e3, lw=0.7,
                            label=f"{r['v']:g} m/s")
            ax.plot(r["x"][near] - P2_JOINT_M, r["filtered"][near] / 1e3, "--",
                    color=line.get_color(), lw=1)
            ax.axhline(r["jenkins"] / 1e3, color=line.get_color(), ls=":", lw=0.8)
        ax.set_xlabel("wheel position from the joint (m)")
        ax.set_ylabel("contact force (kN); dashed: below 3 f2; dotted: Jenkins' P2")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    ok = worst <= P2_RTOL and trend <= TREND_RTOL and p1_above and all(
        r["losses"] == 0 for r in rows)
    return Outcome(ok, f"P2's dynamic increment within {worst * 100:.1f} % of Jenkins' "
                   f"(allowed {P2_RTOL * 100:g} %) with the track's Kt = {Kt / 1e6:.0f} MN/m, "
                   f"Mt = {Mt:.0f} kg, Ct = {Ct / 1e3:.0f} kN s/m (fit misfit {misfit:.1%}); "
                   f"increment / v spread {trend:.1%} (allowed {TREND_RTOL:.0%}); P1 above "
                   f"and before P2 from 30 m/s: {p1_above}", table, figure,
                   {"max_increment_error_pct": worst * 100, "trend_spread_pct": trend * 100})


PAGE = Page(
    id="rail_joints",
    title="Rail joints: reduced bending stiffness, a hinge, a dipped joint's P2",
    intro=("A rail_joint feature (railpad_sim.model.joints) multiplies the bending stiffness of "
           "the rail elements in a zone, may release the moment at a node (a hinge) and puts a "
           "dipped joint (two straight lines, total angle 2 alpha) under every wheel of a "
           f"pass. Static cases on a slab track of {BAYS} bays with linear pads under "
           f"{LOAD_N / 1e3:g} kN; the P2 case on a ballasted track with linear pads of "
           f"{P2_PAD.a1_kN_per_mm:g} kN/mm, a {P2_WHEEL_KG:g} kg wheel of "
           f"{P2_LOAD_N / 1e3:g} kN on a Hertz contact crossing a joint of 2 alpha = "
           f"{2 * P2_ALPHA_RAD * 1e3:g} mrad."),
    cases=(
        Case("dense", "Static deflection with a joint against a dense assembly",
             "the same discrete track assembled and solved densely in this page (numpy), "
             "the hinge as a split rotation dof", f"{DENSE_RTOL:g} of the largest "
             "displacement", DENSE_WHY, run_dense),
        Case("hinge_hetenyi", "A hinge on a quasi-continuous foundation: Hetenyi",
             "Hetenyi's closed form for a hinge of an infinite beam on a Winkler foundation",
             f"{HETENYI_RTOL:g} of the load point's deflection", HETENYI_WHY, run_hetenyi),
        Case("p2_jenkins", "A dipped joint's P2 force against Jenkins' formula",
             "Jenkins et al. 1974 (British Rail), with this track's equivalent Kt, Mt, Ct",
             f"{P2_RTOL:.0%} of the dynamic increment P2 - P0; trend {TREND_RTOL:.0%}",
             P2_WHY, run_p2),
    ),
)
