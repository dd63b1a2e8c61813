"""Writing a verification run as a report: ``index.md``, one ``<page>.md`` per model, PNGs."""
from __future__ import annotations

import os
import platform

from .runner import Run


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def _table(header, rows) -> list[str]:
    out = ["| " + " | ".join(_cell(h) for h in header) + " |",
           "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out


def _mark(passed: bool) -> str:
    return "PASS" if passed else "**FAIL**"


def _save_figure(draw, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    draw(fig)
    fig.savefig(path, dpi=90)


def _claims_section(findings) -> list[str]:
    if findings is None:
        return []
    rows = [[f"`{f.claim.path}`", f.claim.written,
             f"{f.claim.case} `{f.claim.metric}`", f.claim.describe_rule(),
             "-" if f.computed is None else f"{f.computed:.6g}", _mark(f.ok)]
            for f in findings]
    return ["", "## The documentation's claims", "",
            f"{len(findings)} numbers of the documentation marked as claims "
            "(`<!-- claim: page/case metric [max|min] -->`, railpad_sim/verification/claims.py), "
            f"{sum(not f.ok for f in findings)} failed; at the tiny size only their case and "
            "metric are checked.", "",
            *_table(["file", "number", "case and metric", "rule", "computed", "result"], rows)]


def write_report(run: Run, out_dir: str, findings=None) -> str:
    """Write the report of ``run`` into ``out_dir`` (created), with the documentation's claims
    checked (``findings``, :func:`railpad_sim.verification.claims.check_run`) if given;
    returns the index's path."""
    os.makedirs(out_dir, exist_ok=True)
    by_page: dict = {}
    for r in run.results:
        by_page.setdefault(r.page.id, []).append(r)
    index = ["# railpad_sim verification report", "",
             f"Size `{run.size}`; {len(run.results)} cases, {len(run.failures)} failed; "
             f"{run.seconds:.1f} s on {os.cpu_count()} cores ({platform.machine()}, Python "
             f"{platform.python_version()}). Written by `railpad-sim verify --size {run.size}` "
             "(`make verify`). Each case states its reference, its tolerance and why; the same "
             "numbers are asserted by the test suite (`test/`).", "",
             *_table(["page", "case", "result", "measured"],
                     [[f"[{r.page.title}]({r.page.id}.md)", r.case.title, _mark(r.outcome.passed),
                       r.outcome.measured] for r in run.results]),
             *_claims_section(findings)]
    for page_id, results in by_page.items():
        page = results[0].page
        lines = [f"# {page.title}", "", "[back to the index](index.md)", "", page.intro, ""]
        for r in results:
            c, o = r.case, r.outcome
            lines += [f"## {c.title}: {_mark(o.passed)}", "",
                      f"- **reference**: {c.reference}",
                      f"- **tolerance**: {c.tolerance}",
                      f"- **why**: {c.why}",
                      f"- **measured**: {o.measured}",
                      f"- case `{page.id}/{c.id}`, {r.seconds:.2f} s", ""]
            if o.table is not None:
                lines += _table(o.table.header, o.table.rows) + [""]
            if o.figure is not None:
                png = f"{page.id}_{c.id}.png"
                _save_figure(o.figure, os.path.join(out_dir, png))
                lines += [f"![{c.title}]({png})", ""]
        with open(os.path.join(out_dir, f"{page_id}.md"), "w") as fh:
            fh.write("\n".join(lines))
    path = os.path.join(out_dir, "index.md")
    with open(path, "w") as fh:
        fh.write("\n".join(index) + "\n")
    return path
