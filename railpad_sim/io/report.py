"""Receptance tables to CSV and to a Figure 4/5 style plot (amplitude dB re 1 m/N, phase).

The receptance plot (:func:`plot`, built by :func:`receptance_figure`) marks what a reader of
the curves needs to know: every point where points are sparse (a line alone would hide where
the data are), unsettled points (x), the frequency-domain reference where one is given (thin
black dots along each curve), a partial sweep (in the title and across the amplitude axes) and
the track configuration (a caption line under the title, :func:`track_caption`).
"""
from __future__ import annotations

import csv
import dataclasses
import os
import tempfile
import textwrap
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from railpad_sim.errors import ConfigError


def plot_formats() -> tuple:
    """The file extensions matplotlib's Agg canvas writes (pgf left out: it needs LaTeX)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    return tuple(sorted(set(FigureCanvasAgg.get_supported_filetypes()) - {"pgf"}))


def check_output_path(path: str, field: str, *, plot: bool = False, overwrite: bool = True,
                      create_dir: bool = False) -> str:
    """``path`` if a file can be written there, tried before any work is done by opening it
    (a new file is created and removed again; an existing one opened for update, not
    truncated): its folder exists (or is made with ``create_dir``), it is a regular file or
    does not exist yet (without ``overwrite``: does not exist yet), with ``plot`` its extension
    is one matplotlib writes (:func:`plot_formats`); else ConfigError naming ``field``."""
    if plot:
        formats = plot_formats()
        if os.path.splitext(path)[1].lower().lstrip(".") not in formats:
            raise ConfigError(field, path, "a file name ending in ." + ", .".join(formats))
    if os.path.isdir(path):
        raise ConfigError(field, path, "a file path (this is a folder)")
    if os.path.exists(path) and not overwrite:
        raise ConfigError(field, path, "a file that does not exist yet (an existing recording "
                          "is replaced only when asked: --force / output.overwrite)")
    folder = os.path.dirname(os.path.abspath(path))
    if create_dir and not os.path.isdir(folder):
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as exc:
            raise ConfigError(field, path, f"a path whose folder can be created "
                              f"({exc.strerror})") from None
    if not os.path.isdir(folder):
        raise ConfigError(field, path, f"a path in an existing folder ({folder} does not exist)")
    if os.path.exists(path) and not os.path.isfile(path):
        raise ConfigError(field, path, "a regular file (this is a device, pipe or socket)")
    try:
        if os.path.exists(path):
            with open(path, "r+b"):
                pass
        else:
            with open(path, "xb"):
                pass
            os.unlink(path)
    except OSError as exc:
        raise ConfigError(field, path, f"a path this process can write ({exc.strerror})") \
            from None
    return path


def check_output_dir(path: str, field: str) -> str:
    """``path`` if a folder of output files can be made there (created now, a file written
    in it and removed), before any work is done; else ConfigError naming ``field``."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise ConfigError(field, path, "a folder (this is a file)")
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ConfigError(field, path, f"a folder this process can create and write "
                          f"({exc.strerror})") from None
    return path


CSV_COLUMNS = ("static_load_N", "frequency_Hz", "amplitude_m_per_N", "phase_deg")
#: the nonlinear time method's CSV: the fundamental's receptance and the harmonic ratios
NONLINEAR_CSV_COLUMNS = ("static_load_N", "amplitude_N", "frequency_Hz", "amplitude_m_per_N",
                         "phase_deg", "harmonic2_ratio", "harmonic3_ratio", "settled",
                         "separations")
#: the time history CSV of ``railpad-sim response`` (pad columns follow: pad_force_N@x_m)
RESPONSE_CSV_COLUMNS = ("time_s", "load_N", "load_point_displacement_m", "separated_pads")


def write_csv(path: str, static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg) -> None:
    """One row per point, columns :data:`CSV_COLUMNS`, full float precision."""
    write_columns(path, CSV_COLUMNS, (static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg))


def write_columns(path: str, names, columns) -> None:
    """A CSV of equal-length columns under ``names``, numbers at full float precision."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*columns):
            w.writerow([repr(float(x)) for x in row])


def read_csv(path: str) -> dict[str, np.ndarray]:
    """Columns of a receptance CSV written by :func:`write_csv`."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {c: np.array([float(r[c]) for r in rows]) for c in CSV_COLUMNS}



def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported when a plot is asked for)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: str) -> None:
    """Lay out, write the PNG (120 dpi) and release the figure."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

@dataclasses.dataclass
class Curve:
    """One line of :func:`plot`: amplitude (in the plot's unit) and phase (deg) against
    frequency (Hz); ``settled`` (bool per point, False: marked x) and ``reference`` (the
    complex frequency-domain value per point, drawn as dots along the curve) optional."""

    label: str
    frequency_Hz: np.ndarray
    amplitude: np.ndarray
    phase_deg: np.ndarray
    settled: np.ndarray | None = None
    reference: np.ndarray | None = None

    def __post_init__(self):
        order = np.argsort(np.asarray(self.frequency_Hz, dtype=float), kind="stable")
        self.frequency_Hz = np.asarray(self.frequency_Hz, dtype=float)[order]
        self.amplitude = np.asarray(self.amplitude, dtype=float)[order]
        self.phase_deg = np.asarray(self.phase_deg, dtype=float)[order]
        if self.settled is not None:
            self.settled = np.asarray(self.settled, dtype=bool)[order]
        if self.reference is not None:
            self.reference = np.asarray(self.reference, dtype=complex)[order]


#: a point is marked where a gap to a neighbour is at least 1/SPARSE_GAPS of the curves'
#: frequency span (a uniform grid of up to SPARSE_GAPS + 1 points is marked throughout)
SPARSE_GAPS = 50
#: the legend labels of the marks (tests look them up)
UNSETTLED_LABEL = "not settled"
REFERENCE_LABEL = "frequency domain (FE, linearised)"
#: characters per caption line (the 7 in wide figure at 9 pt)
CAPTION_WIDTH = 90


def sparse_points(frequency_Hz: np.ndarray, span_Hz: float) -> np.ndarray:
    """Bool per point (sorted frequencies): True where the gap to either neighbour is at least
    ``span_Hz / SPARSE_GAPS`` (to rounding), and for a point with no neighbour."""
    f = np.asarray(frequency_Hz, dtype=float)
    if f.size < 2 or not span_Hz > 0:
        return np.ones(f.size, dtype=bool)
    wide = np.diff(f) >= span_Hz / SPARSE_GAPS * (1.0 - 1e-9)
    out = np.zeros(f.size, dtype=bool)
    out[:-1] |= wide
    out[1:] |= wide
    return out


def _as_curve(c: Curve | Sequence[Any]) -> Curve:
    return c if isinstance(c, Curve) else Curve(*c)


def receptance_figure(curves: Iterable[Curve | Sequence[Any]], title: str = "",
                      ylabel: str = "m/N", caption: str = "", partial: str = ""):
    """The figure of :func:`plot` (matplotlib Figure, not saved); its axes are amplitude
    (dB re 1 ``ylabel``) and phase (deg). ``caption``: a line under the title (e.g.
    :func:`track_caption`); ``partial``: why the sweep is incomplete (e.g. "37 of 500 planned
    points"), written into the title and across the amplitude axes."""
    plt = _pyplot()
    cs = [_as_curve(c) for c in curves]
    fig, (ax_a, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 7))
    styles = ["-", "--", "-.", ":", (0, (1, 3)), (0, (5, 2, 1, 2))]
    freqs = [c.frequency_Hz for c in cs if c.frequency_Hz.size]
    span = float(np.ptp(np.concatenate(freqs))) if freqs else 0.0
    ref_label, bad_label = REFERENCE_LABEL, UNSETTLED_LABEL
    for i, c in enumerate(cs):
        ls = styles[i % len(styles)]
        marks = sparse_points(c.frequency_Hz, span).tolist()
        db = 20 * np.log10(c.amplitude)
        line, = ax_a.plot(c.frequency_Hz, db, linestyle=ls, label=c.label, marker="o", ms=3,
                          markevery=marks)
        ax_p.plot(c.frequency_Hz, c.phase_deg, linestyle=ls, label=c.label, marker="o", ms=3,
                  markevery=marks, color=line.get_color())
        if c.reference is not None:
            ok = np.isfinite(c.reference) & (c.reference != 0)
            ax_a.plot(c.frequency_Hz[ok], 20 * np.log10(np.abs(c.reference[ok])), color="k",
                      lw=1.0, ls=(0, (1, 1.5)), label=ref_label, zorder=5)
            ax_p.plot(c.frequency_Hz[ok], np.degrees(np.angle(c.reference[ok])), color="k",
                      lw=1.0, ls=(0, (1, 1.5)), zorder=5)
            ref_label = "_nolegend_"
        if c.settled is not None and not c.settled.all():
            bad = ~c.settled
            ax_a.plot(c.frequency_Hz[bad], db[bad], "x", color="k", ms=7, mew=1.5,
                      label=bad_label, zorder=6)
            ax_p.plot(c.frequency_Hz[bad], c.phase_deg[bad], "x", color="k", ms=7, mew=1.5,
                      zorder=6)
            bad_label = "_nolegend_"
    ax_a.set_ylabel(f"amplitude (dB re 1 {ylabel})")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    for ax in (ax_a, ax_p):
        ax.grid(True, alpha=0.3)
    handles, labels = ax_a.get_legend_handles_labels()      # the curves first, then the marks
    order = sorted(range(len(labels)), key=lambda i: labels[i] in (REFERENCE_LABEL,
                                                                  UNSETTLED_LABEL))
    ax_a.legend([handles[i] for i in order], [labels[i] for i in order], fontsize=8)
    if partial:
        title = f"{title} (partial: {partial})" if title else f"partial sweep: {partial}"
        ax_a.text(0.5, 0.5, f"PARTIAL SWEEP\n{partial}", transform=ax_a.transAxes,
                  ha="center", va="center", fontsize=16, color="tab:red", alpha=0.35,
                  zorder=0)
    head = "\n".join(s for s in (title, textwrap.fill(caption, CAPTION_WIDTH)) if s)
    if head:
        ax_a.set_title(head, fontsize=9 if caption else None)
    return fig


def plot(path: str, curves: Iterable[Curve | Sequence[Any]], title: str = "",
         ylabel: str = "m/N", caption: str = "", partial: str = "") -> None:
    """Amplitude (dB re 1 ``ylabel``) and phase (deg) against frequency (Hz), written to
    ``path``: :func:`receptance_figure`. ``curves``: :class:`Curve` objects or tuples
    ``(label, frequency_Hz, amplitude_m_per_N, phase_deg[, settled[, reference]])``."""
    _save(receptance_figure(curves, title, ylabel, caption, partial), path)


def track_caption(config, amplitudes_N: Iterable[float] = ()) -> str:
    """One line naming the track configuration of a
    :class:`~railpad_sim.solve.track_config.TrackConfig` (bays and spacing, ends, rail theory,
    support, pad model) and the load amplitudes P1."""
    g = config.geometry
    parts = [f"{g.bays} bays x {g.pad_spacing_m:g} m", f"{g.ends.replace('_', ' ')} ends",
             config.rail.theory.replace("_", "-") + " rail", f"{config.support.type} support",
             f"pads {config.pad_dynamics.dynamic_model}"]
    p1 = sorted({float(a) for a in amplitudes_N})
    if p1:
        parts.append("P1 = " + ", ".join(f"{a / 1e3:g}" for a in p1) + " kN")
    return ", ".join(parts)


def plot_decay(path: str, table, title: str = "") -> None:
    """The decay-rate plot of ``railpad-sim decay --plot`` and ``analyze --decay-plot``, written
    to ``path``: :func:`decay_figure`."""
    _save(decay_figure(table, title), path)


def decay_figure(table, title: str = ""):
    """Decay rate (dB/m, log axis) against the nominal one-third-octave band centre (Hz, log
    axis), one curve per static load (not saved). ``table``: ``static_load_N``, ``band_Hz``
    and ``decay_rate_dB_per_m[load, band]`` (a :class:`~railpad_sim.solve.transfer.DecayTable` or a
    recording's :class:`~railpad_sim.analysis.decay.RecordedDecay`); a NaN (a band without
    frequencies of that load) is a gap in its curve."""
    plt = _pyplot()
    bands = np.asarray(table.band_Hz, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for p0, dr in zip(table.static_load_N, table.decay_rate_dB_per_m):
        ax.loglog(bands, np.asarray(dr, dtype=float), marker="o",
                  label=f"P0 = {p0 / 1e3:g} kN")
    ax.set_xticks(bands, [f"{b:g}" for b in bands], rotation=90)
    ax.set_xticks([], minor=True)
    from matplotlib.ticker import LogFormatter

    class Plain(LogFormatter):          # 0.6, 2, 10 (not 6e-01, 2 x 10^0)
        def _num_to_string(self, x, vmin, vmax):
            return f"{x:.3g}"
    ax.yaxis.set_major_formatter(Plain())
    ax.yaxis.set_minor_formatter(Plain(labelOnlyBase=False, minor_thresholds=(2, 0.4)))
    ax.set_xlabel("one-third-octave band centre (Hz)")
    ax.set_ylabel("track decay rate (dB/m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title, fontsize=9 if "\n" in title else None)
    return fig


def curves_by_load(static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg, suffix="",
                   settled=None, reference=None) -> list[Curve]:
    """Split flat columns into one plot curve per static load, labelled in kN; ``settled``
    (bool) and ``reference`` (complex) optional columns of the same length."""
    loads = np.asarray(static_load_N)
    out = []
    for p0 in dict.fromkeys(loads.tolist()):
        sel = loads == p0
        out.append(Curve(f"P0 = {p0 / 1e3:g} kN{suffix}", np.asarray(frequency_Hz)[sel],
                         np.asarray(amplitude_m_per_N)[sel], np.asarray(phase_deg)[sel],
                         None if settled is None else np.asarray(settled)[sel],
                         None if reference is None else np.asarray(reference)[sel]))
    return out


def run_curves(points, namespaces) -> list[Curve]:
    """The curves of an analysed recording's harmonic points (``railpad-sim analyze``): one
    per (namespace, static load), each point's settled flag and frequency-domain receptance
    (``fe_receptance_m_per_N``, None: none) as marks."""
    out: list[Curve] = []
    multi = len(namespaces) > 1
    for ns in namespaces:
        pts = [p for p in points if p.namespace == ns]
        if not pts:
            continue
        ref = [np.nan if p.fe_receptance_m_per_N is None else p.fe_receptance_m_per_N
               for p in pts]
        out += curves_by_load([p.static_load_N for p in pts], [p.frequency_Hz for p in pts],
                              [p.amplitude_m_per_N for p in pts], [p.phase_deg for p in pts],
                              suffix=f" {ns or '/'}" if multi else "",
                              settled=[p.settled for p in pts], reference=ref)
    return out


def plot_run(path: str, run) -> None:
    """The receptance plot of ``railpad-sim analyze`` for a
    :class:`~railpad_sim.analysis.records.RunAnalysis`: :func:`run_curves`, the track configuration
    of each namespace as caption, and the sweep marked partial when the recording was cut short or
    holds fewer points than its sweep planned (``run.planned_points``, from the metadata)."""
    _save(run_figure(run), path)


def run_figure(run):
    """The figure of :func:`plot_run` (not saved)."""
    planned_points = run.planned_points
    curves = run_curves(run.points, run.namespaces)
    amplitudes = [p.amplitude_N for p in run.points]
    configs = list(dict.fromkeys(run.configs[ns] for ns in run.namespaces if ns in run.configs))
    caption = "; ".join(track_caption(c, amplitudes) for c in configs)
    n = len({(p.namespace, p.static_load_N, p.frequency_Hz) for p in run.points})
    partial = []
    if planned_points and n < planned_points:
        partial.append(f"{n} of {planned_points} planned points")
    if run.truncated:
        partial.append("recording cut short")
    return receptance_figure(curves, f"load-point receptance from {Path(run.path).name}",
                             caption=caption, partial=", ".join(partial))


def plot_nonlinear(path: str, table, reference=None, title: str = "") -> None:
    """Fundamental receptance (dB, phase) and 2nd/3rd harmonic ratios against frequency, one
    curve per (P0, P1) of a :class:`~railpad_sim.solve.receptance.NonlinearReceptanceTable`;
    ``reference``: ``(label, frequency_Hz, complex receptance)`` curves drawn black (e.g. the
    linearised model). Unsettled points are marked with x."""
    plt = _pyplot()

    fig, (ax_a, ax_p, ax_h) = plt.subplots(3, 1, sharex=True, figsize=(7, 9.5))
    for label, f, h in reference or []:     # on top, dashed: the curves differ by < 1 dB
        ax_a.plot(f, 20 * np.log10(np.abs(h)), "k--", lw=1.0, label=label, zorder=5)
        ax_p.plot(f, np.degrees(np.angle(h)), "k--", lw=1.0, zorder=5)
    keys = dict.fromkeys(zip(table.static_load_N.tolist(), table.amplitude_N.tolist()))
    for p0, p1 in keys:
        sel = (table.static_load_N == p0) & (table.amplitude_N == p1)
        f = table.frequency_Hz[sel]
        label = f"P0 = {p0 / 1e3:g} kN, P1 = {p1 / 1e3:g} kN"
        line, = ax_a.plot(f, 20 * np.log10(table.amplitude_m_per_N[sel]), "-", marker=".",
                          label=label)
        ax_p.plot(f, table.phase_deg[sel], "-", marker=".", color=line.get_color())
        ax_h.semilogy(f, table.harmonic2_ratio[sel], "-", color=line.get_color(),
                      label=f"2nd, P1 = {p1 / 1e3:g} kN")
        ax_h.semilogy(f, table.harmonic3_ratio[sel], "--", color=line.get_color(),
                      label=f"3rd, P1 = {p1 / 1e3:g} kN")
        bad = ~table.settled[sel]
        if bad.any():
            ax_a.plot(f[bad], 20 * np.log10(table.amplitude_m_per_N[sel][bad]), "kx")
    ax_a.set_ylabel("fundamental (dB re 1 m/N)")
    ax_p.set_ylabel("phase (deg)")
    ax_h.set_ylabel("harmonic / fundamental")
    ax_h.set_xlabel("frequency (Hz)")
    for ax in (ax_a, ax_p, ax_h):
        ax.grid(True, alpha=0.3)
    ax_a.legend(fontsize=8)
    ax_h.legend(fontsize=7, ncol=2)
    if title:
        ax_a.set_title(title)
    _save(fig, path)


def plot_history(path: str, history, pads: int = 2, title: str = "") -> None:
    """Load-point displacement and the forces of the pads nearest the load against time, for a
    :class:`~railpad_sim.solve.response.TimeHistory`; the static state under the final load
    dotted."""
    plt = _pyplot()

    fig, (ax_u, ax_f) = plt.subplots(2, 1, sharex=True, figsize=(7, 7))
    t_ms = history.time_s * 1e3
    ax_u.plot(t_ms, history.load_point_displacement_m * 1e3, label="load point")
    ax_u.axhline(history.static_displacement_m * 1e3, color="k", ls=":", label="static")
    near = np.argsort(np.abs(history.pad_x_m), kind="stable")[:2 * pads + 1]
    for j in sorted(near, key=lambda j: history.pad_x_m[j]):
        line, = ax_f.plot(t_ms, history.pad_force_N[:, j] / 1e3,
                          label=f"pad at {history.pad_x_m[j]:+.2f} m")
        ax_f.axhline(history.static_pad_force_N[j] / 1e3, color=line.get_color(), ls=":")
    ax_u.set_ylabel("displacement (mm)")
    ax_f.set_ylabel("pad force (kN)")
    ax_f.set_xlabel("time (ms)")
    for ax in (ax_u, ax_f):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        ax_u.set_title(title)
    _save(fig, path)


def mark_features(ax, features, label: bool = True) -> None:
    """Shade where each feature acts (``features``: FeatureSpans, m from the rail's left end)
    on an axis whose x is the position along the rail, its kind written at the top; a
    feature at one point is a dashed line. ``label``: one legend entry for them all."""
    first = label
    for f in features:
        kw = {"color": "tab:orange", "label": "features" if first else None}
        if f.to_m > f.from_m:
            ax.axvspan(f.from_m, f.to_m, alpha=0.15, lw=0, **kw)
        else:
            ax.axvline(f.from_m, ls="--", lw=0.8, alpha=0.7, **kw)
        ax.annotate(f.description.split("(")[0], ((f.from_m + f.to_m) / 2, 1.0),
                    xycoords=("data", "axes fraction"), fontsize=6, ha="center", va="bottom",
                    rotation=90, color="tab:orange", annotation_clip=True)
        first = False


def support_figure(results, features=()):
    """The static force each sleeper's support carries (kN) along the track, one line per
    static load (:class:`railpad_sim.api.StaticResult` with ``support_force_N``), features
    marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for r in results:
        x = np.asarray(r.pad_x_m) - float(r.pad_x_m[0])     # from the rail's left end
        ax.plot(x, np.asarray(r.support_force_N) / 1e3, ".-", ms=3,
                label=f"P0 = {r.static_load_N / 1e3:g} kN")
    mark_features(ax, features)
    ax.set_xlabel("position along the rail from its left end (m)")
    ax.set_ylabel("static support force per sleeper (kN)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_support_forces(path: str, results, features=(), title: str = "") -> None:
    """:func:`support_figure` written to ``path`` (PNG)."""
    fig = support_figure(results, features)
    if title:
        fig.axes[0].set_title(title, fontsize=9)
    _save(fig, path)
