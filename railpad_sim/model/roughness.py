"""Rail roughness (and wheel flats) under each wheel: the height ``r`` (m, positive up) the
contact sees.

A profile is a callable ``profile(x, t) -> r``: ``x`` (k,) the wheels' rail positions (m from the
left end, wheel j at index j), ``t`` (s), ``r`` (k,) in m. The kinds here also take ``x`` (m, k)
with ``t`` (m,), many times at once (:func:`table`). Kinds:

- :class:`Smooth`: none.
- :class:`Sinusoid`: ``a sin(2 pi x / lambda)``.
- :class:`Dip`: one rail defect, a cosine dip ``-(d/2) (1 - cos(2 pi (x - x0) / l))`` of depth d
  and length l from ``x0``.
- :class:`WheelFlat`: the same cosine shape (the common "rounded flat" model; a fresh flat's
  sharp edges are not modelled) on one wheel, met once per wheel revolution (every
  ``2 pi R_w`` of travel), first at ``x0``.
- :class:`JointDip`: a dipped rail joint, two straight lines meeting at the joint ``x_j``:
  ``-alpha (h - |x - x_j|)`` within ``h`` of it (each rail end sloping down by ``alpha`` towards
  the joint: a kink of ``2 alpha`` at the joint, of ``alpha`` at each end of the dip), 0 beyond.
- :class:`Combined`: the sum of profiles (a pass's own and the track's joints).
- :class:`RandomRoughness`: a profile from a one-third octave band spectrum of wavelength,
  levels ``L = 20 lg(r_rms / 1 um)`` per band (base-ten bands, centres ``10^(-n/10)`` m), as a
  sum of sinusoids: ``components_per_band`` wavelengths spread evenly in log-wavelength over each
  band, amplitudes ``sqrt(2 / n) r_rms`` (so each band carries its RMS), phases uniform from
  ``seed`` (repeatable). The EN ISO 3095:2013 limit spectrum ships as
  ``data/iso3095_rail_roughness_limit.csv`` (:func:`iso3095_limit`).

The contact patch's filtering of short wavelengths (about 10 mm patch length) is not modelled:
the contact is a point.
"""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from railpad_sim.errors import ConfigError

R0_M = 1e-6          # reference roughness, 1 um
#: largest roughness amplitude, dip or flat depth and band RMS (m): 0.1 m is far beyond any
#: rail or wheel defect (mm) and keeps the contact forces finite
MAX_HEIGHT_M = 0.1
#: wavelengths and defect lengths (m): 1 mm (below the contact patch) to 1 km
LENGTH_RANGE_M = (1e-3, 1e3)
#: defect and flat positions (m from the rail's left end), as a wheel command's start_m
MAX_POSITION_M = 1e6
ISO3095_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data",
                            "iso3095_rail_roughness_limit.csv")


class Smooth:
    def __call__(self, x, t):
        return np.zeros(np.shape(x))

    describe = "smooth"


@dataclasses.dataclass(frozen=True)
class Sinusoid:
    wavelength_m: float
    amplitude_m: float

    def __post_init__(self):
        _length("--roughness sine wavelength_m", self.wavelength_m)
        _height("--roughness sine amplitude_m", self.amplitude_m, signed=True)

    def __call__(self, x, t):
        return self.amplitude_m * np.sin(2 * np.pi * np.asarray(x) / self.wavelength_m)

    @property
    def describe(self):
        return f"sine {self.wavelength_m * 1e3:g} mm x {self.amplitude_m * 1e6:g} um"


def _cosine_dip(s, depth, length):
    inside = (s >= 0) & (s <= length)
    return np.where(inside, -0.5 * depth * (1 - np.cos(2 * np.pi * s / length)), 0.0)


@dataclasses.dataclass(frozen=True)
class Dip:
    depth_m: float
    length_m: float
    position_m: float

    def __post_init__(self):
        _height("--roughness dip depth_m", self.depth_m)
        _length("--roughness dip length_m", self.length_m)
        _position("--roughness dip position_m", self.position_m)

    def __call__(self, x, t):
        return _cosine_dip(np.asarray(x) - self.position_m, self.depth_m, self.length_m)

    @property
    def describe(self):
        return f"dip {self.depth_m * 1e3:g} mm deep, {self.length_m * 1e3:g} mm long at " \
               f"{self.position_m:g} m"


@dataclasses.dataclass(frozen=True)
class WheelFlat:
    depth_m: float
    length_m: float
    position_m: float               # rail position of the flat's first impact (m)
    wheel: int = 0                  # which wheel has the flat
    circumference_m: float = 2 * math.pi * 0.46

    def __post_init__(self):
        _height("--roughness flat depth_m", self.depth_m)
        _length("--roughness flat length_m", self.length_m)
        _position("--roughness flat position_m", self.position_m)
        if self.length_m >= self.circumference_m:
            raise ConfigError("--roughness flat length_m", self.length_m,
                              f"shorter than the wheel circumference {self.circumference_m:g} m")

    def __call__(self, x, t):
        x = np.asarray(x, dtype=float)
        out = np.zeros(x.shape)
        if self.wheel < x.shape[-1]:
            s = x[..., self.wheel] - self.position_m
            out[..., self.wheel] = np.where(s >= 0, _cosine_dip(s % self.circumference_m,
                                                                self.depth_m, self.length_m), 0.0)
        return out

    @property
    def describe(self):
        return f"wheel flat {self.depth_m * 1e3:g} mm deep, {self.length_m * 1e3:g} mm long"


@dataclasses.dataclass(frozen=True)
class JointDip:
    """A dipped joint at ``position_m`` (m): each rail end slopes ``angle_rad`` (alpha, rad)
    down towards it over ``half_length_m`` (h, m); depth ``alpha h`` at the joint."""

    angle_rad: float
    half_length_m: float
    position_m: float

    def __call__(self, x, t):
        s = np.abs(np.asarray(x, dtype=float) - self.position_m)
        return np.where(s < self.half_length_m, -self.angle_rad * (self.half_length_m - s), 0.0)

    @property
    def describe(self):
        return f"joint dip 2 alpha = {2 * self.angle_rad * 1e3:g} mrad over +-" \
               f"{self.half_length_m:g} m at {self.position_m:g} m"


@dataclasses.dataclass(frozen=True)
class Combined:
    """The sum of ``parts`` (profiles)."""

    parts: tuple

    def __call__(self, x, t):
        return sum((p(x, t) for p in self.parts), np.zeros(np.shape(x)))

    @property
    def describe(self):
        return " + ".join(getattr(p, "describe", type(p).__name__) for p in self.parts)


def combine(*profiles):
    """One profile of ``profiles`` (None and :class:`Smooth` left out; Smooth if none)."""
    parts: list = []
    for p in profiles:
        if isinstance(p, Combined):
            parts.extend(p.parts)
        elif p is not None and not isinstance(p, Smooth):
            parts.append(p)
    if not parts:
        return Smooth()
    return parts[0] if len(parts) == 1 else Combined(tuple(parts))


class RandomRoughness:
    """A sum of sinusoids from a one-third octave spectrum (see the module docstring)."""

    def __init__(self, wavelengths_m, levels_dB, seed: int = 0, components_per_band: int = 8,
                 name: str = "spectrum"):
        lam, lev = check_spectrum(wavelengths_m, levels_dB, name)
        if not (isinstance(components_per_band, int) and 1 <= components_per_band <= 1000):
            raise ConfigError("--roughness components_per_band", components_per_band,
                              "an integer 1 to 1000")
        top = R0_M * 10.0 ** (float(np.max(lev)) / 20.0)
        if top > MAX_HEIGHT_M:
            raise ConfigError(f"roughness {name} level_dB", float(np.max(lev)),
                              f"at most {20 * math.log10(MAX_HEIGHT_M / R0_M):g} dB re 1 um "
                              f"({MAX_HEIGHT_M:g} m RMS), offset included")
        rng = np.random.default_rng(seed)
        n = components_per_band
        bands = np.round(-10 * np.log10(lam))
        frac = (np.arange(n) + 0.5) / n - 0.5           # -0.5..0.5 of a band
        exps = -(bands[:, None] + frac[None, :]) / 10    # log10 wavelength
        self.wavelengths_m = (10.0 ** exps).ravel()
        rms = R0_M * 10.0 ** (lev / 20.0)
        self.amplitudes_m = np.repeat(rms * math.sqrt(2.0 / n), n)
        self.phases = rng.uniform(0, 2 * np.pi, self.wavelengths_m.size)
        self.k = 2 * np.pi / self.wavelengths_m
        self.band_wavelengths_m, self.levels_dB, self.seed, self.name = lam, lev, seed, name

    def __call__(self, x, t):
        x = np.asarray(x, dtype=float)
        return np.sin(x[..., None] * self.k + self.phases) @ self.amplitudes_m

    def limited_to(self, shortest_m: float) -> RandomRoughness:
        """The same profile without the components shorter than ``shortest_m`` (m)."""
        keep = self.wavelengths_m >= shortest_m
        out = object.__new__(RandomRoughness)
        out.__dict__.update(self.__dict__)
        out.wavelengths_m, out.amplitudes_m = self.wavelengths_m[keep], self.amplitudes_m[keep]
        out.phases, out.k = self.phases[keep], self.k[keep]
        return out

    @property
    def describe(self):
        return f"random from {self.name} (seed {self.seed})"


def table(profile, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``profile`` at positions ``x`` (m, k) and times ``t`` (m,): (m, k) m, row i as
    ``profile(x[i], t[i])`` (the kinds here in one call, any other callable row by row)."""
    if isinstance(profile, Combined):
        return sum((table(p, x, t) for p in profile.parts), np.zeros(x.shape))
    if isinstance(profile, (Smooth, Sinusoid, Dip, WheelFlat, RandomRoughness, JointDip)):
        return np.asarray(profile(x, t), dtype=float).reshape(x.shape)
    return np.array([np.asarray(profile(xi, ti), dtype=float) for xi, ti in zip(x, t)]
                    ).reshape(x.shape)


def check_spectrum(wavelengths_m, levels_dB, name: str = "spectrum"):
    """Validated (wavelengths, levels) of a one-third octave spectrum, longest first: base-ten
    band centres, no band missing between the longest and the shortest, finite levels."""
    lam = np.asarray(wavelengths_m, dtype=float)
    lev = np.asarray(levels_dB, dtype=float)
    if lam.ndim != 1 or lam.size < 1 or lam.size != lev.size:
        raise ConfigError(f"roughness {name}", (lam.size, lev.size),
                          "equal numbers (>= 1) of band wavelengths (m) and levels (dB re 1 um)")
    if np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ConfigError(f"roughness {name} wavelength_m", lam.tolist(), "finite numbers > 0 m")
    if np.any(~np.isfinite(lev)) or np.any(np.abs(lev) > 200):
        raise ConfigError(f"roughness {name} level_dB", lev.tolist(),
                          "finite levels, -200 to 200 dB re 1 um")
    exact = -10 * np.log10(lam)
    bands = np.round(exact)
    off = np.abs(exact - bands) > 0.06
    if off.any():
        raise ConfigError(f"roughness {name} wavelength_m", float(lam[off][0]),
                          "a one-third octave band centre wavelength (10^(-n/10) m, nominal "
                          "values such as 0.0315 allowed)")
    order = np.argsort(bands)
    bands, lam, lev = bands[order], lam[order], lev[order]
    steps = np.diff(bands)
    if np.any(steps == 0):
        raise ConfigError(f"roughness {name} wavelength_m", float(lam[1:][steps == 0][0]),
                          "each band once")
    if np.any(steps > 1):
        j = int(np.flatnonzero(steps > 1)[0])
        missing = [10 ** (-b / 10) for b in range(int(bands[j]) + 1, int(bands[j + 1]))]
        raise ConfigError(f"roughness {name} bands", [float(f"{m:.4g}") for m in missing],
                          f"present: contiguous one-third octave bands from "
                          f"{lam[0]:g} to {lam[-1]:g} m (these are missing)")
    return lam, lev


def read_spectrum(path: str):
    """(wavelengths m, levels dB re 1 um) from a CSV ``wavelength_m,level_dB`` (# comments)."""
    try:
        with open(path) as fh:
            rows = [line.strip() for line in fh if line.strip() and not line.startswith("#")]
    except OSError as exc:
        raise ConfigError("--roughness spectrum file", path,
                          f"a readable CSV ({exc.strerror})") from None
    if rows and not rows[0][0].isdigit() and rows[0][0] not in "+-.":
        rows = rows[1:]
    try:
        data = np.array([[float(v) for v in r.split(",")[:2]] for r in rows])
    except ValueError:
        raise ConfigError("--roughness spectrum file", path,
                          "rows of 'wavelength_m,level_dB' numbers") from None
    if data.ndim != 2 or data.shape[1] != 2:
        raise ConfigError("--roughness spectrum file", path,
                          "rows of 'wavelength_m,level_dB' numbers")
    return data[:, 0], data[:, 1]


def iso3095_limit():
    """The EN ISO 3095:2013 rail roughness limit: (wavelengths m, levels dB re 1 um)."""
    return read_spectrum(ISO3095_FILE)


def parse(spec: str, wheel_radius_m: float = 0.46):
    """A profile from a command-line spec (see ``railpad-sim pass --help``)."""
    parts = spec.split(":")
    kind, args = parts[0], parts[1:]

    def numbers(names, minimum):
        if not minimum <= len(args) <= len(names):
            raise ConfigError("--roughness", spec, f"{kind}:" + ":".join(names)
                              + (f" (the last {len(names) - minimum} optional)"
                                 if len(names) > minimum else ""))
        try:
            return [float(a) for a in args]
        except ValueError:
            raise ConfigError("--roughness", spec, f"numbers in {kind}:"
                              + ":".join(names)) from None

    if kind == "none":
        numbers([], 0)
        return Smooth()
    if kind == "sine":
        lam, a = numbers(["WAVELENGTH_M", "AMPLITUDE_M"], 2)
        return Sinusoid(lam, a)
    if kind == "dip":
        return Dip(*numbers(["DEPTH_M", "LENGTH_M", "POSITION_M"], 3))
    if kind == "flat":
        v = numbers(["DEPTH_M", "LENGTH_M", "POSITION_M", "WHEEL"], 3)
        wheel = int(v[3]) if len(v) > 3 else 0
        if len(v) > 3 and (v[3] != wheel or wheel < 0):
            raise ConfigError("--roughness flat WHEEL", v[3], "a wheel index >= 0")
        return WheelFlat(v[0], v[1], v[2], wheel, 2 * math.pi * wheel_radius_m)
    if kind == "random":
        if not 1 <= len(args) <= 3:
            raise ConfigError("--roughness", spec, "random:iso3095|CSV_PATH[:SEED[:OFFSET_DB]]")
        source = args[0]
        try:
            seed = int(args[1]) if len(args) > 1 else 0
            offset = float(args[2]) if len(args) > 2 else 0.0
        except ValueError:
            raise ConfigError("--roughness", spec, "random:SOURCE:SEED (an integer)"
                              ":OFFSET_DB (a number)") from None
        lam, lev = iso3095_limit() if source == "iso3095" else read_spectrum(source)
        return RandomRoughness(lam, lev + offset, seed,
                               name="EN ISO 3095 limit" if source == "iso3095" else source)
    raise ConfigError("--roughness", spec, "none, sine:..., dip:..., flat:... or random:...")


def _height(name, value, signed=False):
    """A height (m): > 0 (``signed``: any sign) and at most MAX_HEIGHT_M in size."""
    ok = math.isfinite(value) and abs(value) <= MAX_HEIGHT_M and (signed or value > 0)
    if not ok:
        raise ConfigError(name, value, f"{-MAX_HEIGHT_M if signed else 0:g} "
                          f"{'<=' if signed else '<'} value <= {MAX_HEIGHT_M:g} m")


def _length(name, value):
    low, high = LENGTH_RANGE_M
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(name, value, f"{low:g} to {high:g} m")


def _position(name, value):
    if not (math.isfinite(value) and abs(value) <= MAX_POSITION_M):
        raise ConfigError(name, value, f"-{MAX_POSITION_M:g} to {MAX_POSITION_M:g} m")
