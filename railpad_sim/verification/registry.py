"""The report's pages, in order: one module of :mod:`railpad_sim.verification.pages` each.

A new model adds its page by adding a module there that defines ``PAGE`` (a
:class:`~railpad_sim.verification.case.Page`) and its name here; a test checks that every
module in ``pages/`` is listed.
"""
from __future__ import annotations

import importlib

from .case import Page

PAGE_MODULES = ("static_tables", "continuous_beam", "static_load_effect", "time_domain",
                "nonlinear_pads", "moving_loads", "moving_wheels", "timoshenko",
                "track_models", "track_features", "rail_joints", "vehicle",
                "travelling_window")


def pages(only: tuple[str, ...] = ()) -> list[Page]:
    """The registered pages (those whose id is in ``only``, if given), in report order."""
    out = []
    for name in PAGE_MODULES:
        page = importlib.import_module(f"{__package__}.pages.{name}").PAGE
        if not only or page.id in only:
            out.append(page)
    return out
