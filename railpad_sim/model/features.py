"""Track features: where the track is not uniform, declared as a list of data.

A feature changes the properties of the pads, sleepers or rail elements at given positions
(:class:`TrackLayout`, what :class:`railpad_sim.model.track.TrackModel` assembles), or adds a
component of its own (:meth:`Feature.components`). Positions are metres along the rail from
its left end (pad ``i`` at ``i d``). Kinds (:data:`FEATURE_KINDS`):

- ``pad``: a pad's law at ``positions_m``: any ``pad.*`` law field, and/or ``stiffness_factor``
  (scales a1..a7: the whole static law) and ``damping_factor`` (scales c0);
- ``sleeper``: ``sleeper_mass_kg`` at ``positions_m`` (ballasted track);
- ``ballast``: ``ballast_stiffness_N_per_m`` / ``ballast_damping_N_s_per_m`` and/or the factors
  at ``positions_m`` (ballasted track);
- ``transition``: the ``layer`` (``pad`` or ``ballast``) stiffness and damping factors going
  linearly from 1 at ``start_m`` to ``stiffness_factor`` / ``damping_factor`` at
  ``start_m + length_m``, and staying there to the track's end (a transition onto a
  stiffer or softer structure); or from a table (``table_positions_m``,
  ``table_stiffness_factors``, ``table_damping_factors``), linear between its rows and held
  beyond its ends;
- ``rail_joint`` (:mod:`railpad_sim.model.joints`): a zone of reduced rail bending stiffness,
  a hinge, a dipped joint's geometry under every wheel;
- ``random``: every pad's stiffness (``layer: pad``), sleeper's mass (``sleeper``) or ballast's
  stiffness (``ballast``) times a lognormal factor of mean 1 and coefficient of variation
  ``coefficient_of_variation``, correlated along the track as ``exp(-distance /
  correlation_length_m)`` (an AR(1) chain over the positions), from ``seed``: repeatable;
- ``hanging_sleeper``: the sleepers at ``positions_m`` hang ``gap_m`` above their ballast, a
  unilateral contact (:mod:`railpad_sim.model.hanging`).

Features apply in list order. Two ``pad`` / ``sleeper`` / ``ballast`` / ``transition``
features may not change the same layer at the same position (an overlap is an error);
``random`` multiplies whatever the others left (one per layer). Errors are one line naming
the feature (``features[2].stiffness_factor``), the value and what is allowed.

A new kind: a frozen dataclass subclass of :class:`Feature` with ``kind``, :meth:`claims`,
:meth:`apply` and/or :meth:`components`, and ``@register`` (CONTRIBUTING.md, "How to add a
component").
"""
from __future__ import annotations

import dataclasses
import functools
from typing import ClassVar

import numpy as np

from railpad_sim.errors import ConfigError
from railpad_sim.model.components import Rail, Support
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.params import check_number

#: the law coefficients a stiffness factor scales
LAW_STIFFNESS = ("a1_kN_per_mm", "a3_kN_per_mm3", "a5_kN_per_mm5", "a7_kN_per_mm7")
LAYERS = ("pad", "sleeper", "ballast")
#: how far (m) a position may be from a pad and still be that pad's
POSITION_TOLERANCE_M = 1e-6


@dataclasses.dataclass(frozen=True, eq=False)
class TrackLayout:
    """Per-position properties: ``pads[i]`` the law of pad i, ``supports[i]`` the sleeper and
    ballast under it (``sleeper_mass_kg``, ``ballast_*``; unused on the slab), ``rails[e]``
    the section of element e."""

    pads: tuple[PadLaw, ...]
    supports: tuple[Support, ...]
    rails: tuple[Rail, ...]
    #: per sleeper the gap (m) above its ballast (a hanging sleeper), None: bonded
    gaps: tuple[float | None, ...] = ()
    #: rail elements whose right end is a hinge (a rail joint's, :mod:`railpad_sim.model.joints`)
    hinges: tuple[int, ...] = ()

    def uniform_as(self, track) -> bool:
        return (all(p == track.pad for p in self.pads)
                and all(s == track.support for s in self.supports)
                and all(r == track.rail for r in self.rails)
                and all(g is None for g in self.gaps) and not self.hinges)


@dataclasses.dataclass(frozen=True)
class FeatureSpan:
    """A feature active on a track, as the results report it: its one-line ``description``
    (:meth:`Feature.describe`) and where it acts, ``from_m`` to ``to_m`` (m from the rail's
    left end)."""

    description: str
    from_m: float
    to_m: float

    def to_json(self) -> dict:
        return {"feature": self.description, "from_m": self.from_m, "to_m": self.to_m}


def active_features(track) -> tuple[FeatureSpan, ...]:
    """The track's features as the results report them (() on a uniform track)."""
    return tuple(FeatureSpan(f.describe(), *(round(float(x), 9) for x in f.span_m(track)))
                 for f in track.features)


FEATURE_KINDS: dict[str, type[Feature]] = {}


def register(cls):
    """Class decorator: make a :class:`Feature` subclass a kind of the features list."""
    FEATURE_KINDS[cls.kind] = cls
    return cls


@dataclasses.dataclass(frozen=True)
class Feature:
    """One feature. ``where`` names it in errors (``features[2]``)."""

    kind: ClassVar[str] = ""
    #: keys of its dict form besides ``kind`` (numbers unless listed in ``_texts``/``_lists``)
    keys: ClassVar[tuple[str, ...]] = ()
    where: str = dataclasses.field(default="", kw_only=True, compare=False)

    def claims(self, track) -> list[tuple[str, int]]:
        """(layer, index) pairs it changes: two features may not claim the same pair (the
        index a pad's; for layer ``rail`` a rail element's)."""
        return []

    def apply(self, layout: dict[str, list], track) -> None:
        """Change the per-position lists ``layout["pads" | "supports" | "rails" | "gaps" |
        "hinges"]`` in place."""

    def components(self, track) -> list:
        """Components it adds to the track (:class:`railpad_sim.model.components.Component`)."""
        return []

    def roughness(self, track) -> list:
        """Roughness profiles it puts under every wheel (:mod:`railpad_sim.model.roughness`; a
        dipped rail joint's geometry)."""
        return []

    def span_m(self, track) -> tuple[float, float]:
        """(from, to) (m from the left end) of what it changes, for the results and plots:
        the extent of its claims (a pad's position, a rail element's span)."""
        L = track.geometry.element_length_m
        xs: list[float] = []
        for layer, i in self.claims(track):
            if layer == "rail":
                xs += [i * L, (i + 1) * L]
            else:
                xs.append(_claim_x(track, (layer, i)))
        return (min(xs), max(xs)) if xs else (0.0, float(track.node_x_m[-1]))

    def describe(self) -> str:
        """One line naming it for the results (which features were active)."""
        keys = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in dataclasses.fields(self)
                         if f.name != "where" and getattr(self, f.name) != f.default)
        return f"{self.kind}({keys})"

    def error(self, key: str, value, allowed: str) -> ConfigError:
        return ConfigError(f"{self.where or 'features'}.{key}", value, allowed)


def _pads_at(feature: Feature, track, positions_m) -> list[int]:
    """Indices of the pads at ``positions_m`` (m from the left end), or a one-line error."""
    if not isinstance(positions_m, (list, tuple, np.ndarray)) or len(positions_m) == 0:
        raise feature.error("positions_m", positions_m, "a non-empty list of positions (m)")
    d, length = track.geometry.pad_spacing_m, float(track.pad_x_m[-1])
    out = []
    for x in positions_m:
        x = check_number(f"{feature.where or 'features'}.positions_m", x, low=0.0, high=length)
        i = int(round(x / d))
        if abs(x - i * d) > POSITION_TOLERANCE_M:
            raise feature.error("positions_m", x, f"a pad position, a multiple of the pad "
                                f"spacing {d:g} m (nearest pads at {i * d:g} m)")
        out.append(i)
    if len(set(out)) != len(out):
        raise feature.error("positions_m", list(positions_m), "each pad once")
    return out


@functools.lru_cache(maxsize=4096)
def _scaled_law(law: PadLaw, stiffness: float, damping: float) -> PadLaw:
    """``law`` with a1..a7 times ``stiffness`` and c0 times ``damping``. Memoised: a
    PadLaw is frozen and its check on construction (the law's monotone range) costs ~0.2 ms,
    so a track that rebuilds its layout (every ``TrackConfig.model()``) or holds one factor
    over many pads (a transition's far side) makes each distinct law once."""
    if stiffness == 1.0 and damping == 1.0:
        return law
    kw: dict[str, float] = {k: getattr(law, k) * stiffness for k in LAW_STIFFNESS}
    kw["damping_c0_N_s_per_m"] = law.damping_c0_N_s_per_m * damping
    return dataclasses.replace(law, **kw)


def _scaled_ballast(s: Support, stiffness: float, damping: float) -> Support:
    if stiffness == 1.0 and damping == 1.0:
        return s
    return dataclasses.replace(
        s, ballast_stiffness_N_per_m=s.ballast_stiffness_N_per_m * stiffness,
        ballast_damping_N_s_per_m=s.ballast_damping_N_s_per_m * damping)


def _need_ballast(feature: Feature, track) -> None:
    if not track.ballasted:
        raise feature.error("kind", feature.kind, "a feature of a ballasted track "
                            "(support.type: ballasted); this track is on the slab")


FACTOR_BOUNDS = dict(low=0.0, low_open=True, high=1e3)


@register
@dataclasses.dataclass(frozen=True)
class PadOverride(Feature):
    """The pads at ``positions_m`` with law fields ``values`` and the two factors."""

    kind: ClassVar[str] = "pad"
    keys: ClassVar[tuple[str, ...]] = ("positions_m", "stiffness_factor", "damping_factor") + \
        tuple(f.name for f in dataclasses.fields(PadLaw))
    positions_m: tuple[float, ...] = ()
    values: tuple[tuple[str, float], ...] = ()
    stiffness_factor: float = 1.0
    damping_factor: float = 1.0

    def claims(self, track):
        return [("pad", i) for i in _pads_at(self, track, self.positions_m)]

    def apply(self, layout, track):
        for i in _pads_at(self, track, self.positions_m):
            law = layout["pads"][i]
            if self.values:         # (a new PadLaw checks itself: ~0.2 ms, none without values)
                law = dataclasses.replace(law, **dict(self.values))
            layout["pads"][i] = _scaled_law(law, self.stiffness_factor, self.damping_factor)


@register
@dataclasses.dataclass(frozen=True)
class SleeperOverride(Feature):
    """The sleepers at ``positions_m`` with mass ``sleeper_mass_kg`` (kg)."""

    kind: ClassVar[str] = "sleeper"
    keys: ClassVar[tuple[str, ...]] = ("positions_m", "sleeper_mass_kg")
    positions_m: tuple[float, ...] = ()
    sleeper_mass_kg: float | None = None

    def claims(self, track):
        _need_ballast(self, track)
        return [("sleeper", i) for i in _pads_at(self, track, self.positions_m)]

    def apply(self, layout, track):
        for i in _pads_at(self, track, self.positions_m):
            if self.sleeper_mass_kg is not None:
                layout["supports"][i] = dataclasses.replace(
                    layout["supports"][i], sleeper_mass_kg=self.sleeper_mass_kg)


@register
@dataclasses.dataclass(frozen=True)
class BallastOverride(Feature):
    """The ballast under the sleepers at ``positions_m``: values, then factors."""

    kind: ClassVar[str] = "ballast"
    keys: ClassVar[tuple[str, ...]] = ("positions_m", "ballast_stiffness_N_per_m",
                                       "ballast_damping_N_s_per_m", "stiffness_factor",
                                       "damping_factor")
    positions_m: tuple[float, ...] = ()
    ballast_stiffness_N_per_m: float | None = None
    ballast_damping_N_s_per_m: float | None = None
    stiffness_factor: float = 1.0
    damping_factor: float = 1.0

    def claims(self, track):
        _need_ballast(self, track)
        return [("ballast", i) for i in _pads_at(self, track, self.positions_m)]

    def apply(self, layout, track):
        kw = {k: getattr(self, k) for k in ("ballast_stiffness_N_per_m",
                                           "ballast_damping_N_s_per_m")
              if getattr(self, k) is not None}
        for i in _pads_at(self, track, self.positions_m):
            s = dataclasses.replace(layout["supports"][i], **kw)
            layout["supports"][i] = _scaled_ballast(s, self.stiffness_factor,
                                                    self.damping_factor)


@register
@dataclasses.dataclass(frozen=True)
class Transition(Feature):
    """``layer`` stiffness and damping factors linear from 1 at ``start_m`` to the given
    factors at ``start_m + length_m``, constant beyond; or, with ``table_positions_m``, from
    a table: the factors ``table_stiffness_factors`` / ``table_damping_factors`` (default 1)
    at those positions (m, increasing), linear between them and held beyond both ends."""

    kind: ClassVar[str] = "transition"
    keys: ClassVar[tuple[str, ...]] = ("layer", "start_m", "length_m", "stiffness_factor",
                                       "damping_factor", "table_positions_m",
                                       "table_stiffness_factors", "table_damping_factors")
    layer: str = "pad"
    start_m: float = 0.0
    length_m: float = 0.0
    stiffness_factor: float = 1.0
    damping_factor: float = 1.0
    table_positions_m: tuple[float, ...] = ()
    table_stiffness_factors: tuple[float, ...] = ()
    table_damping_factors: tuple[float, ...] = ()

    def factors(self, track) -> np.ndarray:
        """(n_pads, 2): the stiffness and damping factor at every pad."""
        x = track.pad_x_m
        if self.table_positions_m:
            xs = np.asarray(self.table_positions_m, dtype=float)
            n = xs.size
            k = np.asarray(self.table_stiffness_factors or (1.0,) * n, dtype=float)
            c = np.asarray(self.table_damping_factors or (1.0,) * n, dtype=float)
            return np.stack([np.interp(x, xs, k), np.interp(x, xs, c)], axis=1)
        if self.length_m > 0:
            t = np.clip((x - self.start_m) / self.length_m, 0.0, 1.0)
        else:
            t = (x >= self.start_m).astype(float)
        return np.stack([1 + t * (self.stiffness_factor - 1),
                         1 + t * (self.damping_factor - 1)], axis=1)

    def _check_table(self, track):
        w = self.where or "features"
        linear = [k for k in ("start_m", "length_m", "stiffness_factor", "damping_factor")
                  if getattr(self, k) != getattr(Transition, k)]
        if linear:
            raise self.error(linear[0], getattr(self, linear[0]), "not given with a table "
                             "(table_positions_m): the table alone sets the factors")
        xs = self.table_positions_m
        length = float(track.pad_x_m[-1])
        for x in xs:
            check_number(f"{w}.table_positions_m", x, low=0.0, high=length)
        if len(xs) < 2 or any(b <= a for a, b in zip(xs, xs[1:])):
            raise self.error("table_positions_m", list(xs), "at least two positions (m), "
                             "increasing")
        if not self.table_stiffness_factors and not self.table_damping_factors:
            raise self.error("table_stiffness_factors", [], "a factor per position "
                             "(table_stiffness_factors and/or table_damping_factors)")
        for key in ("table_stiffness_factors", "table_damping_factors"):
            values = getattr(self, key)
            if values and len(values) != len(xs):
                raise self.error(key, list(values), f"one factor per position: {len(xs)}")
            for v in values:
                check_number(f"{w}.{key}", v, **FACTOR_BOUNDS)

    def _check(self, track):
        if self.layer not in ("pad", "ballast"):
            raise self.error("layer", self.layer, "pad or ballast")
        if self.layer == "ballast":
            _need_ballast(self, track)
        if self.table_positions_m or self.table_stiffness_factors or \
                self.table_damping_factors:
            self._check_table(track)
            return
        length = float(track.pad_x_m[-1])
        check_number(f"{self.where or 'features'}.start_m", self.start_m, low=0.0, high=length)
        check_number(f"{self.where or 'features'}.length_m", self.length_m, low=0.0,
                     high=length - self.start_m)

    def claims(self, track):
        self._check(track)
        if self.table_positions_m:
            changed = np.any(self.factors(track) != 1.0, axis=1)
            return [(self.layer, int(i)) for i in np.flatnonzero(changed)]
        return [(self.layer, int(i)) for i in np.flatnonzero(track.pad_x_m > self.start_m
                                                             - POSITION_TOLERANCE_M)]

    def apply(self, layout, track):
        for i, (fk, fc) in enumerate(self.factors(track)):
            if self.layer == "pad":
                layout["pads"][i] = _scaled_law(layout["pads"][i], float(fk), float(fc))
            else:
                layout["supports"][i] = _scaled_ballast(layout["supports"][i], float(fk),
                                                        float(fc))


def correlated_lognormal(n: int, spacing_m: float, cov: float, correlation_length_m: float,
                         seed: int) -> np.ndarray:
    """``n`` factors of mean 1 and coefficient of variation ``cov``, lognormal, whose
    logarithms are a stationary Gaussian AR(1) chain with correlation ``exp(-k spacing_m /
    correlation_length_m)`` at k positions apart (0: independent), from ``seed``."""
    rng = np.random.default_rng(int(seed))
    e = rng.standard_normal(n)
    rho = float(np.exp(-spacing_m / correlation_length_m)) if correlation_length_m > 0 else 0.0
    g = np.empty(n)
    g[0] = e[0]
    s = np.sqrt(1.0 - rho * rho)
    for i in range(1, n):
        g[i] = rho * g[i - 1] + s * e[i]
    sigma = np.sqrt(np.log1p(cov * cov))
    return np.exp(sigma * g - sigma * sigma / 2)


@register
@dataclasses.dataclass(frozen=True)
class RandomScatter(Feature):
    """Every pad's stiffness, sleeper's mass or ballast's stiffness (``layer``) times a
    correlated lognormal factor (:func:`correlated_lognormal`)."""

    kind: ClassVar[str] = "random"
    keys: ClassVar[tuple[str, ...]] = ("layer", "coefficient_of_variation",
                                       "correlation_length_m", "seed")
    layer: str = "pad"
    coefficient_of_variation: float = 0.0
    correlation_length_m: float = 0.0
    seed: int = 0

    def factors(self, track) -> np.ndarray:
        return correlated_lognormal(track.n_pads, track.geometry.pad_spacing_m,
                                    self.coefficient_of_variation, self.correlation_length_m,
                                    self.seed)

    def claims(self, track):
        if self.layer not in LAYERS:
            raise self.error("layer", self.layer, "one of " + ", ".join(LAYERS))
        if self.layer != "pad":
            _need_ballast(self, track)
        w = self.where or "features"
        check_number(f"{w}.coefficient_of_variation", self.coefficient_of_variation, low=0.0,
                     high=1.0)
        check_number(f"{w}.correlation_length_m", self.correlation_length_m, low=0.0, high=1e4)
        check_number(f"{w}.seed", self.seed, low=0, high=2 ** 63 - 1, integer=True)
        return [("random " + self.layer, i) for i in range(track.n_pads)]

    def apply(self, layout, track):
        for i, f in enumerate(self.factors(track)):
            f = float(f)
            if self.layer == "pad":
                layout["pads"][i] = _scaled_law(layout["pads"][i], f, 1.0)
            elif self.layer == "sleeper":
                s = layout["supports"][i]
                layout["supports"][i] = dataclasses.replace(
                    s, sleeper_mass_kg=s.sleeper_mass_kg * f)
            else:
                layout["supports"][i] = _scaled_ballast(layout["supports"][i], f, 1.0)


def layout_of(track) -> TrackLayout:
    """The track's per-position properties after its features (validated: positions on the
    track and at pads, no overlaps, every value in its range)."""
    layout: dict[str, list] = {"pads": [track.pad] * track.n_pads,
                               "supports": [track.support] * track.n_pads,
                               "rails": [track.rail] * track.n_elements,
                               "gaps": [None] * track.n_pads, "hinges": []}
    owner: dict[tuple[str, int], Feature] = {}
    for f in track.features:
        if not isinstance(f, Feature):
            raise ConfigError("features", type(f).__name__, "a list of railpad_sim.model.features "
                              "Feature objects (parse_features makes them from dicts)")
        for key in f.claims(track):
            if key in owner:
                first = owner[key]
                raise ConfigError(f"{f.where or 'features'}", f.kind,
                                  f"a feature that does not overlap another: it changes the "
                                  f"{key[0]} at {_claim_x(track, key):g} m, as "
                                  f"{first.where or 'an earlier ' + first.kind} does")
            owner[key] = f
        try:
            f.apply(layout, track)
        except ConfigError as e:
            if e.field.startswith("features"):
                raise
            raise ConfigError(f"{f.where or 'features'}.{e.field.split('.')[-1]}", e.value,
                              e.allowed) from None
    return TrackLayout(tuple(layout["pads"]), tuple(layout["supports"]),
                       tuple(layout["rails"]), tuple(layout["gaps"]),
                       tuple(sorted(layout["hinges"])))


def _claim_x(track, key: tuple[str, int]) -> float:
    """Position (m) of a claim: a pad's, or a rail element's middle (layer ``rail``) or a
    node's (layer ``hinge``)."""
    layer, i = key
    if layer == "rail":
        return float((i + 0.5) * track.geometry.element_length_m)
    if layer == "hinge":
        return float(track.node_x_m[i])
    return float(track.pad_x_m[i])
