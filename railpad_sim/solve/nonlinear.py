"""The track with nonlinear pads: rail beam plus
:class:`~railpad_sim.model.pad_dynamics.NonlinearPads`.

Unlike :mod:`railpad_sim.solve.linear`, nothing is linearised: the unknown is the rail's total
displacement ``u`` (m, rad) from the clip-preload equilibrium, the whole wheel load (static part
included) is the external load, and every pad's force follows its law along the motion. A run
starts in a static state (:func:`railpad_sim.solve.static.solve_static`) with the pads relaxed
there, which is an equilibrium of the dynamic model: with no change of load nothing moves.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.track import TrackModel
from railpad_sim.solve.linear import tuned_ends
from railpad_sim.solve.static import StaticState
from railpad_sim.solve.system import DynamicSystem, combine


@dataclasses.dataclass(frozen=True)
class NonlinearTrack:
    """A track model with nonlinear pads, and the static state its runs start from."""

    model: TrackModel
    static: StaticState
    relaxation_time_s: float

    @property
    def load_dof(self) -> int:
        return self.model.load_dof

    def system(self, frequency_Hz: float = 0.0) -> DynamicSystem:
        """A new system (its pads carry state: one per stepper): M and K_B of the rail (and
        sleepers on ballast), the ballast's damping (none on the slab), the supported pads as the
        internal force between rail and sleeper (ground); absorbing ends tuned to
        ``frequency_Hz`` (:func:`railpad_sim.solve.linear.tuned_ends`)."""
        m = self.model
        forces = [f for c in m.components for f in c.internal_forces(m, self.relaxation_time_s)]
        return tuned_ends(m, DynamicSystem(m.mass_band, m.structure_damping_band.copy(),
                                           m.beam_stiffness_band, combine(forces)),
                          frequency_Hz)

    @staticmethod
    def pads(system: DynamicSystem) -> NonlinearPads:
        """The pads (and their state) of a system built by :meth:`system`."""
        for F in system.internal_forces:
            if isinstance(F, NonlinearPads):
                return F
        raise TypeError(f"a system without nonlinear pads (internal force: "
                        f"{type(system.internal).__name__})")

    def pad_forces_N(self, pads: NonlinearPads) -> np.ndarray:
        """Total force (N) in every pad, the two end pads (on the rigid supports) at the clip
        preload; 0 where a pad has separated."""
        out = self.model.pad_clip_preload_N.copy()
        out[self.model.supported_pads] = pads.total_force_N()
        return out


def build(model: TrackModel, static: StaticState, relaxation_time_s: float) -> NonlinearTrack:
    return NonlinearTrack(model=model, static=static, relaxation_time_s=float(relaxation_time_s))
