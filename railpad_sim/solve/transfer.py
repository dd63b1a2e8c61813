"""Transfer responses along the rail, in the frequency domain, and the track decay rate.

``transfer``: the response at positions ``x`` (m from the load point, along the rail) to a unit
harmonic load at the load point, for each static load: receptance (m/N), mobility
(``i w H``, m/(s N)) or accelerance (``-w^2 H``, m/(s^2 N)). The mesh is refined by the mesh
rule (:mod:`railpad_sim.solve.mesh`) up to the highest frequency asked.

``decay_rates``: the track decay rate of EN 15461 per one-third-octave band (dB/m):

    DR = 10 log10(e) / sum_n (|A(x_n)|^2 / |A(x_0)|^2) dx_n

with ``A`` the band's accelerance (the narrow-band ``|A|^2`` averaged over
:data:`POINTS_PER_BAND` log-spaced frequencies in the band), ``x_n`` the measurement positions
from the excitation (:data:`POSITIONS_SPANS`, in pad/sleeper spacings), ``dx_n`` the interval
each position stands for (half-way to its neighbours; half the first and the last interval at
the two ends). For a single wave ``|A|^2 ~ exp(-2 beta x)`` the sum is ``1 / (2 beta)`` and
``DR = 8.686 beta``. The excitation is at mid-span between two pads (EN 15461), the track's ends
absorbing (the standard's track is long: no reflection) and only as long as the positions need
(their 66 spans and 2 more each side, whatever ``track.bays`` says: absorbing ends make the
length immaterial), the rest of the track as configured.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from railpad_sim.solve.frequency import fe_response
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.mesh import refine
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig

QUANTITIES = {
    # name: (CSV unit, factor on the receptance as a function of omega)
    "receptance": ("m_per_N", lambda w: 1.0 + 0.0 * w),
    "mobility": ("m_per_s_per_N", lambda w: 1j * w),
    "accelerance": ("m_per_s2_per_N", lambda w: -w * w),
}

#: EN 15461 response positions from the excitation (in pad spacings) as implemented here: every
#: quarter span to 2 spans, every half span to 4, whole spans to 8, then 10, 12, 16, 20, 24,
#: 30, 36, 42, 48, 54 and 66 spans (the standard's own table governs; see the README)
POSITIONS_SPANS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0,
                   6.0, 7.0, 8.0, 10.0, 12.0, 16.0, 20.0, 24.0, 30.0, 36.0, 42.0, 48.0, 54.0,
                   66.0)

#: narrow-band frequencies per one-third-octave band whose |A|^2 is averaged
POINTS_PER_BAND = 8

DB_PER_NEPER_ENERGY = 10.0 / np.log(10.0)      # 4.343 dB


@dataclasses.dataclass(frozen=True)
class TransferTable:
    """Rows of (static load N, position m from the load, frequency Hz, complex response)."""

    quantity: str
    static_load_N: np.ndarray
    x_m: np.ndarray
    frequency_Hz: np.ndarray
    response: np.ndarray
    elements_per_bay: int          # the mesh used (after the mesh rule)

    @property
    def unit(self) -> str:
        return QUANTITIES[self.quantity][0]


def _check_quantity(quantity: str) -> None:
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity = {quantity!r} is not allowed: one of "
                         f"{', '.join(QUANTITIES)}")


def responses(config: TrackConfig, static_load_N: float, frequencies_Hz, x_from_load_m,
              quantity: str = "receptance") -> np.ndarray:
    """Complex response (frequencies, positions) of the configured track (mesh as given)."""
    return _responses(config.model(), config, static_load_N, frequencies_Hz, x_from_load_m,
                      quantity)


def _responses(model, config, static_load_N, frequencies_Hz, x_from_load_m, quantity):
    _check_quantity(quantity)
    x = model.load_x_m + np.asarray(x_from_load_m, dtype=float)
    try:
        ops = model.displacement_operator(x)
    except ValueError:
        half = min(model.load_x_m, model.node_x_m[-1] - model.load_x_m)
        raise ValueError(f"x_m = {list(np.asarray(x_from_load_m, dtype=float))!r} is not "
                         f"allowed: positions from the load within -{half:g} to {half:g} m "
                         "(on the rail)") from None
    lin = linearise(model, solve_static(model, static_load_N, config.newton))
    load = np.zeros(model.n_dofs)
    load[model.load_dof] = 1.0
    f = np.asarray(frequencies_Hz, dtype=float)
    H = fe_response(lin.system, load, ops, f, ends=lin.end_band)
    return H * QUANTITIES[quantity][1](2 * np.pi * f)[:, None]


def transfer(config: TrackConfig, static_loads_N: Sequence[float], frequencies_Hz,
             x_from_load_m: Sequence[float], quantity: str = "receptance",
             progress: Callable[[int, int], None] | None = None) -> TransferTable:
    """The response at ``x_from_load_m`` for every static load and frequency, the mesh refined
    to the highest frequency by :func:`railpad_sim.solve.mesh.refine` (which raises ConfigError
    where it cannot)."""
    _check_quantity(quantity)
    f = np.asarray(frequencies_Hz, dtype=float)
    x = np.asarray(x_from_load_m, dtype=float)
    config = refine(config, float(f.max()))
    loads = np.asarray(static_loads_N, dtype=float)
    rows = []
    model = config.model()
    for i, p0 in enumerate(loads):
        rows.append(_responses(model, config, p0, f, x, quantity))
        if progress:
            progress(i + 1, loads.size)
    R = np.array(rows)                                         # (loads, f, x)
    shape = R.shape
    return TransferTable(
        quantity=quantity,
        static_load_N=np.broadcast_to(loads[:, None, None], shape).ravel(),
        x_m=np.broadcast_to(x[None, None, :], shape).ravel(),
        frequency_Hz=np.broadcast_to(f[None, :, None], shape).ravel(),
        response=R.ravel(), elements_per_bay=config.geometry.elements_per_bay)


def third_octave_bands(low_Hz: float = 100.0, high_Hz: float = 5000.0) -> np.ndarray:
    """Exact centre frequencies ``1000 10^(n/10)`` (Hz) of the one-third-octave bands whose
    nominal centres lie in [low_Hz, high_Hz] (100 Hz ... 5000 Hz: 18 bands)."""
    n = np.arange(int(np.floor(10 * np.log10(low_Hz / 1000.0) - 0.5)),
                  int(np.ceil(10 * np.log10(high_Hz / 1000.0) + 0.5)) + 1)
    fc = 1000.0 * 10.0 ** (n / 10.0)
    keep = (fc >= low_Hz / 10 ** 0.05) & (fc <= high_Hz * 10 ** 0.05)
    return fc[keep]


def nominal_band(fc: float) -> float:
    """The nominal centre (Hz) of the one-third-octave band of exact centre ``fc``."""
    nominal = np.array([1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0])
    decade = 10 ** np.floor(np.log10(fc) + 1e-9)
    m = fc / decade
    return float(decade * nominal[np.argmin(np.abs(np.log(nominal / m)))]) if m < 9.5 \
        else float(decade * 10)


def band_frequencies(fc: np.ndarray, points: int = POINTS_PER_BAND) -> np.ndarray:
    """(bands, points) log-spaced frequencies (Hz) at the centres of ``points`` equal
    log-intervals of each band ``[fc 10^-0.05, fc 10^0.05]``."""
    u = (np.arange(points) + 0.5) / points * 0.1 - 0.05
    return np.asarray(fc)[:, None] * 10.0 ** u[None, :]


def position_weights(x_m: np.ndarray) -> np.ndarray:
    """dx_n (m): half-way to the neighbours; half the first and the last interval at the ends."""
    x = np.asarray(x_m, dtype=float)
    dx = np.empty_like(x)
    dx[0] = (x[1] - x[0]) / 2
    dx[-1] = (x[-1] - x[-2]) / 2
    dx[1:-1] = (x[2:] - x[:-2]) / 2
    return dx


def decay_positions_m(span_m: float,
                      positions_spans: Sequence[float] = POSITIONS_SPANS) -> np.ndarray:
    """The measurement positions (m from the excitation) of :data:`POSITIONS_SPANS` on a track
    of span (pad or sleeper spacing) ``span_m``: the one source of the positions, for the
    frequency-domain decay rate and for the transfer samples a track_node publishes."""
    return np.asarray(positions_spans, dtype=float) * float(span_m)


def band_decay_rates(frequency_Hz, receptance, x_m, band_centres_Hz) -> tuple:
    """EN 15461 decay rates (dB/m) per one-third-octave band from narrow-band transfer
    receptances ``receptance[f, position]`` (m/N, complex or amplitude; positions ``x_m``, the
    first the excitation) at ``frequency_Hz``: each band's ``|A|^2 = w^4 |H|^2`` averaged over
    the frequencies in it (``[fc 10^-0.05, fc 10^0.05)``), then :func:`decay_rate_dB_per_m`.
    Returns ``(decay rates, frequencies per band)``; a band without frequencies is NaN. The
    one band summation of the frequency-domain :func:`decay_rates` and of a recorded sweep."""
    f = np.asarray(frequency_Hz, dtype=float)
    A2 = (2 * np.pi * f[:, None]) ** 4 * np.abs(np.asarray(receptance)) ** 2
    fc = np.asarray(band_centres_Hz, dtype=float)
    out = np.full(fc.size, np.nan)
    counts = np.zeros(fc.size, dtype=int)
    for i, c in enumerate(fc):
        inside = (f >= c * 10 ** -0.05) & (f < c * 10 ** 0.05)
        counts[i] = int(inside.sum())
        if counts[i]:
            out[i] = decay_rate_dB_per_m(np.mean(A2[inside], axis=0), x_m)
    return out, counts


def decay_rate_dB_per_m(A2: np.ndarray, x_m: np.ndarray) -> np.ndarray:
    """EN 15461 sum: ``4.343 / sum_n (A2_n / A2_0) dx_n`` over the last axis of ``A2`` (|A|^2 at
    the positions ``x_m``, the first the excitation)."""
    A2 = np.asarray(A2, dtype=float)
    return DB_PER_NEPER_ENERGY / np.sum(A2 / A2[..., :1] * position_weights(x_m), axis=-1)


@dataclasses.dataclass(frozen=True)
class DecayTable:
    """Decay rate (dB/m) per static load (rows) and band (columns)."""

    static_load_N: np.ndarray
    band_Hz: np.ndarray               # nominal centres
    decay_rate_dB_per_m: np.ndarray   # (loads, bands)
    elements_per_bay: int
    positions_m: np.ndarray


def decay_config(config: TrackConfig, high_Hz: float, span_m: float | None = None
                 ) -> TrackConfig:
    """The track the decay rate is computed on: ``config`` with absorbing ends, the excitation
    at mid-span (``load_offset_m = d / 2``) and the mesh refined by the mesh rule to
    ``high_Hz`` (an even number of elements per bay, so that mid-span is a node)."""
    g = config.geometry
    span = span_m or g.pad_spacing_m
    need = 2 * int(np.ceil((max(POSITIONS_SPANS) * span) / g.pad_spacing_m + 2))   # both sides
    base = dataclasses.replace(config, geometry=dataclasses.replace(
        g, ends="absorbing", load_offset_m=0.0, bays=need,
        elements_per_bay=g.elements_per_bay + (g.elements_per_bay % 2)))
    refined = refine(base, high_Hz, even=True)
    g = refined.geometry
    return dataclasses.replace(refined, geometry=dataclasses.replace(
        g, load_offset_m=g.pad_spacing_m / 2))


def decay_rates(config: TrackConfig, static_loads_N: Sequence[float], low_Hz: float = 100.0,
                high_Hz: float = 5000.0, positions_spans: Sequence[float] = POSITIONS_SPANS,
                progress: Callable[[int, int], None] | None = None,
                span_m: float | None = None) -> DecayTable:
    """EN 15461 decay rates of the configured track per static load and one-third-octave band
    (nominal centres ``low_Hz`` to ``high_Hz``), in the frequency domain. ``span_m``: the span
    the positions are counted in (default the pad spacing; e.g. 0.6 m on a track whose dense
    pads model a continuous foundation)."""
    fc = third_octave_bands(low_Hz, high_Hz)
    fb = band_frequencies(fc)
    cfg = decay_config(config, float(fb.max()), span_m)
    d = cfg.geometry.pad_spacing_m
    x = decay_positions_m(span_m or d, positions_spans)
    loads = np.asarray(static_loads_N, dtype=float)
    out = np.empty((loads.size, fc.size))
    model = cfg.model()
    for i, p0 in enumerate(loads):
        H = _responses(model, cfg, p0, fb.ravel(), x, "receptance")   # (bands * points, positions)
        out[i] = band_decay_rates(fb.ravel(), H, x, fc)[0]
        if progress:
            progress(i + 1, loads.size)
    return DecayTable(static_load_N=loads, band_Hz=np.array([nominal_band(f) for f in fc]),
                      decay_rate_dB_per_m=out, elements_per_bay=cfg.geometry.elements_per_bay,
                      positions_m=x)
