"""A vertical multibody vehicle on the one-rail model: car body, bogies, wheelsets, suspensions.

What a vehicle is (data and the assembly of its small dense matrices; the time stepping is
:mod:`railpad_sim.solve.vehicle_wheels`). A vehicle (:class:`Vehicle`) is a car body (bounce,
pitch) on two bogie frames (bounce, pitch), each on two wheelsets (bounce), joined by the
secondary suspension (one linear spring + viscous damper between the body and each bogie centre)
and the primary suspension (one spring + damper between each bogie and each wheelset). Vehicle
files hold the *three-dimensional* vehicle's values (whole masses and pitch inertias, suspension
values per side, as published); :meth:`Vehicle.one_rail` gives the model's: the half of the
vehicle above one rail, so masses and pitch inertias halved (the wheelset's too: its half above
this rail is its unsprung mass here) and each per-side suspension element as given (one per
side is the one above this rail). Static wheel loads are gravity through the suspension.

Coordinates: every dof is downwards positive (as the wheels of
:mod:`railpad_sim.solve.wheels`), measured from the unloaded, unstretched position; a pitch
``theta`` (rad) is positive when the body's leading end (towards +x, the travel direction)
moves down, so a point ``a`` metres ahead of a body's centre moves ``z + a theta``. Per vehicle
the dofs are ``body z, body pitch, bogie 1 z, bogie 1 pitch, bogie 2 z, bogie 2 pitch,
wheelset 1 .. 4 z`` (bogie 1 and wheelset 1 leading). A train (:func:`assemble` of several
vehicles) stacks them block-diagonally; vehicles are not coupled (no coupler forces), only
placed: the centres of consecutive vehicles are the mean of their ``length_m`` apart.

The assembled :class:`VehicleModel` is ``M q'' + C q' + K q = f_g - P^T F`` with ``P`` (wheels x
dofs) selecting the wheelset dofs and ``F`` the contact forces (N, pushing the wheelsets up).
Units: SI (kg, kg m^2, m, N/m, N s/m, N).
"""
from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import eigh

from railpad_sim.errors import ConfigError
from railpad_sim.model.params import ParamGroup, param

#: standard gravity (m/s^2)
GRAVITY_M_S2 = 9.80665
#: the dof names of one vehicle, in order
VEHICLE_DOFS = ("body z", "body pitch", "bogie 1 z", "bogie 1 pitch", "bogie 2 z",
                "bogie 2 pitch", "wheelset 1 z", "wheelset 2 z", "wheelset 3 z", "wheelset 4 z")


@dataclasses.dataclass(frozen=True)
class VehicleParams(ParamGroup):
    """The numbers of a vehicle file: the three-dimensional vehicle as published (whole-vehicle
    masses and pitch inertias; suspension values per side). Defaults: the Manchester benchmark
    passenger vehicle (Iwnicki 1998)."""

    section = "vehicle"

    body_mass_kg: float = param(32000.0, "car body mass (kg)", low=0.0, low_open=True,
                                high=1e6)
    body_pitch_inertia_kg_m2: float = param(1.97e6, "car body pitch inertia about its centre "
                                            "(kg m^2)", low=0.0, low_open=True, high=1e10)
    bogie_mass_kg: float = param(2615.0, "mass of one bogie frame (kg)", low=0.0,
                                 low_open=True, high=1e5)
    bogie_pitch_inertia_kg_m2: float = param(1476.0, "pitch inertia of one bogie frame "
                                             "(kg m^2)", low=0.0, low_open=True, high=1e7)
    wheelset_mass_kg: float = param(1813.0, "mass of one wheelset (kg)", low=0.0,
                                    low_open=True, high=1e5)
    bogie_centre_spacing_m: float = param(19.0, "distance between the two bogie centres (m)",
                                          low=0.0, low_open=True, high=100.0)
    bogie_wheelbase_m: float = param(2.56, "axle spacing within a bogie (m)", low=0.0,
                                     low_open=True, high=20.0)
    length_m: float = param(26.4, "length over buffers or couplers (m): consecutive vehicles' "
                            "centres are the mean of their lengths apart", low=0.0,
                            low_open=True, high=200.0)
    wheel_radius_m: float = param(0.46, "wheel rolling radius (m): the Hertz constant's "
                                  "default", low=0.1, high=1.5)
    primary_stiffness_N_per_m: float = param(1.2e6, "primary vertical stiffness per axlebox "
                                             "(one side of a wheelset) (N/m)", low=0.0,
                                             low_open=True, high=1e11)
    primary_damping_N_s_per_m: float = param(4e3, "primary vertical damping per axlebox "
                                             "(N s/m)", low=0.0, high=1e9)
    secondary_stiffness_N_per_m: float = param(4.3e5, "secondary vertical stiffness per side "
                                               "of a bogie (N/m)", low=0.0, low_open=True,
                                               high=1e11)
    secondary_damping_N_s_per_m: float = param(2e4, "secondary vertical damping per side of a "
                                               "bogie (N s/m)", low=0.0, high=1e9)

    def __post_init__(self):
        super().__post_init__()
        if self.bogie_wheelbase_m >= self.bogie_centre_spacing_m:
            raise ConfigError(self.qualified("bogie_wheelbase_m"), self.bogie_wheelbase_m,
                              f"less than the bogie centre spacing "
                              f"({self.bogie_centre_spacing_m:g} m): the bogies may not overlap")
        span = self.bogie_centre_spacing_m + self.bogie_wheelbase_m
        if self.length_m < span:
            raise ConfigError(self.qualified("length_m"), self.length_m,
                              f">= {span:g} m, the span of the wheelsets (bogie centre spacing "
                              "+ wheelbase)")


#: the keys of a vehicle file besides the numbers: text
TEXT_KEYS = ("name", "source", "notes")


@dataclasses.dataclass(frozen=True)
class OneRail:
    """The half of the vehicle above one rail: the values the model runs on (kg, kg m^2, m, N/m,
    N s/m)."""

    body_mass_kg: float
    body_pitch_inertia_kg_m2: float
    bogie_mass_kg: float
    bogie_pitch_inertia_kg_m2: float
    wheelset_mass_kg: float
    primary_stiffness_N_per_m: float
    primary_damping_N_s_per_m: float
    secondary_stiffness_N_per_m: float
    secondary_damping_N_s_per_m: float
    bogie_centre_spacing_m: float
    bogie_wheelbase_m: float
    length_m: float


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """A named vehicle with its source and its numbers (:class:`VehicleParams`)."""

    name: str
    source: str
    params: VehicleParams = VehicleParams()
    notes: str = ""

    @classmethod
    def from_mapping(cls, doc, where: str = "vehicle") -> Vehicle:
        """From a vehicle file's mapping: every number of :class:`VehicleParams` and the text
        keys ``name`` and ``source`` (``notes`` optional); unknown or missing keys are errors
        naming the key (``where``: the prefix of the messages, e.g. the file)."""
        if not isinstance(doc, Mapping):
            raise ConfigError(where, doc, "a mapping of vehicle keys (name, source, "
                              "body_mass_kg, ...)")
        numbers = [f.name for f in dataclasses.fields(VehicleParams)]
        known = numbers + list(TEXT_KEYS)
        for key in doc:
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=1)
                hint = f"; did you mean {close[0]}?" if close else ""
                raise ConfigError(f"{where}.{key}", doc[key],
                                  f"an unknown key (known: {', '.join(known)}){hint}")
        for key in numbers + ["name", "source"]:
            if key not in doc:
                raise ConfigError(f"{where}.{key}", None, "a value: every key of a vehicle "
                                  "file is required but notes")
        for key in TEXT_KEYS:
            if key in doc and not (isinstance(doc[key], str) and doc[key].strip()):
                raise ConfigError(f"{where}.{key}", doc[key], "a non-empty text")
        try:
            params = VehicleParams(**{k: doc[k] for k in numbers})
        except ConfigError as e:
            raise ConfigError(e.field.replace("vehicle", where, 1), e.value, e.allowed) \
                from None
        return cls(doc["name"].strip(), doc["source"].strip(), params,
                   str(doc.get("notes", "")).strip())

    def one_rail(self) -> OneRail:
        """The one-rail model's values: masses and pitch inertias halved (the wheelset's mass
        too), per-side suspension values as given, distances as given."""
        p = self.params
        return OneRail(p.body_mass_kg / 2, p.body_pitch_inertia_kg_m2 / 2, p.bogie_mass_kg / 2,
                       p.bogie_pitch_inertia_kg_m2 / 2, p.wheelset_mass_kg / 2,
                       p.primary_stiffness_N_per_m, p.primary_damping_N_s_per_m,
                       p.secondary_stiffness_N_per_m, p.secondary_damping_N_s_per_m,
                       p.bogie_centre_spacing_m, p.bogie_wheelbase_m, p.length_m)

    @property
    def weight_on_rail_N(self) -> float:
        """The half of the vehicle's weight that one rail carries (N)."""
        r = self.one_rail()
        return GRAVITY_M_S2 * (r.body_mass_kg + 2 * r.bogie_mass_kg + 4 * r.wheelset_mass_kg)


@dataclasses.dataclass(frozen=True, eq=False)
class VehicleModel:
    """``M q'' + C q' + K q = f_g - P^T F``: dense ``mass``, ``damping``, ``stiffness`` (n x n),
    ``gravity_N`` (n,), ``selection`` P (k x n: wheelset j's displacement is ``P[j] q``),
    ``wheel_offsets_m`` (k,) behind the leading wheelset (0 first, increasing), ``wheel_mass_kg``
    (k,) the unsprung mass of each (``P M P^T``'s diagonal), ``dof_names`` (n,), ``names`` the
    vehicles'."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gravity_N: np.ndarray
    selection: np.ndarray
    wheel_offsets_m: np.ndarray
    dof_names: tuple[str, ...]
    names: tuple[str, ...]

    def __post_init__(self):
        n = self.mass.shape[0]
        for name in ("mass", "damping", "stiffness"):
            a = getattr(self, name)
            if a.shape != (n, n) or not np.allclose(a, a.T, rtol=0, atol=0):
                raise ValueError(f"{name}: a symmetric {n} x {n} matrix")
        k = self.wheel_offsets_m.size
        if self.selection.shape != (k, n) or self.gravity_N.shape != (n,):
            raise ValueError("selection (k x n) and gravity_N (n,) do not fit")
        o = self.wheel_offsets_m
        if k < 1 or o[0] != 0.0 or np.any(np.diff(o) <= 0):
            raise ValueError("wheel_offsets_m: 0 first, then strictly increasing")

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]

    @property
    def n_wheels(self) -> int:
        return self.wheel_offsets_m.size

    @property
    def wheel_mass_kg(self) -> np.ndarray:
        P = self.selection
        return np.einsum("jn,nm,jm->j", P, self.mass, P)

    @property
    def wheel_dofs(self) -> np.ndarray:
        """The dof of each wheelset (P is a selection: one 1 per row)."""
        return np.argmax(self.selection, axis=1)

    @property
    def body_dofs(self) -> np.ndarray:
        """The dofs that are not wheelsets (bodies and bogies), in order."""
        return np.setdiff1d(np.arange(self.n_dofs), self.wheel_dofs)

    # -- statics and modes on a rigid support ------------------------------------------------
    def static_state(self, wheel_displacement_m) -> np.ndarray:
        """``q`` (n,) in static equilibrium with the wheelsets held at ``wheel_displacement_m``
        (k,): ``K_bb q_b = f_b - K_bw y_w``."""
        b, w = self.body_dofs, self.wheel_dofs
        q = np.zeros(self.n_dofs)
        q[w] = wheel_displacement_m
        if b.size:
            K = self.stiffness
            q[b] = np.linalg.solve(K[np.ix_(b, b)], self.gravity_N[b] - K[np.ix_(b, w)] @ q[w])
        return q

    def static_wheel_loads_N(self) -> np.ndarray:
        """Each wheelset's static load on the rail (N, k): the support reaction with the
        wheelsets held at 0, ``f_w - K_wb q_b`` (for a statically determinate vehicle, two
        wheelsets per bogie and two bogies per body, the same on any support)."""
        q = self.static_state(np.zeros(self.n_wheels))
        w = self.wheel_dofs
        return self.gravity_N[w] - self.stiffness[w] @ q

    def rigid_track_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Natural frequencies (Hz, ascending) and mass-normalised mode shapes (columns, over
        :attr:`body_dofs`) with the wheelsets held (a rigid, smooth track): the undamped
        eigenproblem ``K_bb phi = w^2 M_bb phi`` of bodies and bogies."""
        b = self.body_dofs
        if not b.size:
            return np.zeros(0), np.zeros((0, 0))
        w2, phi = eigh(self.stiffness[np.ix_(b, b)], self.mass[np.ix_(b, b)])
        return np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), phi

    @classmethod
    def independent_wheels(cls, mass_kg, loads_N, offsets_m) -> VehicleModel:
        """Wheels with nothing above them, each carrying a prescribed load: the unsprung
        masses of :class:`railpad_sim.solve.wheels.HertzWheels` as a vehicle."""
        o = np.asarray(offsets_m, dtype=float)
        k = o.size
        m = np.broadcast_to(np.asarray(mass_kg, dtype=float), (k,))
        f = np.broadcast_to(np.asarray(loads_N, dtype=float), (k,))
        return cls(np.diag(m), np.zeros((k, k)), np.zeros((k, k)), f.copy(), np.eye(k), o,
                   tuple(f"wheel {j + 1} z" for j in range(k)), ("independent wheels",))


def _spring(K: np.ndarray, k: float, ia: tuple[int, int | None, float],
            ib: tuple[int, int | None, float]) -> None:
    """Add a spring (or damper) ``k`` between point a of one body and point b of another: each
    given as (z dof, pitch dof or None, lever a in m ahead of that body's centre)."""
    g = np.zeros(K.shape[0])
    for sign, (z, th, lever) in ((1.0, ia), (-1.0, ib)):
        g[z] += sign
        if th is not None:
            g[th] += sign * lever
    K += k * np.outer(g, g)


def _one(v: Vehicle, centre_m: float, g: float):
    """One vehicle's M, C, K, gravity, wheel offsets (m behind the train's leading wheelset)
    with its centre ``centre_m`` behind it."""
    r = v.one_rail()
    n = len(VEHICLE_DOFS)
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    lc, lt = r.bogie_centre_spacing_m / 2, r.bogie_wheelbase_m / 2
    M[np.diag_indices(n)] = [r.body_mass_kg, r.body_pitch_inertia_kg_m2,
                             r.bogie_mass_kg, r.bogie_pitch_inertia_kg_m2,
                             r.bogie_mass_kg, r.bogie_pitch_inertia_kg_m2,
                             r.wheelset_mass_kg, r.wheelset_mass_kg, r.wheelset_mass_kg,
                             r.wheelset_mass_kg]
    offsets = []
    for i, a_bogie in enumerate((lc, -lc)):         # bogie 1 leading (ahead of the centre)
        z, th = 2 + 2 * i, 3 + 2 * i
        body, bogie = (0, 1, a_bogie), (z, th, 0.0)
        _spring(K, r.secondary_stiffness_N_per_m, body, bogie)
        _spring(C, r.secondary_damping_N_s_per_m, body, bogie)
        for j, a_ws in enumerate((lt, -lt)):
            ws = 6 + 2 * i + j
            _spring(K, r.primary_stiffness_N_per_m, (z, th, a_ws), (ws, None, 0.0))
            _spring(C, r.primary_damping_N_s_per_m, (z, th, a_ws), (ws, None, 0.0))
            offsets.append(centre_m - a_bogie - a_ws)
    f = g * np.array([r.body_mass_kg, 0.0, r.bogie_mass_kg, 0.0, r.bogie_mass_kg, 0.0]
                     + [r.wheelset_mass_kg] * 4)
    return M, C, K, f, np.array(offsets)


def assemble(vehicles: Vehicle | Sequence[Vehicle], gravity_m_s2: float = GRAVITY_M_S2
             ) -> VehicleModel:
    """The :class:`VehicleModel` of one vehicle or a train (vehicles in running order, the
    first leading; block-diagonal, uncoupled; centres the mean of their lengths apart)."""
    vs = (vehicles,) if isinstance(vehicles, Vehicle) else tuple(vehicles)
    if not vs:
        raise ConfigError("vehicle", (), "at least one vehicle")
    n1 = len(VEHICLE_DOFS)
    n = n1 * len(vs)
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    f = np.zeros(n)
    offsets: list[float] = []
    names: list[str] = []
    wheel_dofs: list[int] = []
    p0 = vs[0].params
    centre = (p0.bogie_centre_spacing_m + p0.bogie_wheelbase_m) / 2
    for i, v in enumerate(vs):
        if i:
            centre += (vs[i - 1].params.length_m + v.params.length_m) / 2
        Mi, Ci, Ki, fi, oi = _one(v, centre, gravity_m_s2)
        s = slice(n1 * i, n1 * (i + 1))
        M[s, s], C[s, s], K[s, s], f[s] = Mi, Ci, Ki, fi
        offsets.extend(oi)
        wheel_dofs.extend(n1 * i + 6 + j for j in range(4))
        names.extend(f"{v.name} #{i + 1} {d}" if len(vs) > 1 else d for d in VEHICLE_DOFS)
    P = np.zeros((len(wheel_dofs), n))
    P[np.arange(len(wheel_dofs)), wheel_dofs] = 1.0
    o = np.array(offsets)
    o = np.round(o - o[0], 9) + 0.0     # to the nanometre: 21.56, not 21.560000000000002
    return VehicleModel(M, C, K, f, P, o, tuple(names), tuple(v.name for v in vs))
