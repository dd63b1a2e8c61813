"""Per-pass statistics of moving wheels (ROS-free): from a pass run in process or recorded.

A recorded pass is the sequence of ``<ns>/wheel_pass/samples`` batches of one ``pass_id``
(layout in :mod:`railpad_sim.io.wire.wheels`), put together in order of arrival
(:func:`assemble_passes`; steps missing between batches are counted, a pass without its final
batch is marked incomplete). :func:`pass_statistics` gives, per pass: peak and RMS contact
force (N, over every wheel and step), the dynamic amplification (peak over the static wheel
load), the losses of contact (contact -> no contact transitions, from the samples: the force
is exactly 0 without contact), and the leading wheel's contact-force spectrum
(:func:`contact_spectrum`) with the sleeper-passing frequency v / d and the spectrum's peak.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.io.report import _pyplot, _save, write_columns
from railpad_sim.io.wire.wheels import CHANNELS, WheelSamples

#: zero padding of the spectrum (a factor on the number of samples): interpolates the peak
#: between the 1 / T bins of a short pass
SPECTRUM_PADDING = 8


def contact_spectrum(dt_s: float, force_N: np.ndarray, padding: int = 1):
    """(frequency Hz, one-sided amplitude N) of a contact-force history sampled every
    ``dt_s``: mean removed, Hann window, zero-padded to ``padding`` times its length (the
    amplitude of a tone between bins is that of the window's main lobe there)."""
    F = np.asarray(force_N, dtype=float)
    if F.size < 8:
        return np.zeros(0), np.zeros(0)
    win = np.hanning(F.size)
    n = padding * F.size
    amp = np.abs(np.fft.rfft((F - F.mean()) * win, n)) * 2 / win.sum()
    return np.fft.rfftfreq(n, dt_s), amp


@dataclasses.dataclass
class RecordedPass:
    """The samples of one pass, rows ``[step, wheel]`` (see :mod:`railpad_sim.io.wire.wheels`)."""

    namespace: str
    pass_id: int
    dt_s: float
    static_load_N: float
    speed_m_s: float
    start_m: float
    pad_spacing_m: float
    steps: np.ndarray
    x_m: np.ndarray
    contact_force_N: np.ndarray
    wheel_displacement_m: np.ndarray
    rail_displacement_m: np.ndarray
    complete: bool               # the final batch was seen
    missing_steps: int           # steps absent between the batches (lost or not recorded)


def assemble_passes(batches) -> list:
    """``[(namespace, WheelSamples), ...]`` in arrival order -> :class:`RecordedPass` per pass.
    A batch starting at step 1 starts a new pass even with a known ``pass_id`` (a restarted
    node counts from 1 again)."""
    groups: dict = {}
    order: list = []
    for ns, b in batches:
        key = (ns, b.pass_id)
        if key not in groups or b.first_step == 1 and groups[key][-1][1]:
            groups[key] = []
            order.append((key, groups[key]))
        groups[key].append([b, False])
        if b.final:
            groups[key][-1][1] = True
    out = []
    for (ns, pid), items in order:
        bs: list[WheelSamples] = [b for b, _ in items]
        expected = bs[0].first_step
        missing = bs[0].first_step - 1
        for b in bs:
            missing += max(0, b.first_step - expected)
            expected = b.first_step + b.n_steps
        cols = {c: np.concatenate([getattr(b, c) for b in bs]) for c in CHANNELS}
        b0 = bs[0]
        out.append(RecordedPass(
            namespace=ns, pass_id=pid, dt_s=b0.dt_s, static_load_N=b0.static_load_N,
            speed_m_s=b0.speed_m_s, start_m=b0.start_m, pad_spacing_m=b0.pad_spacing_m,
            steps=np.concatenate([b.steps for b in bs]), complete=any(f for _, f in items),
            missing_steps=int(missing), **cols))
    return out


@dataclasses.dataclass(frozen=True)
class PassStatistics:
    namespace: str
    pass_id: int
    static_load_N: float
    speed_m_s: float
    n_wheels: int
    steps: int
    distance_m: float
    peak_contact_force_N: float
    rms_contact_force_N: float
    dynamic_amplification: float
    losses_of_contact: int
    sleeper_passing_Hz: float
    spectrum_peak_Hz: float
    complete: bool
    missing_steps: int
    #: per wheel (wheelset), in order: peak and RMS contact force (N), losses of contact
    peak_contact_force_per_wheel_N: tuple
    rms_contact_force_per_wheel_N: tuple
    losses_of_contact_per_wheel: tuple
    spectrum_Hz: np.ndarray = dataclasses.field(repr=False)
    spectrum_N: np.ndarray = dataclasses.field(repr=False)

    def to_json(self) -> dict:
        """Every field but the spectrum arrays (:data:`SPECTRUM_FIELDS`); NaN as None."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name not in SPECTRUM_FIELDS}
        out["namespace"] = self.namespace or "/"
        return {k: _num(v) if isinstance(v, float) else
                [_num(x) if isinstance(x, float) else x for x in v] if isinstance(v, tuple)
                else v for k, v in out.items()}


#: the fields of :class:`PassStatistics` left out of its JSON
SPECTRUM_FIELDS = ("spectrum_Hz", "spectrum_N")


def _num(x):
    return float(x) if math.isfinite(x) else None


def pass_statistics(p: RecordedPass) -> PassStatistics:
    """Statistics of one pass (see the module docstring). The spectrum is the leading
    wheel's, over the whole pass, zero-padded :data:`SPECTRUM_PADDING` times; its peak is
    searched above 2 / T (T the pass's duration: below lie the window's main lobe around 0 and
    the slow drift of the static deflection)."""
    F = p.contact_force_N
    n = F.shape[0]
    P = p.static_load_N
    peak = float(F.max()) if n else math.nan
    rms = float(np.sqrt(np.mean(F * F))) if n else math.nan
    contact = F > 0
    # a pass starts in contact (the static equilibrium), so row -1 is "in contact"
    was = np.vstack([np.ones((1, F.shape[1]), dtype=bool), contact[:-1]]) if n else contact
    lost = np.sum(was & ~contact, axis=0)
    losses = int(lost.sum())
    f, a = contact_spectrum(p.dt_s, F[:, 0] if n else F, SPECTRUM_PADDING)
    fpk = math.nan
    if f.size > 2 and n:
        keep = f > 2.0 / (n * p.dt_s)
        if keep.any():
            fpk = float(f[keep][np.argmax(a[keep])])
    dist = float(p.x_m[-1, 0] - p.start_m) if n else 0.0
    return PassStatistics(
        namespace=p.namespace, pass_id=p.pass_id, static_load_N=P, speed_m_s=p.speed_m_s,
        n_wheels=int(F.shape[1]), steps=n, distance_m=dist, peak_contact_force_N=peak,
        rms_contact_force_N=rms, dynamic_amplification=peak / P if P > 0 else math.nan,
        losses_of_contact=losses, sleeper_passing_Hz=p.speed_m_s / p.pad_spacing_m,
        spectrum_peak_Hz=fpk, complete=p.complete, missing_steps=p.missing_steps,
        peak_contact_force_per_wheel_N=tuple(float(x) for x in F.max(axis=0)) if n else
        (math.nan,) * F.shape[1],
        rms_contact_force_per_wheel_N=tuple(float(x) for x in np.sqrt(np.mean(F * F, axis=0)))
        if n else (math.nan,) * F.shape[1],
        losses_of_contact_per_wheel=tuple(int(x) for x in lost) if n else (0,) * F.shape[1],
        spectrum_Hz=f, spectrum_N=a)


class PassStream:
    """The passes of a recording, batch by batch in arrival order (:meth:`add`): a pass's
    batches are kept until its final batch, then only its :class:`PassStatistics`, so memory
    holds the passes in progress, not the recording. A batch of a finished pass's
    ``(namespace, pass_id)`` starts a new pass if it starts at step 1 (a restarted node counts
    from 1 again, as :func:`assemble_passes` has it) and is counted as late otherwise."""

    def __init__(self):
        self._open: dict = {}       # (namespace, pass_id) -> (order, [WheelSamples])
        self._done: list = []       # (order, PassStatistics)
        self._finished: set = set()     # keys whose final batch went by
        self._order = 0
        self.late = 0               #: batches after their pass's final one, left out
        self.most_open_batches = 0  #: the most batches held at once (memory)

    def add(self, namespace: str, batch: WheelSamples) -> None:
        key = (namespace, batch.pass_id)
        item = self._open.get(key)
        if item is None:
            if key in self._finished and batch.first_step != 1:
                self.late += 1
                return
            self._finished.discard(key)
            batches: list[WheelSamples] = []
            item = self._open[key] = (self._order, batches)
            self._order += 1
        item[1].append(batch)
        self.most_open_batches = max(self.most_open_batches,
                                     sum(len(b) for _, b in self._open.values()))
        if batch.final:
            self._close(key)

    def _close(self, key) -> None:
        order, batches = self._open.pop(key)
        self._finished.add(key)
        (p,) = assemble_passes([(key[0], b) for b in batches])
        self._done.append((order, pass_statistics(p)))

    def statistics(self, warnings: list) -> list:
        """:class:`PassStatistics` of every pass (in the order their first batches came; a
        pass without its final batch closed as it stands); missing steps, passes without
        their final batch and late batches are added to ``warnings``."""
        for key in list(self._open):
            self._close(key)
        stats = [st for _, st in sorted(self._done, key=lambda item: item[0])]
        for st in stats:
            what = f"{st.namespace or '/'}: wheel pass {st.pass_id}"
            if st.missing_steps:
                warnings.append(f"{what}: {st.missing_steps} step(s) missing")
            if not st.complete:
                warnings.append(f"{what}: no final batch (the pass did not end in the "
                                "recording)")
        if self.late:
            warnings.append(f"{self.late} wheel-pass batch(es) after their pass's final batch "
                            "left out")
        return stats


def pass_statistics_of(batches, warnings: list) -> list:
    """:class:`PassStatistics` of every pass in ``[(namespace, WheelSamples), ...]`` (arrival
    order, as read from a recording) through a :class:`PassStream`."""
    stream = PassStream()
    for ns, b in batches:
        stream.add(ns, b)
    return stream.statistics(warnings)


def format_passes(stats: list) -> list:
    """Text lines of a table of passes."""
    if not stats:
        return []
    lines = ["wheel passes (from the recorded contact forces):",
             f"  {'ns':<10} {'pass':>4} {'P (kN)':>8} {'v (m/s)':>8} {'wheels':>6} "
             f"{'dist (m)':>8} {'peak (kN)':>9} {'RMS (kN)':>9} {'DAF':>7} {'losses':>6} "
             f"{'v/d (Hz)':>8} {'peak Hz':>8}"]
    for s in stats:
        lines.append(
            f"  {s.namespace or '/':<10} {s.pass_id:4d} {s.static_load_N / 1e3:8g} "
            f"{s.speed_m_s:8.4g} {s.n_wheels:6d} {s.distance_m:8.3f} "
            f"{s.peak_contact_force_N / 1e3:9.3f} {s.rms_contact_force_N / 1e3:9.3f} "
            f"{s.dynamic_amplification:7.4f} {s.losses_of_contact:6d} "
            f"{s.sleeper_passing_Hz:8.2f} {s.spectrum_peak_Hz:8.2f}"
            + ("" if s.complete else "  (incomplete)"))
        if s.n_wheels > 1:      # per wheel (wheelset): peak / RMS (kN), losses
            lines.append("      per wheel, peak/RMS kN (losses): " + ", ".join(
                f"{pk / 1e3:.3f}/{rm / 1e3:.3f} ({lo})" for pk, rm, lo in zip(
                    s.peak_contact_force_per_wheel_N, s.rms_contact_force_per_wheel_N,
                    s.losses_of_contact_per_wheel)))
    return lines


def plot_passes(path: str, stats: list, passes: list | None = None) -> None:
    """Contact-force spectra of the passes (leading wheel), each with its v / d marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(8, 4.5))
    top = 0.0
    for s in stats:
        if s.spectrum_Hz.size < 3:
            continue
        line, = ax.semilogy(s.spectrum_Hz[1:], np.maximum(s.spectrum_N[1:], 1e-3),
                            label=f"pass {s.pass_id}: {s.static_load_N / 1e3:g} kN, "
                                  f"{s.speed_m_s:g} m/s")
        ax.axvline(s.sleeper_passing_Hz, color=line.get_color(), ls="--", lw=0.8)
        top = max(top, s.sleeper_passing_Hz)
    ax.set_xlim(0, 5 * top if top > 0 else None)
    ax.set_xlabel("frequency (Hz); dashed: sleeper passing v/d")
    ax.set_ylabel("contact force, leading wheel (N)")
    ax.legend(loc="best", fontsize="small")
    _save(fig, path)


#: the columns of a speed sweep's table and CSV (the fields of its pass results)
SPEED_COLUMNS = ("static_load_N", "speed_m_s", "peak_contact_force_N", "rms_contact_force_N",
                 "dynamic_amplification", "losses_of_contact", "sleeper_passing_Hz",
                 "spectrum_peak_Hz")


def speed_rows(rows) -> list:
    """One row per (static load, speed) of ``rows`` (mappings with :data:`SPEED_COLUMNS`, e.g.
    pass results or :meth:`PassStatistics.to_json` of complete passes), the last of each pair
    kept (a point run again), sorted by static load then speed."""
    out: dict = {}
    for r in rows:
        out[(r["static_load_N"], r["speed_m_s"])] = r
    return [out[k] for k in sorted(out)]


def format_speed_table(rows, title: str = "speed sweep") -> list:
    """Text lines of the table over speeds (:func:`speed_rows`), one block per static load."""
    rows = speed_rows(rows)
    if not rows:
        return []
    lines = [f"{title}: peak and RMS contact force and dynamic amplification over speed",
             f"  {'P (kN)':>8} {'v (m/s)':>8} {'v (km/h)':>8} {'peak (kN)':>9} {'RMS (kN)':>9} "
             f"{'DAF':>7} {'losses':>6} {'v/d (Hz)':>8} {'peak Hz':>8}"]
    for r in rows:
        num = {k: (math.nan if r[k] is None else float(r[k])) for k in SPEED_COLUMNS}
        lines.append(
            f"  {num['static_load_N'] / 1e3:8g} {num['speed_m_s']:8.4g} "
            f"{num['speed_m_s'] * 3.6:8.4g} {num['peak_contact_force_N'] / 1e3:9.3f} "
            f"{num['rms_contact_force_N'] / 1e3:9.3f} {num['dynamic_amplification']:7.4f} "
            f"{int(num['losses_of_contact']):6d} {num['sleeper_passing_Hz']:8.2f} "
            f"{num['spectrum_peak_Hz']:8.2f}")
    return lines


def write_speed_csv(path: str, rows) -> None:
    """The table over speeds as a CSV (:data:`SPEED_COLUMNS`, full precision)."""
    rows = speed_rows(rows)
    write_columns(path, SPEED_COLUMNS, [[math.nan if r[k] is None else r[k] for r in rows]
                                        for k in SPEED_COLUMNS])


def plot_speed_sweep(path: str, rows, title: str = "speed sweep (sweep_node)") -> None:
    """Dynamic amplification (peak / static load) against speed, one line per static load."""
    plt = _pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(7, 4.5))
    by_load: dict = {}
    for r in speed_rows(rows):
        by_load.setdefault(r["static_load_N"], []).append(r)
    for p, rs in by_load.items():
        ax.plot([r["speed_m_s"] for r in rs], [r["dynamic_amplification"] for r in rs], "o-",
                label=f"{p / 1e3:g} kN")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("dynamic amplification, peak / static load")
    ax.set_title(title)
    ax.legend(loc="best", fontsize="small", title="static wheel load")
    _save(fig, path)
