"""The documentation's claims: numbers in README.md and docs/*.md tied to the cases that compute
them, so that ``railpad-sim verify`` fails when one drifts.

A claim is an HTML comment right after a number (invisible when the Markdown is rendered)::

    the peak drops by 14.65<!-- claim: static_load_effect/peak_drop peak_drop_dB --> dB
    Tables 1-2 within 1<!-- claim: static/table1 max_abs_deviation_pct max --> % preload

naming ``page/case`` (a case of the report) and a metric (a key of its outcome's
``metrics``), optionally followed by a rule:

- none (``=``): the number as written is the computed value rounded to the digits written:
  ``|computed - written| <= half a unit of the last written digit`` (``14.65``: 0.005;
  ``1069``: 0.5; ``5.8e-6``: 0.05e-6). Write as many digits as the run reproduces, no more.
- ``max``: the number is a bound the computed value must not exceed (``within 1 %``).
- ``min``: the number is a bound the computed value must reach (``at least 80 Hz``).

Several markers may follow one number (each checked). The number must stand right before the
marker: digits, an optional decimal part and exponent, a leading minus only after a space or an
opening bracket (so ``0.5-1`` is 1, not -1). Markers inside code (fenced blocks, inline
backticks) are ignored: that is how the documentation shows one.

At the full size every claim is checked against its computed value; at the tiny size (CI) the
values differ, so only that each claim names an existing case and a metric that case computes.
"""
from __future__ import annotations

import dataclasses
import glob
import math
import os
import re
from collections.abc import Iterable, Mapping

from .registry import pages

MARKER = re.compile(r"<!--\s*claim:\s*(?P<case>[A-Za-z0-9_]+/[A-Za-z0-9_]+)\s+"
                    r"(?P<metric>[A-Za-z0-9_]+)(?:\s+(?P<rule>max|min))?\s*-->")
#: a malformed marker: anything that opens like one
LOOSE_MARKER = re.compile(r"<!--\s*claim\b[^>]*-->")
NUMBER_AT_END = re.compile(r"(?:(?<=^)|(?<=[\s(\[{]))(?P<sign>[-\u2212])?(?P<int>\d+)"
                           r"(?:\.(?P<frac>\d+))?(?:[eE](?P<exp>[-+]?\d+))?$|"
                           r"(?P<bare>\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)$")
INLINE_CODE = re.compile(r"`[^`]*`")
RULES = ("=", "max", "min")


class ClaimError(ValueError):
    """A marker that cannot be read (no number before it, malformed)."""


@dataclasses.dataclass(frozen=True)
class Claim:
    """One marked number: where (``path``, relative to the docs root, and ``line``), the
    number as ``written``, its ``value``, ``half_unit`` (half a unit of its last digit), the
    ``case`` (``page/case``), the ``metric`` and the ``rule`` (one of :data:`RULES`)."""

    path: str
    line: int
    written: str
    value: float
    half_unit: float
    case: str
    metric: str
    rule: str

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}"

    def holds(self, computed: float) -> bool:
        """Whether ``computed`` reproduces the claim under its rule."""
        if not math.isfinite(computed):
            return False
        slack = 1e-9 * max(abs(self.value), abs(computed))     # binary representation
        if self.rule == "max":
            return computed <= self.value + slack
        if self.rule == "min":
            return computed >= self.value - slack
        return abs(computed - self.value) <= self.half_unit + slack

    def describe_rule(self) -> str:
        if self.rule == "max":
            return f"at most {self.written}"
        if self.rule == "min":
            return f"at least {self.written}"
        return f"{self.written} to the digits written (+-{self.half_unit:.3g})"


def _number(text: str) -> tuple[str, float, float]:
    """(written, value, half unit) of the number that ``text`` ends with."""
    m = NUMBER_AT_END.search(text)
    if not m:
        raise ClaimError("no number right before the marker")
    if m.group("bare"):                   # digits glued to a word or a dash: no sign
        m = NUMBER_AT_END.search(" " + m.group("bare"))
        assert m is not None
    sign = -1.0 if m.group("sign") else 1.0
    frac = m.group("frac") or ""
    exp = int(m.group("exp") or 0)
    value = sign * float(f"{m.group('int')}.{frac or '0'}e{exp}")
    written = ("-" if sign < 0 else "") + m.group(0).lstrip("-\u2212")
    return written, value, 0.5 * 10.0 ** (exp - len(frac))


def parse(text: str, path: str = "<text>") -> list[Claim]:
    """Every claim of a Markdown text (``path`` names it in messages); a marker that cannot
    be read raises :class:`ClaimError` naming ``path:line``."""
    out, fenced = [], False
    for n, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith(("```", "~~~")):
            fenced = not fenced
            continue
        if fenced:
            continue
        # inline code (`...`) shows a marker, it does not make a claim: blanked, columns kept
        line = INLINE_CODE.sub(lambda m: " " * len(m.group(0)), line)
        good = list(MARKER.finditer(line))
        if len(good) != len(LOOSE_MARKER.findall(line)):
            raise ClaimError(f"{path}:{n}: malformed claim marker (the form is "
                             "<!-- claim: page/case metric [max|min] -->)")
        for m in good:
            before = line[:m.start()]
            while True:                   # a chain of markers after one number
                tail = [x for x in MARKER.finditer(before) if x.end() == len(before)]
                if not tail:
                    break
                before = before[:tail[-1].start()]
            try:
                written, value, half = _number(before)
            except ClaimError as exc:
                raise ClaimError(f"{path}:{n}: {exc}: {m.group(0)}") from None
            out.append(Claim(path, n, written, value, half, m.group("case"), m.group("metric"),
                             m.group("rule") or "="))
    return out


def claim_files(root: str) -> list[str]:
    """The files whose claims are checked: ``README.md`` and ``docs/*.md`` under ``root``
    (not the generated report in ``docs/verification``), relative to ``root``."""
    docs = sorted(os.path.relpath(p, root) for p in glob.glob(os.path.join(root, "docs", "*.md")))
    return [p for p in ["README.md", *docs] if os.path.isfile(os.path.join(root, p))]


def read_claims(root: str) -> list[Claim]:
    """Every claim of :func:`claim_files` under ``root``, in file order."""
    out: list[Claim] = []
    for rel in claim_files(root):
        with open(os.path.join(root, rel), encoding="utf-8") as fh:
            out += parse(fh.read(), rel)
    return out


@dataclasses.dataclass(frozen=True)
class Finding:
    """A claim checked: ``computed`` (None if not computed), ``ok`` and the one-line
    ``message`` (for a failure: where, which claim, the doc's and the computed value)."""

    claim: Claim
    computed: float | None
    ok: bool
    message: str


def check(claims: Iterable[Claim], known_cases: Iterable[str],
          metrics: Mapping[str, Mapping[str, float]], values: bool) -> list[Finding]:
    """Check ``claims``: each must name one of ``known_cases`` (``page/case``, every
    registered case); if its case ran (a key of ``metrics``: ``page/case`` -> the outcome's
    metrics), the metric must be among them and, with ``values`` (the full size), its value
    must hold under the claim's rule. A claim whose case did not run (``--page``) is reported
    as not checked, ``ok``."""
    known = set(known_cases)
    out = []
    for c in claims:
        head = f"{c.where}: claim {c.case} {c.metric}"
        if c.case not in known:
            out.append(Finding(c, None, False, f"{head}: no such case (cases: page/case of "
                                               "the report's index)"))
            continue
        if c.case not in metrics:
            out.append(Finding(c, None, True, f"{head}: not checked (its page did not run)"))
            continue
        got = metrics[c.case]
        if c.metric not in got:
            out.append(Finding(c, None, False, f"{head}: the case computes no such metric "
                                               f"(it has: {', '.join(sorted(got)) or 'none'})"))
            continue
        v = float(got[c.metric])
        if not values:
            out.append(Finding(c, v, True, f"{head}: names an existing metric (value not "
                                           "checked at this size)"))
        elif c.holds(v):
            out.append(Finding(c, v, True, f"{head}: doc {c.written}, computed {v:.6g}"))
        else:
            out.append(Finding(c, v, False, f"{head}: doc says {c.written}, computed {v:.6g} "
                                            f"(rule: {c.describe_rule()})"))
    return out


def check_run(run, root: str) -> list[Finding] | None:
    """The claims under ``root`` checked against a verification ``run``
    (:class:`~railpad_sim.verification.runner.Run`): values at the full size, names only at
    the tiny size; None if ``root`` has no README.md (an installed package run elsewhere)."""
    if not os.path.isfile(os.path.join(root, "README.md")):
        return None
    known = [f"{p.id}/{c.id}" for p in pages() for c in p.cases]
    metrics = {f"{r.page.id}/{r.case.id}": r.outcome.metrics for r in run.results}
    return check(read_claims(root), known, metrics, values=run.size == "full")
