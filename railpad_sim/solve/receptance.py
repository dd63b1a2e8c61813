"""Load-point receptance against frequency, per static load, by any of the three methods.

``frequency``: direct solve of the linearised FE model; ``time``: the Bathe stepper run to steady
state, the frequencies of each octave advanced together as columns of one batch; ``ftm``: the
infinite beam on a continuous foundation of unloaded pads (only meaningful at zero static load,
where it is the paper's validation reference).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from railpad_sim.solve.frequency import (
    continuous_beam_receptance,
    fe_receptance,
    smeared_foundation,
)
from railpad_sim.solve.harmonics import steady_response
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import ReceptanceView, SettlingCriteria, batched_steady_state
from railpad_sim.solve.track_config import TrackConfig

METHODS = ("frequency", "time", "ftm")


def octave_groups(frequencies_Hz, steps_per_period: int):
    """Split frequencies into octaves ``(f_max / 2, f_max]``, each advanced as one batch at
    ``dt = 1 / (steps_per_period f_max)``: every column gets at least ``steps_per_period`` steps
    per period, at most twice that. Yields (indices into frequencies_Hz, dt_s)."""
    f = np.asarray(frequencies_Hz, dtype=float)
    order = list(np.argsort(-f, kind="stable"))
    while order:
        top = f[order[0]]
        cols = [j for j in order if f[j] > top / 2]
        order = order[len(cols):]
        yield np.array(cols), 1.0 / (steps_per_period * top)


@dataclasses.dataclass(frozen=True)
class ReceptanceTable(ReceptanceView):
    """Rows of (static load N, frequency Hz, complex receptance m/N); ``settled`` per row is
    False only for time-domain points that hit ``max_periods`` before the tolerance."""

    static_load_N: np.ndarray
    frequency_Hz: np.ndarray
    receptance_m_per_N: np.ndarray
    settled: np.ndarray


#: numbers as a sequence or a 1-D array
Values = Sequence[float] | np.ndarray


def compute(config: TrackConfig, static_loads_N: Values, frequencies_Hz: Values,
            method: str = "frequency", settling: SettlingCriteria = SettlingCriteria(),
            progress: Callable[[int, int], None] | None = None) -> ReceptanceTable:
    """Receptance for every (static load, frequency); ``progress(done, total)`` after each point.

    The mesh is the configured one: ``railpad-sim receptance`` refines it first by the mesh
    rule (:func:`railpad_sim.solve.mesh.refine`), Python callers may do the same.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: one of {', '.join(METHODS)}")
    loads = np.asarray(static_loads_N, dtype=float)
    freqs = np.asarray(frequencies_Hz, dtype=float)
    if method == "ftm" and np.any(loads != 0.0):
        raise ValueError("method = 'ftm' is not allowed with a static load other than 0: the "
                         "continuous-beam reference has uniform, unloaded pads")
    model = config.model()
    total, done = loads.size * freqs.size, 0
    H = np.empty((loads.size, freqs.size), dtype=complex)
    settled = np.ones((loads.size, freqs.size), dtype=bool)
    for i, p0 in enumerate(loads):
        if method == "ftm":
            k, c = smeared_foundation(config.pad, config.geometry.pad_spacing_m)
            H[i] = continuous_beam_receptance(config.rail, k, c, freqs)
        else:
            lin = linearise(model, solve_static(model, p0, config.newton))
            if method == "frequency":
                H[i] = fe_receptance(lin.system, lin.load_dof, freqs, ends=lin.end_band)
            else:
                for cols, dt in octave_groups(freqs, settling.steps_per_period):
                    for j, ss in zip(cols, batched_steady_state(lin, freqs[cols], dt, settling)):
                        H[i, j], settled[i, j] = ss.receptance_m_per_N, ss.settled
                    done += len(cols)
                    if progress:
                        progress(done, total)
                continue
        done += freqs.size
        if progress:
            progress(done, total)
    return ReceptanceTable(static_load_N=np.repeat(loads, freqs.size),
                           frequency_Hz=np.tile(freqs, loads.size),
                           receptance_m_per_N=H.ravel(), settled=settled.ravel())


@dataclasses.dataclass(frozen=True)
class NonlinearReceptanceTable(ReceptanceView):
    """Rows of (static load N, amplitude N, frequency Hz, complex receptance of the fundamental
    m/N, 2nd and 3rd harmonic ratios, settled, pad separations) of the nonlinear time method."""

    static_load_N: np.ndarray
    amplitude_N: np.ndarray
    frequency_Hz: np.ndarray
    receptance_m_per_N: np.ndarray
    harmonic2_ratio: np.ndarray
    harmonic3_ratio: np.ndarray
    settled: np.ndarray
    separations: np.ndarray
    extrapolation: tuple = ()    # per row: where the pad law left its fitted range, or None


def compute_nonlinear(config: TrackConfig, static_loads_N: Values,
                      amplitudes_N: Values, frequencies_Hz: Values,
                      settling: SettlingCriteria = SettlingCriteria(),
                      progress: Callable[[int, int], None] | None = None
                      ) -> NonlinearReceptanceTable:
    """The nonlinear track stepped to its steady response for every (P0, P1, f)
    (:func:`railpad_sim.solve.harmonics.steady_response`); ``progress(done, total)`` after each."""
    rows = [(p0, p1, f) for p0 in static_loads_N for p1 in amplitudes_N for f in frequencies_Hz]
    out = []
    for i, (p0, p1, f) in enumerate(rows):
        out.append(steady_response(config, p0, p1, f, settling))
        if progress:
            progress(i + 1, len(rows))

    def col(name, dtype=float):
        return np.array([getattr(r, name) for r in out], dtype=dtype)
    ratios = np.array([r.harmonic_ratios for r in out]).reshape(-1, 2)
    return NonlinearReceptanceTable(
        static_load_N=col("static_load_N"), amplitude_N=col("amplitude_N"),
        frequency_Hz=col("frequency_Hz"), receptance_m_per_N=col("receptance_m_per_N", complex),
        harmonic2_ratio=ratios[:, 0], harmonic3_ratio=ratios[:, 1], settled=col("settled", bool),
        separations=col("separations", int), extrapolation=tuple(r.extrapolation for r in out))
