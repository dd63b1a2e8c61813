"""Receptance tables to CSV and to a Figure 4/5 style plot (amplitude dB re 1 m/N, phase)."""
from __future__ import annotations

import csv

import numpy as np

CSV_COLUMNS = ("static_load_N", "frequency_Hz", "amplitude_m_per_N", "phase_deg")


def write_csv(path: str, static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg) -> None:
    """One row per point, columns :data:`CSV_COLUMNS`, full float precision."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for row in zip(static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg):
            w.writerow([repr(float(x)) for x in row])


def read_csv(path: str) -> dict[str, np.ndarray]:
    """Columns of a receptance CSV written by :func:`write_csv`."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {c: np.array([float(r[c]) for r in rows]) for c in CSV_COLUMNS}


def plot(path: str, curves, title: str = "") -> None:
    """Amplitude (dB re 1 m/N) and phase (deg) against frequency (Hz).

    ``curves``: iterable of ``(label, frequency_Hz, amplitude_m_per_N, phase_deg)``, one line each.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_a, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 7))
    styles = ["-", "--", "-.", ":", (0, (1, 3)), (0, (5, 2, 1, 2))]
    for i, (label, f, amp, ph) in enumerate(curves):
        ls = styles[i % len(styles)]
        ax_a.plot(f, 20 * np.log10(amp), linestyle=ls, label=label)
        ax_p.plot(f, ph, linestyle=ls, label=label)
    ax_a.set_ylabel("amplitude (dB re 1 m/N)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    for ax in (ax_a, ax_p):
        ax.grid(True, alpha=0.3)
    ax_a.legend()
    if title:
        ax_a.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def curves_by_load(static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg, suffix=""):
    """Split flat columns into one plot curve per static load, labelled in kN."""
    loads = np.asarray(static_load_N)
    out = []
    for p0 in dict.fromkeys(loads.tolist()):
        sel = loads == p0
        out.append((f"P0 = {p0 / 1e3:g} kN{suffix}", np.asarray(frequency_Hz)[sel],
                    np.asarray(amplitude_m_per_N)[sel], np.asarray(phase_deg)[sel]))
    return out
