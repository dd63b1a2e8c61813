"""A track window that travels with the vehicle: a pass of any length at the cost of N bays.

The simulated track is a window of ``N`` pad bays (:class:`WindowModel`) with absorbing ends at
both ends (``track.ends: absorbing``: the semi-infinite track beyond each end, tuned as every
time-domain run tunes them), cut out of the configured ("world") track. Positions stay in the
world frame: the wheels roll along the world track (:class:`~railpad_sim.solve.moving.WheelSet`
positions, roughness and the features' geometry at world positions), and only the map from a
world position to the window's rows moves (:class:`WindowPoints`, origin ``x0`` = the world
position of the window's left end, a pad: ``x0 = i0 d``).

The leading wheel is kept between :attr:`TravellingWindow.front_bays` + 1 and
:attr:`~TravellingWindow.front_bays` bays from the window's front. When it reaches the nearer
bound (after a step, between two stepper calls), the window *shifts* by one bay: every dof's
displacement, velocity and acceleration moves back by the dofs of one bay, every pad's internal
state (:class:`~railpad_sim.model.pad_dynamics.NonlinearPads`: ``x, xd, z, z_mid, contact``,
its force, its peak) by one pad; the last bay behind is dropped (its pad's peak goes into the
world envelope), a fresh bay at rest in the unloaded static state (zero displacement from the
clip-preload equilibrium, pads relaxed there) enters ahead; ``x0`` advances by ``d``. The
attached bodies (wheels; a vehicle's dofs) live in their own frame: their state is untouched,
only their rail rows change (:meth:`points_moved` of the body, given the window's points).

The window's properties are the world's at ``x0 + local x`` (:func:`window_layout`: the world
track's per-position layout, sliced). A uniform window (the slice after the shift equals the
one before) keeps its matrices: the band storages and the linear effective matrices are not
re-made (the *fast path*; only the Newton iteration matrices, which hold the pads' and the
wheels' tangents at their old places, are refactored at the next sub-step:
:meth:`BatheStepper.moved <railpad_sim.solve.bathe.BatheStepper.moved>`). Where a feature is in
the window or enters it, the window is rebuilt at the shift (:meth:`TravellingWindow.shift`:
a new model, system and stepper of the same class, the shifted state carried over; counted in
``rebuilds``). A hanging sleeper's gap state (:class:`~railpad_sim.model.hanging.BallastGaps`)
moves with its sleeper.

Two things keep the window's ends from disturbing the pass (docs/models.md has the numbers).
At a shift the force the dropped bay exerted on the new back end node, beyond what the end's
impedance now exerts, is held as a load until the next shift (:meth:`TravellingWindow.shift`):
the shifted state then satisfies the equation of motion there, so a field the ends' tuned
continuation does not describe (the bowl the pads' relaxation leaves where a pass started)
is not cut with a kick at every shift. And sponge layers (:attr:`WindowModel.sponge_rates`,
a mass-proportional damping inside both ends) absorb the kHz waves of an impact, which the
ends, tuned to 100 Hz, would reflect. The Newton iteration matrices are refactored once per
sub-step rule at a shift (2 per bay passed: 1026 factorisations over a 100 m pass at 200
km/h, 167 shifts; keeping the stale factor saved 48 of them and cost more iterations).

Limits: nonlinear pads only (the linearised track is linearised about one static state, which
a window would carry along); the window must hold the wheel set with :data:`MIN_BACK_BAYS`
bays behind the last wheel; the ends' continuation is the configured (nominal) uniform track,
linear and unloaded, so a feature is felt only once it is inside the window. Near the world
track's ends the window stops at them (it never leaves the configured track).
"""
from __future__ import annotations

import dataclasses
import math
from functools import cached_property
from typing import Any

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.model.banded import matvec
from railpad_sim.model.features import TrackLayout
from railpad_sim.model.hanging import BallastGaps, SleeperGaps
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import nonlinear
from railpad_sim.solve.loads import ConstantLoad
from railpad_sim.solve.moving import RailPoints

#: fewest bays of a window, and fewest bays kept behind the last wheel
MIN_BAYS = 10
MIN_BACK_BAYS = 3
#: the real-time preset (``railpad-sim pass --real-time``): its accuracy against the long fixed
#: track is the verification page ``travelling_window``'s
REAL_TIME_BAYS = 30
#: the sponge layers inside both ends (:attr:`WindowModel.sponge_rates`): the damping rate at
#: the end (1/s) and the layers' shares of the window (bays // these, behind and ahead; the one
#: behind ends 2 bays behind the last wheel at most)
SPONGE_RATE_PER_S = 1e4
SPONGE_BACK_PART, SPONGE_FRONT_PART = 3, 5


@dataclasses.dataclass(frozen=True)
class WindowModel(TrackModel):
    """A :class:`~railpad_sim.model.track.TrackModel` whose per-position layout is given (a slice
    of the world track's, :func:`window_layout`) instead of made from features."""

    window_layout: TrackLayout | None = None
    #: the sponge layers at the ends: (rate at the end (1/s), bays at the back, bays ahead)
    sponge: tuple[float, int, int] = (0.0, 0, 0)

    @cached_property
    def layout(self):
        assert self.window_layout is not None, "a WindowModel needs its window_layout"
        return self.window_layout

    @cached_property
    def sponge_rates(self) -> np.ndarray:
        """Per free dof the sponge's damping rate (1/s): ``c_max (1 - s / L_s)^2`` at a
        distance ``s`` from an end within its layer of ``L_s``, 0 elsewhere."""
        rate, back, front = self.sponge
        w, th, sl = self.dof_map
        x = np.zeros(self.n_dofs)
        x[w], x[th] = self.node_x_m, self.node_x_m
        has = sl >= 0
        x[sl[has]] = self.pad_x_m[has]
        out = np.zeros(self.n_dofs)
        d = self.geometry.pad_spacing_m
        for bays, s in ((back, x), (front, self.node_x_m[-1] - x)):
            if bays > 0:
                out = np.maximum(out, np.where(s < bays * d, rate * (1 - s / (bays * d)) ** 2,
                                               0.0))
        return out

    @property
    def structure_damping_band(self) -> np.ndarray:
        """The track's (the ballast's) plus the sponges' ``c(x) diag(M)`` (N s/m)."""
        base = self._matrices[2]
        if not self.sponge[0]:
            return base
        out = base.copy()
        out[0] += self.sponge_rates * self._matrices[1][0]
        return out

    @cached_property
    def _feature_components(self) -> tuple:
        lay = self.layout
        hang = [i for i, g in enumerate(lay.gaps) if g is not None]
        if not hang:
            return ()
        return (SleeperGaps(tuple(hang), tuple(float(lay.gaps[i]) for i in hang)),)


def window_layout(world: TrackModel, i0: int, n_bays: int) -> TrackLayout:
    """The world track's layout from pad ``i0`` over ``n_bays`` bays (rail elements and hinges
    renumbered from the window's left end)."""
    lay, q = world.layout, world.geometry.elements_per_bay
    e0, e1 = i0 * q, (i0 + n_bays) * q
    return TrackLayout(lay.pads[i0:i0 + n_bays + 1], lay.supports[i0:i0 + n_bays + 1],
                       lay.rails[e0:e1], lay.gaps[i0:i0 + n_bays + 1] if lay.gaps else (),
                       tuple(h - e0 for h in lay.hinges if e0 <= h < e1 - 1))


class WindowPoints(RailPoints):
    """:class:`~railpad_sim.solve.moving.RailPoints` of the window taking *world* positions
    (m from the world track's left end): ``x - x0`` on the window. :attr:`length_m` is the
    world track's (positions beyond it are refused), :attr:`window_length_m` the window's;
    a position outside the window is held at its end (only in look-ahead tables past the next
    shift, never at a step taken: the shift rule keeps every wheel inside)."""

    def __init__(self, model: TrackModel, x0_m: float, world_length_m: float):
        super().__init__(model)
        self.window_length_m = self.length_m
        self.length_m = float(world_length_m)
        self.x0 = float(x0_m)

    def _locate(self, x_m):
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        if np.any(~np.isfinite(x)) or np.any(x < 0) or np.any(x > self.length_m):
            bad = float(x[~np.isfinite(x) | (x < 0) | (x > self.length_m)][0])
            raise ValueError(f"rail position {bad!r} m is not allowed: 0 to {self.length_m:g} m")
        s = np.clip(x - self.x0, 0.0, self.window_length_m) / self.L
        e = np.minimum(np.floor(s).astype(np.int64), self.model.n_elements - 1)
        return e, s - e


def _shifted(a: np.ndarray, n: int, fresh=0.0) -> np.ndarray:
    """``a`` moved back by ``n`` entries (``out[j] = a[j + n]``), ``fresh`` entering at the end."""
    out = np.empty_like(a)
    out[:-n] = a[n:]
    out[-n:] = fresh
    return out


class TravellingWindow:
    """The window of a :class:`~railpad_sim.solve.vehicle_pass.WheelPass` (module docstring):
    its model and points now, where it is (``i0``: the world pad at its left end; ``x0_m``),
    when it shifts next (:meth:`next_shift_step`) and the shift itself (:meth:`shift`).
    Counters: ``shifts``, ``rebuilds`` (shifts that re-made the window: a feature inside it)."""

    def __init__(self, world: TrackModel, spec):
        n = spec.window_bays
        if not (isinstance(n, int) and n >= MIN_BAYS and n % 2 == 0):
            raise ConfigError("--window-bays", n, f"an even number of bays >= {MIN_BAYS} (0: "
                              "the whole track, no window)")
        if spec.pad_model != "nonlinear":
            raise ConfigError("--window-bays", n, "0 with --pad-model "
                              f"{spec.pad_model} (a travelling window needs nonlinear pads)")
        g = world.geometry
        if n > g.bays:
            raise ConfigError("--window-bays", n, f"at most the track's {g.bays} bays")
        other = [type(c).__name__ for c in world._feature_components
                 if not isinstance(c, SleeperGaps)]
        if other:
            raise ConfigError("--window-bays", n, "0 with the track's " + ", ".join(other)
                              + " (a component the window cannot cut)")
        self.world, self.n_bays, self.spec = world, n, spec
        self.d = d = g.pad_spacing_m
        self.front_bays = n // 3
        w = spec.wheels
        behind = (n - self.front_bays - 1) * d - w.offsets_m[-1]
        if behind < MIN_BACK_BAYS * d - 1e-9:
            need = n
            while (need - need // 3 - 1 - MIN_BACK_BAYS) * d < w.offsets_m[-1] - 1e-9:
                need += 2
            raise ConfigError("--window-bays", n, f"a window that holds the wheels "
                              f"({w.offsets_m[-1]:g} m long: at least {need} bays, the leading "
                              f"wheel N/3 bays from its front, {MIN_BACK_BAYS} bays behind the "
                              "last wheel; a few more leave room for the sponge behind them)")
        #: the back sponge: N / 3 bays, but ending 2 bays behind the last wheel (a sponge
        #: under a wheel would damp the rail it rolls on)
        self.back_sponge_bays = max(0, min(n // SPONGE_BACK_PART,
                                           int(math.floor(behind / d + 1e-9)) - 2))
        self.max_i0 = g.bays - n
        lead = float(w.positions(0.0)[0])
        self.i0 = int(min(max(math.floor(lead / d + 1e-9) - (n - self.front_bays - 1), 0),
                          self.max_i0))
        self.shifts = self.rebuilds = 0
        self._start_columns = self.pad_columns
        self.model = self._model(self.i0)
        self.points = WindowPoints(self.model, self.x0_m, world.n_elements
                                   * g.element_length_m)
        self.nb = int(self.model.dof_map[0][g.elements_per_bay] - self.model.dof_map[0][0])
        #: the world envelope of the pads that have left the window (-inf: not yet)
        self._peak = np.full(world.n_pads, -np.inf)
        self._next: tuple[int, int] | None = None       # (i0, step) of the next shift
        #: the pass's own load (without the back end's held force)
        self._base: Any = None

    def _model(self, i0: int) -> WindowModel:
        w = self.world
        geo = Geometry(pad_spacing_m=w.geometry.pad_spacing_m,
                       elements_per_bay=w.geometry.elements_per_bay, bays=self.n_bays,
                       ends="absorbing")
        return WindowModel(rail=w.rail, geometry=geo, pad=w.pad, support=w.support,
                           window_layout=window_layout(w, i0, self.n_bays),
                           sponge=(SPONGE_RATE_PER_S, self.back_sponge_bays,
                                   self.n_bays // SPONGE_FRONT_PART))

    @property
    def x0_m(self) -> float:
        """The window's left end (m from the world track's left end)."""
        return self.i0 * self.d

    @property
    def pad_columns(self) -> slice:
        """The world pads the window's pads are, in order."""
        return slice(self.i0, self.i0 + self.n_bays + 1)

    # -- when ------------------------------------------------------------------------------
    def next_shift_step(self, dt_s: float) -> int | None:
        """The step after which the window shifts next (the first step whose end time has the
        leading wheel at most :attr:`front_bays` bays from the front), None if it no longer
        shifts (at the world track's right end)."""
        if self.i0 >= self.max_i0:
            return None
        if self._next is not None and self._next[0] == self.i0:
            return self._next[1]
        w = self.spec.wheels
        threshold = (self.i0 + self.n_bays - self.front_bays) * self.d

        def reached(s: int) -> bool:
            return bool(w.positions(s * dt_s)[0] >= threshold)

        s = max(1, int(math.ceil(w.speed.time_to(max(threshold - w.start_m, 0.0)) / dt_s)))
        while s > 1 and reached(s - 1):
            s -= 1
        while not reached(s):
            s += 1
        self._next = (self.i0, s)
        return s

    def steps_before_shift(self, step: int, m: int, dt_s: float) -> int:
        """At most ``m`` steps from ``step``, ending at the next shift."""
        s = self.next_shift_step(dt_s)
        return m if s is None or s <= step else min(m, s - step)

    def due(self, step: int, dt_s: float) -> bool:
        return self.next_shift_step(dt_s) == step

    # -- the shift ---------------------------------------------------------------------------
    def shift(self, wp, rebuild: bool | None = None) -> None:
        """Shift the window of the pass ``wp`` by one bay (module docstring); ``rebuild``:
        re-make the window's matrices (None: where the layout changes)."""
        layout = window_layout(self.world, self.i0 + 1, self.n_bays)
        same = _same_layout(layout, self.model.layout)
        st, pads = wp.stepper, wp.pads
        nb = self.nb
        if self._base is None:
            self._base = st.force
        # the linear forces on the node that becomes the back end, before the shift
        r_old = _linear_forces(st.system, st.u, st.v, st.a)[nb:nb + 2]
        u, v, a = (_shifted(x, nb) for x in (st.u, st.v, st.a))
        self._peak[self.i0] = max(self._peak[self.i0], float(pads.peak_N[0]))
        state = _pad_state(pads)
        gaps = _gap_state(self, wp.stepper.system)
        self.i0 += 1
        self.shifts += 1
        W = wp.stepper.system.attached
        if W is not None and not callable(getattr(W, "points_moved", None)):
            raise TypeError(f"a travelling window cannot carry {type(W).__name__}: an attached "
                            "body needs points_moved(points) (its rail rows move at a shift)")
        if same and not rebuild:
            st.u, st.v, st.a = u, v, a
            _set_pad_state(pads, state)
            _put_gap_state(self, st.system, gaps)
            self.points.x0 = self.x0_m
            st.moved()
        else:
            self.rebuilds += 1
            self.model = self._model(self.i0)
            self.points = WindowPoints(self.model, self.x0_m, self.points.length_m)
            if W is not None:
                W.points_moved(self.points)
            load = self._base
            if hasattr(load, "points"):         # prescribed moving forces
                load.points = self.points
            track = nonlinear.build(self.model, wp.track.static, wp.track.relaxation_time_s)
            system = track.system()
            system = dataclasses.replace(system, attached=W)
            # the bodies' state, as the new stepper's start would set it from the rail's
            saved = None if W is None else {k: v.copy() if isinstance(v, np.ndarray) else v
                                            for k, v in vars(W).items()}
            new = type(st)(system, st.dt_s, load, u0=u, t0_s=st.t_s, gamma=st.gamma,
                           residual_tolerance_N=st.residual_tolerance_N,
                           relative_tolerance=st.relative_tolerance,
                           max_iterations=st.max_iterations)
            if W is not None and saved is not None:
                vars(W).update(saved)       # the bodies' state is theirs: not restarted
            new.v, new.a = v, a
            new._t0_s, new.n_steps = st._t0_s, st.n_steps
            for name in ("n_solves", "n_factorizations", "n_iterations",
                         "max_substep_iterations", "last_residual_N"):
                setattr(new, name, getattr(st, name))
            new_pads = track.pads(system)
            _set_pad_state(new_pads, state)
            _put_gap_state(self, system, gaps)
            wp.stepper, wp.pads, wp.track = new, new_pads, track
            wp.model = self.model
            wp.points = self.points
        if W is not None:
            W.points_moved(self.points)
        self._hold_back_end(wp.stepper, r_old)

    def _hold_back_end(self, st, r_old: np.ndarray) -> None:
        """The force the dropped bay exerted on the new back end node (w, theta), beyond what
        the end's impedance now exerts, held as a load until the next shift: the shifted state
        then satisfies the equation of motion there (no kick), and a field the continuation
        does not describe (a quasi-static bowl left behind: the pads' relaxation remembers the
        static start) is carried by the force of the rail that really continues."""
        g = np.zeros(st.u.size)
        g[:2] = _linear_forces(st.system, st.u, st.v, st.a)[:2] - r_old
        st.force = self._base + ConstantLoad(g)
        st.moved()

    # -- outputs in the world frame ----------------------------------------------------------
    def world_peaks(self, window_peaks: np.ndarray) -> np.ndarray:
        """Every world pad's peak force (N) so far: those that left the window and the
        window's; NaN for pads the window has not reached."""
        out = self._peak.copy()
        c = self.pad_columns
        out[c] = np.maximum(out[c], window_peaks)
        out[~np.isfinite(out)] = np.nan
        return out

    def world_static(self, start_values: np.ndarray) -> np.ndarray:
        """The static pad forces (N) at the start as world pads: the window's where it stood
        at the start, the clip preload (at rest, unloaded) elsewhere."""
        out = self.world.pad_clip_preload_N.copy()
        out[self._start_columns] = start_values
        return out

    def world_nodes(self, window_values: np.ndarray) -> np.ndarray:
        """A per-node array of the window as world rail nodes (NaN outside the window)."""
        q = self.world.geometry.elements_per_bay
        out = np.full(self.world.n_nodes, np.nan)
        out[self.i0 * q:(self.i0 + self.n_bays) * q + 1] = window_values
        return out

    def world_pads(self, window_values: np.ndarray) -> np.ndarray:
        """A per-pad array of the window as world pads (NaN outside the window)."""
        out = np.full(self.world.n_pads, np.nan)
        out[self.pad_columns] = window_values
        return out


def _linear_forces(system, u, v, a) -> np.ndarray:
    """``M a + C v + K u`` (N, N m) of a system's bands."""
    return (matvec(system.mass_band, a) + matvec(system.damping_band, v)
            + matvec(system.stiffness_band, u))


def _same_layout(a: TrackLayout, b: TrackLayout) -> bool:
    return (a.pads == b.pads and a.supports == b.supports and a.rails == b.rails
            and tuple(a.gaps) == tuple(b.gaps) and a.hinges == b.hinges)


def _pad_state(pads: NonlinearPads) -> dict:
    """The pads' state moved back by one pad, a fresh pad (at rest, relaxed, unloaded) ahead."""
    return {"x": _shifted(pads.x, 1), "xd": _shifted(pads.xd, 1), "z": _shifted(pads.z, 1),
            "z_mid": _shifted(pads.z_mid, 1), "contact": _shifted(pads.contact, 1, True),
            "peak_N": _shifted(pads.peak_N, 1, -np.inf),
            "f": _shifted(pads.current_force(), 1), "separations": pads.separations,
            "max_elastic_N": pads.max_elastic_N, "min_elastic_N": pads.min_elastic_N}


def _set_pad_state(pads: NonlinearPads, s: dict) -> None:
    pads.x, pads.xd, pads.z, pads.z_mid = s["x"], s["xd"], s["z"], s["z_mid"]
    pads.contact, pads.peak_N = s["contact"], s["peak_N"]
    pads.separations = s["separations"]
    pads.max_elastic_N, pads.min_elastic_N = s["max_elastic_N"], s["min_elastic_N"]
    pads.remember_force(s["f"])
    pads._trial = None


def _gaps(system) -> BallastGaps | None:
    return next((F for F in system.internal_forces if isinstance(F, BallastGaps)), None)


def _gap_state(win: TravellingWindow, system) -> dict:
    """World pad -> (contact, force) of the hanging sleepers in the window, and the count."""
    G = _gaps(system)
    if G is None:
        return {"at": {}, "separations": 0}
    sleepers = win.model.sleeper_dofs
    pad_of = {int(dof): j for j, dof in enumerate(sleepers)}
    return {"at": {win.i0 + pad_of[int(t)]: (bool(c), float(f))
                   for t, c, f in zip(G.top, G.contact, G.current_force())},
            "separations": G.separations}


def _put_gap_state(win: TravellingWindow, system, state: dict) -> None:
    """The hanging sleepers' state after a rebuild: carried by world pad, fresh ones at rest."""
    G = _gaps(system)
    if G is None:
        return
    sleepers = win.model.sleeper_dofs
    pad_of = {int(dof): j for j, dof in enumerate(sleepers)}
    for k, t in enumerate(G.top):
        got = state["at"].get(win.i0 + pad_of[int(t)])
        if got is None:          # entering ahead at rest: the gap open (or closed if g <= 0)
            G.contact[k] = G.g[k] < 0
            G.f[k] = max(-G.k[k] * G.g[k], 0.0)
        else:
            G.contact[k], G.f[k] = got
    G.separations = state["separations"]
    G._trial = None
