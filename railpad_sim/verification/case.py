"""What a verification case is: a reference, a tolerance and why, and a run that judges."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence

#: report sizes: ``tiny`` (CI, seconds: fewer frequencies and time-domain points) and ``full``
#: (every number the README quotes)
SIZES = ("tiny", "full")


@dataclasses.dataclass(frozen=True)
class Table:
    """A table of the report: column headings and rows of already formatted cells."""

    header: Sequence[str]
    rows: Sequence[Sequence[str]]


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What a case's run found: ``passed``, the ``measured`` headline (one sentence with
    numbers and units), an optional ``table`` (reference and model side by side), an
    optional ``figure`` (a function that draws onto a matplotlib Figure it is given) and
    ``metrics``: named computed values (the unit in the name) that the documentation's claims
    cite (:mod:`railpad_sim.verification.claims`)."""

    passed: bool
    measured: str
    table: Table | None = None
    figure: Callable | None = None
    metrics: Mapping[str, float] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Case:
    """One comparison. ``reference``: what the model is compared with and where it comes from;
    ``tolerance``: the allowed deviation; ``why``: the argument for that tolerance; ``run``:
    ``run(size) -> Outcome`` (``size`` one of :data:`SIZES`), computing only (no files, no
    printing)."""

    id: str
    title: str
    reference: str
    tolerance: str
    why: str
    run: Callable[[str], Outcome]


@dataclasses.dataclass(frozen=True)
class Page:
    """The cases of one model, in report order; ``intro`` says what the model is."""

    id: str
    title: str
    intro: str
    cases: Sequence[Case]

    def case(self, case_id: str) -> Case:
        for c in self.cases:
            if c.id == case_id:
                return c
        raise KeyError(f"page {self.id!r} has no case {case_id!r}")
