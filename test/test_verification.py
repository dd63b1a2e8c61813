"""The verification report: its registry, its cases at the tiny size (so that it cannot rot),
that it fails when a reference drifts, and the ``railpad-sim verify`` command."""
import pkgutil
import re
import subprocess

import numpy as np
import pytest

from railpad_sim.verification import registry, runner
from railpad_sim.verification.case import SIZES, Case
from railpad_sim.verification.markdown import write_report
from railpad_sim.verification.nonlinear import convergence as nl_convergence
from railpad_sim.verification.nonlinear import limits as nl_limits
from railpad_sim.verification.pages import (
    continuous_beam,
    static_load_effect,
    static_tables,
    time_domain,
    timoshenko,
    track_features,
    track_models,
    vehicle,
)


@pytest.fixture(scope="module")
def tiny_run():
    return runner.run("tiny")


def test_every_page_module_is_registered():
    import railpad_sim.verification.pages as pkg
    modules = {m.name for m in pkgutil.iter_modules(pkg.__path__)}
    assert modules == set(registry.PAGE_MODULES)


def test_cases_state_reference_tolerance_and_why():
    ids = set()
    for page in registry.pages():
        assert page.title and page.intro and page.cases
        for case in page.cases:
            key = f"{page.id}/{case.id}"
            assert key not in ids
            ids.add(key)
            for field in ("title", "reference", "tolerance", "why"):
                assert len(getattr(case, field)) > 10 or field == "title", (key, field)
    # the minimum: Tables 1-2, Figure 4, Figure 5 and its peak drop, time against
    # frequency domain with the convergence order; the nonlinear pads' seven checks
    assert {"static/table1", "static/table2", "continuous_beam/fe_vs_ftm",
            "static_load_effect/trend", "static_load_effect/peak_drop",
            "time_domain/figure5_time", "time_domain/order"} <= ids
    assert {f"nonlinear_pads/{c}" for c in ("oscillator", "track_order", "energy", "static_step",
                                            "lift_off", "small_amplitude", "slow_ramp")} <= ids
    # issue 14's models
    assert {"timoshenko/exact_spans", "timoshenko/order", "timoshenko/pinned_pinned",
            "track_models/ballast", "track_models/absorbing_ends",
            "track_models/decay_rate"} <= ids
    assert {"timoshenko/theories", "timoshenko/mesh_rule", "track_models/reflection"} <= ids
    # issue 27's vehicle
    assert {f"vehicle/{c}" for c in ("static_loads", "rigid_modes", "sprung_mass_beam",
                                     "quasi_static")} <= ids
    # issue 28's passes over features
    assert {f"track_features/{c}" for c in ("gap_closure", "hanging_energy", "transition_pass",
                                            "hanging_trend")} <= ids


def test_every_case_passes_at_the_tiny_size(tiny_run):
    assert tiny_run.size == "tiny" and len(tiny_run.results) >= 13
    bad = [(r.page.id, r.case.id, r.outcome.measured) for r in tiny_run.failures]
    assert not bad
    for r in tiny_run.results:
        assert re.search(r"\d", r.outcome.measured), r.outcome.measured


@pytest.mark.parametrize("module, name, drifted, case", [
    (static_tables, "TABLE1_PRELOAD_kN", static_tables.TABLE1_PRELOAD_kN * 1.02,
     ("static", "table1")),
    (static_tables, "TABLE2_STIFFNESS_MN_per_m", static_tables.TABLE2_STIFFNESS_MN_per_m * 0.95,
     ("static", "table2")),
    (continuous_beam, "PAPER_CUT_ON_Hz", 225.0, ("continuous_beam", "cut_on")),
    (continuous_beam, "FE_AMPLITUDE_RTOL", 0.005, ("continuous_beam", "fe_vs_ftm")),
    (static_load_effect, "PEAK_DROP_dB", 16.0, ("static_load_effect", "peak_drop")),
    (static_load_effect, "PEAK_SHIFT_MIN_Hz", 150.0, ("static_load_effect", "trend")),
    (time_domain, "ORDER_RATIO_RANGE", (1.5, 3.0), ("time_domain", "order")),
    (time_domain, "TIME_AMPLITUDE_RTOL", 0.001, ("time_domain", "figure5_time")),
    (nl_convergence, "OSC_RATIO_RANGE", (1.5, 3.0), ("nonlinear_pads", "oscillator")),
    (nl_limits, "PAPER_PHASE_DEG_MAX", 0.01, ("nonlinear_pads", "small_amplitude")),
    (nl_limits, "STATIC_RTOL", 1e-7, ("nonlinear_pads", "slow_ramp")),
    (timoshenko, "MESH_RULE_RTOL", 0.001, ("timoshenko", "exact_spans")),
    (timoshenko, "ORDER_LOW", 2.2, ("timoshenko", "order")),
    (timoshenko, "PINNED_PINNED_Hz", (1075.0, 1087.0), ("timoshenko", "pinned_pinned")),
    (timoshenko, "CONTINUOUS_RTOL", 0.002, ("timoshenko", "continuous")),
    (track_models, "BALLAST_RTOL", 1e-7, ("track_models", "ballast")),
    (track_models, "ABSORBING_RTOL", 1e-9, ("track_models", "absorbing_ends")),
    (track_models, "DECAY_RTOL", 0.005, ("track_models", "decay_rate")),
    (track_models, "NEAR_FIELD_MAX", 1.5, ("track_models", "decay_rate")),
    (track_models, "REFLECTION_MAX", 1e-20, ("track_models", "reflection")),
    (timoshenko, "PINNED_PINNED_EB_Hz", (1430.0, 1475.0), ("timoshenko", "theories")),
    (timoshenko, "MESH_RULE_RTOL_ALL", 0.002, ("timoshenko", "mesh_rule")),
    (vehicle, "MODES_RTOL", 1e-16, ("vehicle", "rigid_modes")),
    (vehicle, "QUASI_RTOL", 1e-5, ("vehicle", "quasi_static")),
    (track_features, "ENERGY_RTOL", 1e-7, ("track_features", "hanging_energy")),
    (track_features, "TRANSITION_RTOL", 0.002, ("track_features", "transition_pass")),
    (track_features, "TREND_RANGE", (1.5, 2.0), ("track_features", "hanging_trend")),
])
def test_a_case_fails_when_its_reference_drifts(monkeypatch, module, name, drifted, case):
    page = registry.pages((case[0],))[0]
    assert runner.run_case(page.case(case[1]), "tiny").passed
    monkeypatch.setattr(module, name, drifted)
    assert not runner.run_case(page.case(case[1]), "tiny").passed


def test_timoshenko_reference_static_limit_is_the_exact_element():
    # the exact span stiffness at ~0 Hz is the static Timoshenko beam, which the
    # interdependent-interpolation element reproduces exactly: two derivations, one matrix
    from railpad_sim.model.components import Rail, rail_element
    from railpad_sim.verification.timoshenko_reference import span_dynamic_stiffness
    rail = Rail(theory="timoshenko")
    for L in (0.075, 0.3, 0.6):
        K, _ = rail_element(rail, L)
        D = span_dynamic_stiffness(rail, L, 1e-3)
        assert np.max(np.abs(D - K)) < 1e-9 * np.max(np.abs(K))
    # and it is dynamic: at 1 kHz the span differs from the static one by far more
    D1k = span_dynamic_stiffness(rail, 0.6, 2e3 * np.pi)
    assert np.max(np.abs(D1k - K)) > 0.01 * np.abs(K).max()


def test_every_claim_in_the_docs_names_a_case_and_a_metric(tiny_run):
    # the tiny size cannot check the values (make verify does, at the full size), but every
    # marker of README.md and docs/*.md must parse and name a case and a metric it computes
    import pathlib

    from railpad_sim.verification import claims
    root = pathlib.Path(__file__).resolve().parents[1]
    found = claims.check_run(tiny_run, str(root))
    assert found is not None and len(found) >= 40
    assert [f.message for f in found if not f.ok] == []
    assert {f.claim.path for f in found} >= {"README.md", "docs/models.md"}
    assert all(f.computed is not None for f in found)       # every case ran, every metric found


def test_a_case_that_raises_is_a_failure_that_says_why():
    def boom(size):
        raise ValueError("no such thing")
    out = runner.run_case(Case("x", "x", "ref", "tol", "why", boom), "tiny")
    assert not out.passed and "ValueError: no such thing" in out.measured


def test_bad_size_names_the_field():
    from railpad_sim.errors import ConfigError
    with pytest.raises(ConfigError, match="size = 'huge' is not allowed: one of tiny, full"):
        runner.run("huge")
    assert SIZES == ("tiny", "full")


def _links(md_text):
    return re.findall(r"\]\(([^)]+)\)", md_text)


def _check_report(out, pages):
    index = (out / "index.md").read_text()
    for page_id in pages:
        text = (out / f"{page_id}.md").read_text()
        assert "**reference**" in text and "**tolerance**" in text and "**why**" in text
        for link in _links(text):
            assert (out / link).is_file(), link          # every image and link is in DIR
            if link.endswith(".png"):
                assert (out / link).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(f"({p}.md)" in index for p in pages)
    assert "**FAIL**" not in index and "Size `tiny`" in index


def test_the_tiny_run_writes_a_self_contained_report(tiny_run, tmp_path):
    """Every page of the (one) tiny run, written as the command writes it."""
    write_report(tiny_run, str(tmp_path / "report"), None)
    _check_report(tmp_path / "report", [page.id for page in registry.pages()])


def test_verify_command_writes_a_self_contained_report(exe, tmp_path):
    """The installed command end to end, on one page (the whole tiny run is the fixture's,
    in process: run once, not twice)."""
    out = tmp_path / "report"
    p = subprocess.run([exe("railpad-sim"), "verify", "--out", str(out), "--size", "tiny",
                        "--page", "static"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "cases passed" in p.stdout and "FAIL" not in p.stderr
    _check_report(out, ["static"])


def test_verify_exit_code_is_one_when_a_case_fails(monkeypatch, tmp_path, capsys):
    from railpad_sim.cli.main import main
    monkeypatch.setattr(static_load_effect, "PEAK_DROP_dB", 20.0)
    rc = main(["verify", "--out", str(tmp_path), "--size", "tiny", "--page",
               "static_load_effect"])
    assert rc == 1
    index = (tmp_path / "index.md").read_text()
    assert index.count("**FAIL**") == 1 and "1 failed" in index
    assert "FAIL static_load_effect/peak_drop" in capsys.readouterr().err
