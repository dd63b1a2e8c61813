"""The track's configuration as one value: the parameter groups of the model, its static solve
and its pads' dynamics (read from the YAML file by :mod:`railpad_sim.io.config`)."""
from __future__ import annotations

import dataclasses
from typing import Any

from railpad_sim.model.components import Support
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry, Rail, TrackModel
from railpad_sim.solve.bathe import NewtonStepSettings
from railpad_sim.solve.static import NewtonSettings

TRACK_GROUPS = (Rail, Geometry, PadLaw, PadDynamics, NewtonSettings, NewtonStepSettings, Support)


@dataclasses.dataclass(frozen=True)
class TrackConfig:
    """Everything that defines the track model, its static solve and its pads' dynamics."""

    rail: Rail = Rail()
    geometry: Geometry = Geometry()
    pad: PadLaw = PadLaw()
    pad_dynamics: PadDynamics = PadDynamics()
    newton: NewtonSettings = NewtonSettings()
    stepping: NewtonStepSettings = NewtonStepSettings()
    support: Support = Support()
    #: where the track is not uniform (:mod:`railpad_sim.model.features`; e.g. from ``--features``)
    features: tuple = ()

    @classmethod
    def from_flat(cls, flat: dict[str, Any]) -> TrackConfig:
        return cls(rail=Rail.from_flat(flat), geometry=Geometry.from_flat(flat),
                   pad=PadLaw.from_flat(flat), pad_dynamics=PadDynamics.from_flat(flat),
                   newton=NewtonSettings.from_flat(flat),
                   stepping=NewtonStepSettings.from_flat(flat),
                   support=Support.from_flat(flat))

    def to_flat(self) -> dict[str, Any]:
        out = {}
        for group in (self.rail, self.geometry, self.pad, self.pad_dynamics, self.newton,
                      self.stepping, self.support):
            out.update(group.to_flat())
        return out

    @property
    def nonlinear_pads(self) -> bool:
        return self.pad_dynamics.dynamic_model == "nonlinear"

    def model(self) -> TrackModel:
        return TrackModel(rail=self.rail, geometry=self.geometry, pad=self.pad,
                          support=self.support, features=self.features)
