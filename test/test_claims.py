"""The documentation's claims (railpad_sim/verification/claims.py): the marker parser, the
rules, the check's one-line failures, and ``railpad-sim verify`` failing on a drifted number.
The real README/docs markers are checked against a tiny run in test_verification.py."""
import pytest

from railpad_sim.verification import claims
from railpad_sim.verification.claims import ClaimError, check, parse

DOC = """# A page

Tables within 1<!-- claim: static/table1 max_abs_deviation_pct max --> % and the drop is
14.65<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB; a range
40<!-- claim: a/b lo min -->-60<!-- claim: a/b hi max --> %,
a phase of -122<!-- claim: a/b phase -->°, tiny 5.8e-6<!-- claim: a/b small --> and two at
once 2.0<!-- claim: a/b x --><!-- claim: a/b y -->.

```
9<!-- claim: in/code block -->
```
Shown, not claimed: `1<!-- claim: in/inline code -->`.
"""


def one(written, rule="="):
    marker = f"<!-- claim: p/c m{'' if rule == '=' else ' ' + rule} -->"
    (c,) = parse(f"text {written}{marker} more", "README.md")
    return c


def test_parse_reads_number_case_metric_and_rule():
    got = parse(DOC, "docs/x.md")
    assert [(c.line, c.written, c.case, c.metric, c.rule) for c in got] == [
        (3, "1", "static/table1", "max_abs_deviation_pct", "max"),
        (4, "14.65", "static_load_effect/peak_drop", "peak_drop_dB", "="),
        (5, "40", "a/b", "lo", "min"),
        (5, "60", "a/b", "hi", "max"),            # 40-60: the dash is no minus sign
        (6, "-122", "a/b", "phase", "="),
        (6, "5.8e-6", "a/b", "small", "="),
        (7, "2.0", "a/b", "x", "="),
        (7, "2.0", "a/b", "y", "=")]
    assert got[4].value == -122.0 and got[5].value == pytest.approx(5.8e-6)
    assert got[1].half_unit == pytest.approx(0.005) and got[5].half_unit == pytest.approx(5e-8)
    assert got[0].where == "docs/x.md:3"


@pytest.mark.parametrize("text, what", [
    ("no number here<!-- claim: a/b c -->", "no number right before the marker"),
    ("a 1 %<!-- claim: a/b c -->", "no number right before the marker"),
    ("x 1<!-- claim: a b -->", "malformed claim marker"),
    ("x 1<!-- claim: a/b c sometimes -->", "malformed claim marker"),
])
def test_unreadable_markers_name_file_and_line(text, what):
    with pytest.raises(ClaimError, match=f"^doc.md:2: {what}"):
        parse("first line\n" + text, "doc.md")


def test_rules():
    assert one("14.65").holds(14.6549) and one("14.65").holds(14.645)
    assert not one("14.65").holds(14.656) and not one("14.65").holds(14.64)
    assert one("1069").holds(1069.4) and not one("1069").holds(1069.6)
    assert one("5.8e-6").holds(5.84e-6) and not one("5.8e-6").holds(5.86e-6)
    assert one("-122").holds(-122.2) and not one("-122").holds(122.0)
    assert one("1", "max").holds(0.99) and one("1", "max").holds(1.0)
    assert not one("1", "max").holds(1.01)
    assert one("40", "min").holds(41.7) and not one("40", "min").holds(39.9)
    assert not one("1", "max").holds(float("nan"))


KNOWN = ["static/table1", "static_load_effect/peak_drop"]
METRICS = {"static/table1": {"max_abs_deviation_pct": 0.278},
           "static_load_effect/peak_drop": {"peak_drop_dB": 14.6512}}


def test_matching_claims_pass():
    text = ("within 0.28<!-- claim: static/table1 max_abs_deviation_pct --> %, drop "
            "14.65<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB")
    found = check(parse(text, "README.md"), KNOWN, METRICS, values=True)
    assert [f.ok for f in found] == [True, True]
    assert found[1].computed == pytest.approx(14.6512)


def test_a_drifted_number_fails_with_one_line_naming_claim_doc_and_computed():
    text = "\nthe drop is 15.0<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB"
    (f,) = check(parse(text, "README.md"), KNOWN, METRICS, values=True)
    assert not f.ok and "\n" not in f.message
    assert f.message == ("README.md:2: claim static_load_effect/peak_drop peak_drop_dB: doc says "
                         "15.0, computed 14.6512 (rule: 15.0 to the digits written (+-0.05))")
    bound = "within 0.2<!-- claim: static/table1 max_abs_deviation_pct max --> %"
    (f,) = check(parse(bound, "docs/m.md"), KNOWN, METRICS, values=True)
    assert not f.ok and "doc says 0.2, computed 0.278 (rule: at most 0.2)" in f.message


def test_unknown_case_or_metric_fails_at_every_size():
    text = ("a 1<!-- claim: static/table9 max_abs_deviation_pct --> b "
            "2<!-- claim: static/table1 mean_pct -->")
    for values in (True, False):
        a, b = check(parse(text, "README.md"), KNOWN, METRICS, values=values)
        assert not a.ok and "static/table9" in a.message and "no such case" in a.message
        assert not b.ok and "no such metric (it has: max_abs_deviation_pct)" in b.message


def test_tiny_size_checks_names_not_values():
    text = "the drop is 99<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB"
    (f,) = check(parse(text, "README.md"), KNOWN, METRICS, values=False)
    assert f.ok and "not checked at this size" in f.message


def test_a_claim_whose_page_did_not_run_is_not_checked():
    text = "the drop is 99<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB"
    (f,) = check(parse(text, "README.md"), KNOWN, {"static/table1": {}}, values=True)
    assert f.ok and f.computed is None and "not checked" in f.message


def test_claim_files_are_readme_and_docs_not_the_report(tmp_path):
    (tmp_path / "docs" / "verification").mkdir(parents=True)
    (tmp_path / "README.md").write_text("r 1<!-- claim: a/b c -->\n")
    (tmp_path / "docs" / "m.md").write_text("m 2<!-- claim: a/b c -->\n")
    (tmp_path / "docs" / "verification" / "index.md").write_text("v 3<!-- claim: a/b c -->\n")
    assert claims.claim_files(str(tmp_path)) == ["README.md", "docs/m.md"]
    assert [c.where for c in claims.read_claims(str(tmp_path))] == ["README.md:1", "docs/m.md:1"]


def _verify(tmp_path, readme, capsys):
    from railpad_sim.cli.main import main
    (tmp_path / "repo").mkdir(exist_ok=True)
    (tmp_path / "repo" / "README.md").write_text(readme)
    rc = main(["verify", "--out", str(tmp_path / "out"), "--size", "full", "--page", "static",
               "--docs", str(tmp_path / "repo")])
    return rc, capsys.readouterr()


def test_verify_fails_on_a_drifted_claim_and_passes_on_a_true_one(tmp_path, capsys):
    # the static page runs in a fraction of a second at the full size
    rc, out = _verify(tmp_path, "Table 2 within 2.5<!-- claim: static/table2 "
                                "max_abs_deviation_pct --> %\n", capsys)
    assert rc == 1
    bad = [ln for ln in out.err.splitlines() if ln.startswith("CLAIM FAIL")]
    assert len(bad) == 1 and bad[0].startswith("CLAIM FAIL README.md:1: claim static/table2 "
                                               "max_abs_deviation_pct: doc says 2.5, computed 1.9")
    assert "claims (full): 0 of 1 reproduced" in out.out
    assert "**FAIL**" in (tmp_path / "out" / "index.md").read_text()
    rc, out = _verify(tmp_path, "Table 2 within 1.97<!-- claim: static/table2 "
                                "max_abs_deviation_pct --> % and 3<!-- claim: static/table2 "
                                "max_abs_deviation_pct max --> %\n", capsys)
    assert rc == 0 and "claims (full): 2 of 2 reproduced (README.md)" in out.out
    assert "CLAIM FAIL" not in out.err


def test_verify_fails_on_an_unreadable_marker(tmp_path, capsys):
    rc, out = _verify(tmp_path, "x<!-- claim: static/table2 max_abs_deviation_pct -->\n", capsys)
    assert rc == 1 and "CLAIM FAIL README.md:1: no number right before the marker" in out.err
