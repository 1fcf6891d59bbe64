"""The guide's links and the paths it names lead somewhere."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md")),
         *sorted((ROOT / "docs" / "results").glob("**/README.md"))]  # fmt: skip
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
NAMED_PATH = re.compile(r"`((?:docs|benchmarks|examples|tests|src)/[^`\s|*]+)`")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_and_named_path_of_a_page_exists(page):
    text = page.read_text()
    missing = [link for link in LINK.findall(text)
               if not link.startswith(("http://", "https://", "mailto:"))
               and not (page.parent / link).exists()]  # fmt: skip
    missing += [path for path in NAMED_PATH.findall(text)
                if not any(c in path for c in "<>{}") and not (ROOT / path.rstrip("/")).exists()]
    assert missing == []


HISTORY_MARK = re.compile(r"\bissues? #?\d+|\bcommit `?[0-9a-f]{7,40}\b"
                          r"|`(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,12}`", re.IGNORECASE)
#: What a user reads; the results folders' own records name their commits.
GUIDE = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("page", GUIDE, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_users_page_names_no_issue_and_no_commit(page):
    """The guide is for users: issue numbers and commit hashes belong to the results
    folders' records (their SEED.md and provenance), not to what a user reads."""
    assert HISTORY_MARK.findall(page.read_text()) == []
