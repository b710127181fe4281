"""The documentation a clone has is whole: every relative link of the README and docs/
points at a file of the repository, and nothing sends a reader outside it (the project's
private notes are not shipped)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_links_point_inside_the_repository(page):
    text = page.read_text(encoding="utf-8")
    assert "../shared" not in text
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code is not a link
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), f"{page.name}: {target}"


def test_the_model_page_is_linked_from_the_readme():
    assert "docs/model.md" in (ROOT / "README.md").read_text(encoding="utf-8")
