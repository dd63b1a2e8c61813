"""Rail joints: a reduced bending stiffness over a length, a hinge, and a dipped joint's geometry.

Feature ``rail_joint`` at ``position_m`` (m from the rail's left end):

- ``bending_stiffness_factor`` f (0 < f <= 1) over ``length_m`` (m): every rail element whose
  span lies inside ``[x - length/2, x + length/2]`` (to 1e-6 m) has its bending stiffness EI
  times f (a fishplated or insulated joint's weaker section; Timoshenko: the shear stiffness
  stays). f < 1 needs at least one element inside.
- ``hinge: true``: the joint transmits shear but no moment: the element to the left of the
  joint's node ends in a hinge (its end rotation condensed out statically,
  :func:`railpad_sim.model.components.hinged_element`, and the rail points inside it use the
  condensed shape functions), so the rail may kink there. The position must be a node
  (a multiple of the element length d / q), not an end. A small f is not a hinge: a zone of
  EI -> 0 transmits no shear either (every Hermite term scales with EI), it cuts the rail.
- ``dip_angle_rad`` alpha and ``dip_half_length_m`` h: the dipped joint's vertical geometry as a
  roughness feature under every wheel of a pass (:class:`railpad_sim.model.roughness.JointDip`:
  ``-alpha (h - |x - x_j|)`` within h, total angle 2 alpha at the joint), added to the pass's
  own roughness. The geometry does not change the track's statics (an unloaded rail's shape).

Assumptions: the joint's mass is the rail's; the rail ends are not separated (no gap, no
impact of the wheel on a step); the dip is what the wheel's contact point follows (no contact
patch filtering).
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from railpad_sim.model.features import POSITION_TOLERANCE_M, Feature, register
from railpad_sim.model.params import check_number
from railpad_sim.model.roughness import JointDip

#: largest dip angle alpha (rad): 0.1 rad is a 100 mm dip over 1 m, far beyond any joint
MAX_DIP_ANGLE_RAD = 0.1


@register
@dataclasses.dataclass(frozen=True)
class RailJoint(Feature):
    """A rail joint at ``position_m``: see the module docstring."""

    kind: ClassVar[str] = "rail_joint"
    keys: ClassVar[tuple[str, ...]] = ("position_m", "length_m", "bending_stiffness_factor",
                                       "hinge", "dip_angle_rad", "dip_half_length_m")
    position_m: float = 0.0
    length_m: float = 0.0
    bending_stiffness_factor: float = 1.0
    hinge: bool = False
    dip_angle_rad: float = 0.0
    dip_half_length_m: float = 0.0

    def _name(self, key: str) -> str:
        return f"{self.where or 'features'}.{key}"

    def elements(self, track) -> list[int]:
        """The rail elements inside the reduced zone (validated)."""
        length = float(track.node_x_m[-1])
        x = check_number(self._name("position_m"), self.position_m, low=0.0, high=length,
                         low_open=True, high_open=True)
        check_number(self._name("length_m"), self.length_m, low=0.0, high=length)
        check_number(self._name("bending_stiffness_factor"), self.bending_stiffness_factor,
                     low=0.0, low_open=True, high=1.0)
        lo, hi = x - self.length_m / 2, x + self.length_m / 2
        if lo < -POSITION_TOLERANCE_M or hi > length + POSITION_TOLERANCE_M:
            raise self.error("length_m", self.length_m, f"a zone on the rail: at most "
                             f"{2 * min(x, length - x):g} m about {x:g} m")
        L = track.geometry.element_length_m
        e = np.arange(track.n_elements)
        inside = (e * L >= lo - POSITION_TOLERANCE_M) & ((e + 1) * L <= hi + POSITION_TOLERANCE_M)
        out = [int(i) for i in np.flatnonzero(inside)]
        if self.bending_stiffness_factor < 1.0 and not out:
            raise self.error("length_m", self.length_m, f"at least one rail element "
                             f"({L:g} m) inside the zone of reduced bending stiffness")
        return out if self.bending_stiffness_factor < 1.0 else []

    def hinge_node(self, track) -> int | None:
        """The node of the hinge (validated), None without one."""
        if not isinstance(self.hinge, (bool, np.bool_)):
            raise self.error("hinge", self.hinge, "true or false")
        if not self.hinge:
            return None
        L = track.geometry.element_length_m
        i = int(round(self.position_m / L))
        if abs(self.position_m - i * L) > POSITION_TOLERANCE_M or not 0 < i < track.n_nodes - 1:
            raise self.error("position_m", self.position_m, f"a rail node inside the rail for "
                             f"a hinge, a multiple of the element length {L:g} m (nearest "
                             f"{i * L:g} m)")
        return i

    def dip(self, track) -> JointDip | None:
        check_number(self._name("dip_angle_rad"), self.dip_angle_rad, low=0.0,
                     high=MAX_DIP_ANGLE_RAD)
        if self.dip_angle_rad == 0.0:
            return None
        length = float(track.node_x_m[-1])
        h = check_number(self._name("dip_half_length_m"), self.dip_half_length_m, low=0.0,
                         low_open=True, high=min(self.position_m, length - self.position_m))
        return JointDip(float(self.dip_angle_rad), float(h), float(self.position_m))

    def claims(self, track):
        out = [("rail", e) for e in self.elements(track)]
        node = self.hinge_node(track)
        if node is not None:
            out.append(("hinge", node))
        self.dip(track)
        return out

    def apply(self, layout, track):
        for e in self.elements(track):
            r = layout["rails"][e]
            layout["rails"][e] = dataclasses.replace(
                r, bending_stiffness_N_m2=r.bending_stiffness_N_m2 * self.bending_stiffness_factor)
        node = self.hinge_node(track)
        if node is not None:
            layout["hinges"].append(node - 1)

    def span_m(self, track):
        """The zone, the hinge and the dip together (m)."""
        x = float(self.position_m)
        lo = hi = x
        L = track.geometry.element_length_m
        for e in self.elements(track):
            lo, hi = min(lo, e * L), max(hi, (e + 1) * L)
        d = self.dip(track)
        if d is not None:
            lo, hi = min(lo, x - d.half_length_m), max(hi, x + d.half_length_m)
        return lo, hi

    def roughness(self, track):
        d = self.dip(track)
        return [] if d is None else [d]
