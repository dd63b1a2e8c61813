"""Running the registered cases: outcomes and how long each took (no files, no printing)."""
from __future__ import annotations

import dataclasses
import time
import traceback
from collections.abc import Callable

from ..errors import ConfigError
from .case import SIZES, Case, Outcome, Page
from .registry import pages as registered_pages


@dataclasses.dataclass(frozen=True)
class CaseResult:
    page: Page
    case: Case
    outcome: Outcome
    seconds: float


@dataclasses.dataclass(frozen=True)
class Run:
    """Every case's result, the size it ran at and the total wall time (s)."""

    size: str
    results: list
    seconds: float

    @property
    def passed(self) -> bool:
        return all(r.outcome.passed for r in self.results)

    @property
    def failures(self) -> list:
        return [r for r in self.results if not r.outcome.passed]


def run_case(case: Case, size: str) -> Outcome:
    """The case's outcome; an exception inside it is a failure that says what was raised."""
    try:
        return case.run(size)
    except Exception as exc:  # a case that cannot run has not passed; the report says why
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return Outcome(False, f"raised {type(exc).__name__}: {exc} ({where.filename.split('/')[-1]}"
                              f":{where.lineno})")


def run(size: str = "full", pages: list | None = None,
        progress: Callable[[Page, Case, Outcome, float], None] | None = None) -> Run:
    """Run every case of ``pages`` (default: the registry's) at ``size``; ``progress`` is called
    after each case."""
    if size not in SIZES:
        raise ConfigError("size", size, "one of " + ", ".join(SIZES))
    start = time.monotonic()
    results = []
    for page in pages if pages is not None else registered_pages():
        for case in page.cases:
            t0 = time.monotonic()
            outcome = run_case(case, size)
            results.append(CaseResult(page, case, outcome, time.monotonic() - t0))
            if progress:
                progress(page, case, outcome, results[-1].seconds)
    return Run(size, results, time.monotonic() - start)
