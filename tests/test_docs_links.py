"""Every relative link of the user docs (README.md, docs/*.md) names a file of the repository.

Figures move when shipped weights are replaced (docs/results/shipped/weights_<day>/): a link
left pointing at the old place would send a reader to nothing."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")  # [text](target) and ![alt](target)


def relative_links(page: Path) -> list[str]:
    """The link targets of ``page`` that are paths in the repository (no URL, no anchor only)."""
    targets = []
    for target in LINK.findall(page.read_text(encoding="utf-8")):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # https:, mailto:, in-page anchors
        targets.append(target.split("#", 1)[0])
    return targets


def test_the_link_pattern_finds_relative_links_only(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("[a](results/x.md) ![b](results/y.png) [c](https://example.org) [d](#top) "
                    "[e](other.md#section)\n")
    assert relative_links(page) == ["results/x.md", "results/y.png", "other.md"]


@pytest.mark.parametrize("page", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_names_an_existing_file(page):
    missing = [t for t in relative_links(page) if not (page.parent / t).exists()]
    assert not missing, f"{page.relative_to(ROOT)} links to missing files: {missing}"
