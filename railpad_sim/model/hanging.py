"""Hanging sleepers: a gap between a sleeper and its ballast, closed by the load.

Feature ``hanging_sleeper`` (ballasted track): at ``positions_m`` the sleeper hangs ``gap_m``
(m) above its ballast. Its ballast spring ``k_b`` and dashpot ``c_b`` then act only in
contact, as a unilateral contact on the sleeper's displacement ``x`` (m, downwards):

    F = k_b (x - g) + c_b x'   while that is > 0 (contact),   F = 0 otherwise (open),

no tension and no sticky damping, like a pad's lift-off. ``gap_m = 0`` is the bonded ballast
whenever it is in compression (the uniform track's statics). The sleeper's own mass stays.
In the time domain the gaps are an internal force (:class:`BallastGaps`) beside the pads;
openings are counted as ``separations`` (contact -> open, as the pads'). The static solve and
the linearisation take the contact at rest (:meth:`BallastGaps.force_at_rest`, its tangent
``k_b`` in contact). The compiled backend steps the gaps as entries of its pad table
(:func:`railpad_sim.solve.backends.compiled._pack_gaps`), tested equal to the specification.
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from railpad_sim.model.components import Stamps
from railpad_sim.model.features import Feature, _need_ballast, _pads_at, register


class BallastGaps:
    """The :class:`~railpad_sim.solve.system.InternalForce` of the gaps: one per hanging sleeper,
    ``top`` its free dof, the ground below. Stiffness ``k`` (N/m), damping ``c`` (N s/m),
    gap ``g`` (m), arrays. Counters: ``separations`` (contact -> open, over the run)."""

    def __init__(self, top, k, c, g):
        self.top = np.asarray(top, dtype=np.int64)
        self.bottom = np.full(self.top.size, -1, dtype=np.int64)
        self.k, self.c, self.g = (np.asarray(a, dtype=float) for a in (k, c, g))
        self.contact = np.zeros(self.top.size, dtype=bool)
        self.f = np.zeros(self.top.size)
        self.separations = 0
        self._trial: tuple[np.ndarray, np.ndarray] | None = None

    def _forces(self, x, xd):
        total = self.k * (x - self.g) + self.c * xd
        on = total > 0
        return np.where(on, total, 0.0), on

    def start(self, x, xd) -> None:
        self.f, self.contact = self._forces(np.asarray(x, dtype=float),
                                            np.asarray(xd, dtype=float))
        self._trial = None

    def evaluate(self, x, xd, rule):
        f, on = self._forces(x, xd)
        self._trial = (f, on)
        return f, np.where(on, self.k, 0.0), np.where(on, self.c, 0.0)

    def commit(self, rule) -> None:
        assert self._trial is not None, "commit() without evaluate()"
        if rule.index == 1:
            f, on = self._trial
            self.separations += int(np.count_nonzero(self.contact & ~on))
            self.f, self.contact = f, on

    def current_force(self) -> np.ndarray:
        return self.f

    def force_at_rest(self, x) -> np.ndarray:
        return np.maximum(self.k * (np.asarray(x, dtype=float) - self.g), 0.0)

    def tangent_at_rest(self, x) -> np.ndarray:
        """``dF/dx`` (N/m) at rest: ``k`` where the gap is closed (``x > g``), else 0."""
        return np.where(np.asarray(x, dtype=float) > self.g, self.k, 0.0)

    def damping_at_rest(self, x) -> np.ndarray:
        """``dF/dx'`` (N s/m) about a state at rest: ``c`` where closed, else 0."""
        return np.where(np.asarray(x, dtype=float) > self.g, self.c, 0.0)

    def recorded(self) -> np.ndarray:
        return self.f

    @property
    def separated(self) -> int:
        return int(np.count_nonzero(~self.contact))


@dataclasses.dataclass(frozen=True, eq=False)
class SleeperGaps:
    """The component: the hanging sleepers (pad indices ``pads``) and their gaps (m); no band
    terms (:class:`~railpad_sim.model.components.Sleepers` leaves their ballast out)."""

    pads: tuple[int, ...]
    gaps_m: tuple[float, ...]
    name: str = "sleeper_gaps"

    def stamp(self, track, out: Stamps) -> None:
        return None

    def forces(self, track) -> list:
        sup = [track.layout.supports[i] for i in self.pads]
        dofs = track.sleeper_dofs[list(self.pads)]
        keep = dofs >= 0        # an end sleeper on a simply supported end is fixed
        if not keep.any():
            return []
        k = np.array([s.ballast_stiffness_N_per_m for s in sup])[keep]
        c = np.array([s.ballast_damping_N_s_per_m for s in sup])[keep]
        return [BallastGaps(dofs[keep], k, c, np.asarray(self.gaps_m)[keep])]

    def internal_forces(self, track, relaxation_time_s: float) -> list:
        return self.forces(track)

    def static_forces(self, track) -> list:
        return self.forces(track)


@register
@dataclasses.dataclass(frozen=True)
class HangingSleeper(Feature):
    """The sleepers at ``positions_m`` hang ``gap_m`` (m) above their ballast."""

    kind: ClassVar[str] = "hanging_sleeper"
    keys: ClassVar[tuple[str, ...]] = ("positions_m", "gap_m")
    positions_m: tuple[float, ...] = ()
    gap_m: float = 0.0

    def claims(self, track):
        _need_ballast(self, track)
        return [("ballast", i) for i in _pads_at(self, track, self.positions_m)]

    def apply(self, layout, track):
        for i in _pads_at(self, track, self.positions_m):
            layout["gaps"][i] = float(self.gap_m)

    def components(self, track):
        pads = tuple(_pads_at(self, track, self.positions_m))
        return [SleeperGaps(pads, (float(self.gap_m),) * len(pads))]


def ballast_forces_N(track, u_m) -> np.ndarray:
    """Static ballast force (N, compression positive) under every sleeper from a free-dof
    state ``u_m`` at rest: ``k_b u_s`` where bonded, the contact's force where hanging, 0 on
    the slab and at fixed end sleepers."""
    u = np.asarray(u_m, dtype=float)
    out = np.zeros(track.n_pads)
    if not track.ballasted:
        return out
    us = track.sleeper_displacements_m(u)
    lay = track.layout
    for i, (s, g) in enumerate(zip(lay.supports, lay.gaps)):
        if track.sleeper_dofs[i] >= 0:
            out[i] = s.ballast_stiffness_N_per_m * (us[i] if g is None else max(us[i] - g, 0.0))
    return out


def support_forces_N(track, u_m, pad_force_N) -> np.ndarray:
    """Static force (N) each sleeper's support carries: its ballast's
    (:func:`ballast_forces_N`) on a ballasted track, its pad's (``pad_force_N``, total) on
    the slab."""
    if track.ballasted:
        return ballast_forces_N(track, u_m)
    return np.asarray(pad_force_N, dtype=float).copy()
