"""Receptance tables to CSV and to a Figure 4/5 style plot (amplitude dB re 1 m/N, phase)."""
from __future__ import annotations

import csv
import os

import numpy as np

from .errors import ConfigError

#: the plot formats (file name extensions) :func:`plot` writes
PLOT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "tif", "tiff", "webp")


def check_output_path(path: str, field: str, *, plot: bool = False, overwrite: bool = True,
                      create_dir: bool = False) -> str:
    """``path`` if a file can be written there (its folder exists, or is created with
    ``create_dir``; it is no folder; with ``plot`` its extension is one of
    :data:`PLOT_FORMATS`; without ``overwrite`` it does not exist yet), checked before any
    work is done; else ConfigError naming ``field``."""
    folder = os.path.dirname(os.path.abspath(path))
    if plot and os.path.splitext(path)[1].lower().lstrip(".") not in PLOT_FORMATS:
        raise ConfigError(field, path, "a file name ending in ." + ", .".join(PLOT_FORMATS))
    if os.path.isdir(path):
        raise ConfigError(field, path, "a file path (this is a folder)")
    if os.path.exists(path) and not overwrite:
        raise ConfigError(field, path, "a file that does not exist yet (an existing recording "
                          "is replaced only when asked: --force / output.overwrite)")
    if create_dir and not os.path.isdir(folder):
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as exc:
            raise ConfigError(field, path, f"a path whose folder can be created "
                              f"({exc.strerror})") from None
    if not os.path.isdir(folder):
        raise ConfigError(field, path, f"a path in an existing folder ({folder} does not exist)")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise ConfigError(field, path, "a path this user may write (permission denied)")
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

def plot(path: str, curves, title: str = "", ylabel: str = "m/N") -> None:
    """Amplitude (dB re 1 ``ylabel``) and phase (deg) against frequency (Hz).

    ``curves``: iterable of ``(label, frequency_Hz, amplitude_m_per_N, phase_deg)``, one line each.
    """
    plt = _pyplot()

    fig, (ax_a, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 7))
    styles = ["-", "--", "-.", ":", (0, (1, 3)), (0, (5, 2, 1, 2))]
    for i, (label, f, amp, ph) in enumerate(curves):
        ls = styles[i % len(styles)]
        ax_a.plot(f, 20 * np.log10(amp), linestyle=ls, label=label)
        ax_p.plot(f, ph, linestyle=ls, label=label)
    ax_a.set_ylabel(f"amplitude (dB re 1 {ylabel})")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    for ax in (ax_a, ax_p):
        ax.grid(True, alpha=0.3)
    ax_a.legend()
    if title:
        ax_a.set_title(title)
    _save(fig, path)


def plot_decay(path: str, table, title: str = "") -> None:
    """Decay rate (dB/m, log axis) per one-third-octave band, one line per static load."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for p0, dr in zip(table.static_load_N, table.decay_rate_dB_per_m):
        ax.semilogy(np.arange(table.band_Hz.size), dr, marker="o", label=f"P0 = {p0 / 1e3:g} kN")
    ax.set_xticks(np.arange(table.band_Hz.size))
    ax.set_xticklabels([f"{b:g}" for b in table.band_Hz], rotation=90)
    ax.set_xlabel("one-third-octave band (Hz)")
    ax.set_ylabel("track decay rate (dB/m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    _save(fig, path)


def curves_by_load(static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg, suffix=""):
    """Split flat columns into one plot curve per static load, labelled in kN."""
    loads = np.asarray(static_load_N)
    out = []
    for p0 in dict.fromkeys(loads.tolist()):
        sel = loads == p0
        out.append((f"P0 = {p0 / 1e3:g} kN{suffix}", np.asarray(frequency_Hz)[sel],
                    np.asarray(amplitude_m_per_N)[sel], np.asarray(phase_deg)[sel]))
    return out


def plot_nonlinear(path: str, table, reference=None, title: str = "") -> None:
    """Fundamental receptance (dB, phase) and 2nd/3rd harmonic ratios against frequency, one
    curve per (P0, P1) of a :class:`~railpad_sim.receptance.NonlinearReceptanceTable`;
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
    :class:`~railpad_sim.response.TimeHistory`; the static state under the final load dotted."""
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
