"""Every relative link of README.md, CONTRIBUTING.md and docs/**/*.md resolves: the file exists
and, for a ``#fragment``, the target page has a heading with that GitHub anchor."""
from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", ROOT / "CONTRIBUTING.md", *(ROOT / "docs").rglob("*.md")])

FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$", re.M)


def prose(text: str) -> str:
    """The text without fenced code blocks (where a heading or a link is only an example)."""
    return FENCE.sub("", text)


def anchors(text: str) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation other than ``-`` and ``_`` dropped,
    spaces as ``-``; a repeated anchor gets ``-1``, ``-2``, ..."""
    out: set[str] = set()
    for heading in HEADING.findall(prose(text)):
        slug = re.sub(r"[^\w\- ]", "", heading.replace("`", "").strip().lower()).replace(" ", "-")
        base, k = slug, 0
        while slug in out:
            k += 1
            slug = f"{base}-{k}"
        out.add(slug)
    return out


def links(text: str) -> list[str]:
    return LINK.findall(INLINE_CODE.sub("", prose(text)))


def test_the_pages_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in PAGES}
    assert {"README.md", "CONTRIBUTING.md", "docs/models.md", "docs/cli.md",
            "docs/nodes.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page):
    text = page.read_text()
    bad = []
    for target in links(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):       # http:, https:, mailto: ...
            continue
        path, _, fragment = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest.read_text()):
            bad.append(f"{target}: no heading with anchor #{fragment} in {dest.name}")
    assert not bad, f"{page.relative_to(ROOT)}: " + "; ".join(bad)


def test_the_anchor_rule():
    text = "# A `b.c` (d: e)\n## Moving wheels: `railpad-sim pass`\n## x\n## x\n"
    assert anchors(text) == {"a-bc-d-e", "moving-wheels-railpad-sim-pass", "x", "x-1"}
    assert links("see [a](b.md#c), `[no](x.md)`\n```\n[no](y.md)\n```\n") == ["b.md#c"]
