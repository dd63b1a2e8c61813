"""Analysed runs and comparisons as text (the ``analyze`` report) and as a comparison plot."""
from __future__ import annotations

from pathlib import Path

from railpad_sim.analysis.compare import Comparison
from railpad_sim.analysis.passes import format_passes, format_speed_table
from railpad_sim.analysis.records import (
    DEFAULT_ONLINE_TOLERANCE,
    Point,
    RunAnalysis,
    StaticTable,
    to_dB,
)


def ns_label(ns: str) -> str:
    return ns or "/"


def format_static(table: StaticTable) -> list:
    lines = [f"static state (solve_static on the stored track configuration; namespaces "
             f"{', '.join(ns_label(n) for n in table.namespaces)})"]
    head = "  " + f"{'x (m)':>7}" + "".join(f"{p / 1e3:>10g} kN" for p in table.static_loads_N)
    for title, values, scale, fmt in (
            ("Table 1: pad preload (kN) by pad position from the load (rows) and static "
             "load (columns)", table.preload_N, 1e-3, "{:13.2f}"),
            ("Table 2: pad stiffness k_t (MN/m) by pad position from the load (rows) and "
             "static load (columns)", table.stiffness_N_per_m, 1e-6, "{:13.2f}")):
        lines += ["", title, head]
        for x, row in zip(table.x_m, values):
            lines.append("  " + f"{x:7.2f}" + "".join(
                fmt.format(v * scale) if v is not None else f"{'n/a':>13}" for v in row))
    for p0, err in table.errors.items():
        lines.append(f"  P0 {p0:g} N: {err}")
    return lines


def _settled_text(p: Point, long: bool = False) -> str:
    """The table's word for a point: yes, NO (not settled), or not run (cut short)."""
    if p.settled:
        return "yes"
    return "not run" if p.cut_short else ("not settled" if long else "NO")


def format_run(run: RunAnalysis, online_tolerance: float = DEFAULT_ONLINE_TOLERANCE,
               top: int = 5) -> str:
    lines = [f"recording {run.path}" + (" (truncated)" if run.truncated else "")]
    if run.passes and not run.points and not run.online_results:
        return "\n".join(lines + format_passes(run.passes) + [""]
                         + format_speed_table(run.speed_rows()))
    lines.append(f"  track configuration: {run.config_source}")
    lines.append(f"  namespaces: {', '.join(ns_label(n) for n in run.namespaces)}; "
                 f"{len(run.points)} harmonic point(s); fit over the last "
                 f"{run.window_periods} period(s), settled when change <= {run.tolerance:g}")
    recorded = len({(p.namespace, p.static_load_N, p.frequency_Hz) for p in run.points})
    if run.planned_points and recorded < run.planned_points:
        lines.append(f"  PARTIAL sweep: {recorded} of {run.planned_points} planned points "
                     "recorded")
    for note in run.notes:
        lines.append(f"  note: {note}")
    if run.points:
        lines += ["", "points recomputed from the load-point samples:",
                  f"  {'ns':<10} {'P0 (kN)':>8} {'f0 (Hz)':>9} {'amp (m/N)':>11} "
                  f"{'amp (dB)':>9} {'phase':>8} {'samples/T':>9} {'periods':>8} "
                  f"{'change':>9} {'settled':>7} {'FE dev %':>9} {'FE dev deg':>10}"]
        for p in run.points:
            fe = p.fe_deviation()
            lines.append(
                f"  {ns_label(p.namespace):<10} {p.static_load_N / 1e3:8g} {p.frequency_Hz:9.4g} "
                f"{p.amplitude_m_per_N:11.4e} {to_dB(p.amplitude_m_per_N):9.2f} "
                f"{p.phase_deg:8.2f} {p.samples_per_period:9.2f} {p.periods:8.1f} "
                f"{p.change:9.2e} {_settled_text(p):>7} "
                + (f"{100 * fe['amplitude_rel']:9.3f} {fe['phase_deg']:10.3f}" if fe else
                   f"{'n/a':>9} {'n/a':>10}"))
    # online results
    lines.append("")
    if not run.online_results:
        lines.append("online results: none recorded (no /sweep/results)")
    else:
        diffs = run.online_differences(online_tolerance)
        matched = sum(p.online is not None for p in run.points)
        lines.append(f"online results: {len(run.online_results)} recorded, {matched} matched to "
                     f"recomputed points; {len(diffs)} differ by more than "
                     f"{online_tolerance:g} (relative, complex)")
        for p in diffs:
            d = p.online_difference()
            lines.append(f"  {ns_label(p.namespace)} P0 {p.static_load_N / 1e3:g} kN, f0 "
                         f"{p.frequency_Hz:g} Hz: online {p.online['amplitude_m_per_N']:.5e} m/N "
                         f"{p.online['phase_deg']:.3f} deg, recomputed {p.amplitude_m_per_N:.5e}"
                         f" m/N {p.phase_deg:.3f} deg (amplitude {100 * d['amplitude_rel']:+.3f} "
                         f"%, phase {d['phase_deg']:+.3f} deg)")
        for r in run.unmatched_online:
            lines.append(f"  online result P0 {r['static_load_N']:g} N, f0 "
                         f"{r['frequency_Hz']:g} Hz has no recorded samples")
    # FE comparison
    worst = run.max_fe_deviation()
    lines.append("")
    if worst is None:
        lines.append("frequency-domain comparison: none (no point could be compared)")
    else:
        lines.append(f"frequency-domain comparison (fe_receptance of the linearised model): "
                     f"largest deviations amplitude {100 * worst['amplitude_rel']:.3f} % "
                     f"({worst['amplitude_dB']:.3f} dB), phase {worst['phase_deg']:.3f} deg")
        for p in run.fe_deviations()[:top]:
            d = p.fe_deviation()
            lines.append(f"  {ns_label(p.namespace)} P0 {p.static_load_N / 1e3:g} kN, f0 "
                         f"{p.frequency_Hz:g} Hz: amplitude {100 * d['amplitude_rel']:+.3f} % "
                         f"({d['amplitude_dB']:+.4f} dB), phase {d['phase_deg']:+.3f} deg"
                         + ("" if p.settled else f" ({_settled_text(p, long=True)})"))
    for t in run.static_tables:
        lines.append("")
        lines += format_static(t)
    if run.passes:
        lines += [""] + format_passes(run.passes) + [""] + format_speed_table(run.speed_rows())
    if run.decay is not None:
        lines += [""] + run.decay.format()
    return "\n".join(lines)


def format_comparison(cmp: Comparison) -> str:
    rows = cmp.rows()
    lines = [f"A: {cmp.a.path} ({cmp.a.config_source})",
             f"B: {cmp.b.path} ({cmp.b.config_source})"]
    for note in cmp.notes:
        lines.append(f"note: {note}")
    lines += ["", f"differences B - A at {len(rows)} common point(s):",
              f"  {'P0 (kN)':>8} {'f0 (Hz)':>9} {'A (dB)':>9} {'B (dB)':>9} {'dB':>8} "
              f"{'A (deg)':>9} {'B (deg)':>9} {'deg':>8}"]
    for r in rows:
        lines.append(f"  {r['static_load_N'] / 1e3:8g} {r['frequency_Hz']:9.4g} "
                     f"{to_dB(r['amplitude_A_m_per_N']):9.2f} "
                     f"{to_dB(r['amplitude_B_m_per_N']):9.2f} "
                     f"{r['difference_dB']:+8.3f} {r['phase_A_deg']:9.2f} "
                     f"{r['phase_B_deg']:9.2f} {r['difference_deg']:+8.3f}")
    big_db = max(rows, key=lambda r: abs(r["difference_dB"]))
    big_deg = max(rows, key=lambda r: abs(r["difference_deg"]))
    lines.append(f"largest difference: {big_db['difference_dB']:+.3f} dB at P0 "
                 f"{big_db['static_load_N'] / 1e3:g} kN, {big_db['frequency_Hz']:g} Hz; "
                 f"{big_deg['difference_deg']:+.3f} deg at P0 "
                 f"{big_deg['static_load_N'] / 1e3:g} kN, {big_deg['frequency_Hz']:g} Hz")
    for label, run in (("A", cmp.a), ("B", cmp.b)):
        for t in run.static_tables:
            lines += ["", f"run {label}:"] + format_static(t)
    return "\n".join(lines)


# --------------------------------------------------------------------------- plots


def planned_points(metadata: dict) -> int | None:
    """The number of points the recorded sweep planned (its metadata 'sweep.points')."""
    sweep = metadata.get("sweep")
    n = sweep.get("points") if isinstance(sweep, dict) else None
    return n if isinstance(n, int) and n > 0 else None


def plot_comparison(path: str, cmp: Comparison) -> None:
    """Amplitude and phase of both runs (A solid, B dashed) and their differences."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = cmp.rows()
    loads = list(dict.fromkeys(r["static_load_N"] for r in rows))
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(12, 7))
    (ax_a, ax_d), (ax_p, ax_q) = axes
    for i, p0 in enumerate(loads):
        sel = sorted((r for r in rows if r["static_load_N"] == p0),
                     key=lambda r: r["frequency_Hz"])
        f = [r["frequency_Hz"] for r in sel]
        color = f"C{i % 10}"
        lab = f"P0 = {p0 / 1e3:g} kN"
        ax_a.plot(f, [to_dB(r["amplitude_A_m_per_N"]) for r in sel], "-", color=color,
                  label=lab + " (A)")
        ax_a.plot(f, [to_dB(r["amplitude_B_m_per_N"]) for r in sel], "--",
                  color=color, label=lab + " (B)")
        ax_p.plot(f, [r["phase_A_deg"] for r in sel], "-", color=color)
        ax_p.plot(f, [r["phase_B_deg"] for r in sel], "--", color=color)
        ax_d.plot(f, [r["difference_dB"] for r in sel], "-o", ms=3, color=color, label=lab)
        ax_q.plot(f, [r["difference_deg"] for r in sel], "-o", ms=3, color=color)
    ax_a.set_ylabel("amplitude (dB re 1 m/N)")
    ax_p.set_ylabel("phase (deg)")
    ax_d.set_ylabel("B - A (dB)")
    ax_q.set_ylabel("B - A (deg)")
    for ax in (ax_p, ax_q):
        ax.set_xlabel("frequency (Hz)")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    ax_a.legend(fontsize=7)
    ax_d.legend(fontsize=7)
    ax_a.set_title(f"A: {Path(cmp.a.path).name} (solid), B: {Path(cmp.b.path).name} (dashed)")
    ax_d.set_title("differences B - A")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- command line


