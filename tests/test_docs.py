"""The guide's links, anchors and the paths it names lead somewhere; its code runs."""

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md")),
         *sorted((ROOT / "docs" / "results").glob("**/README.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
ANCHOR = re.compile(r"\]\(([^)#\s]*)#([^)\s]+)\)")
NAMED_PATH = re.compile(r"`((?:docs|benchmarks|examples|tests|src)/[^`\s|*]+)`")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_and_named_path_of_a_page_exists(page):
    text = page.read_text()
    missing = [link for link in LINK.findall(text)
               if not link.startswith(("http://", "https://", "mailto:"))
               and not (page.parent / link).exists()]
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


def _slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: lower case, punctuation but - and _ dropped,
    spaces as -."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_anchor_of_a_page_names_a_heading(page):
    missing = []
    for target, anchor in ANCHOR.findall(page.read_text()):
        linked = (page.parent / target) if target else page
        if linked.suffix != ".md":
            continue
        headings = re.findall(r"^#+ (.+)$", linked.read_text(), re.MULTILINE)
        if anchor not in {_slug(h) for h in headings}:
            missing.append(f"{target}#{anchor}")
    assert missing == []


def test_the_policies_page_runs_its_own_policy_beside_ours():
    """docs/policies.md's code, as a user would paste it: its policy and the benchmark's
    episode on a real simulated world."""
    text = (ROOT / "docs" / "policies.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", text, re.DOTALL))
    from fusebot.bench.policies import FACTORIES

    printed, registered = io.StringIO(), dict(FACTORIES)
    try:
        with contextlib.redirect_stdout(printed):
            exec(compile(code, "docs/policies.md", "exec"), {"__name__": "policies_page"})
    finally:  # the page registers its policy; the other tests see the benchmark's own
        FACTORIES.clear()
        FACTORIES.update(registered)
    lines = printed.getvalue().split("\n")
    assert [line.split()[0] for line in lines if line] == ["tallest-first", "largest"]
    assert all(line.split()[1] in ("True", "False") and int(line.split()[2]) >= 1
               for line in lines if line)


def test_the_world_page_lists_every_kind_of_the_catalog():
    """docs/world.md's catalog table is the catalog's own (``python -m fusebot.sim.catalog``
    prints it): every kind, its size, mass, RF material and role, none missing or stale."""
    from fusebot.sim.catalog import CATALOG, catalog_table

    page = (ROOT / "docs" / "world.md").read_text()
    table = catalog_table()
    assert table in page, "docs/world.md: paste `python -m fusebot.sim.catalog`'s table"
    listed = re.findall(r"^\| `(\w+)` \|", table, re.MULTILINE)
    assert listed == list(CATALOG)


def test_the_adapters_page_gives_every_settings_range():
    """docs/adapters.md's table of settings is the configuration's own
    (``python -m fusebot.bench.config`` prints it): each number, its default and range."""
    from fusebot.bench.config import ranges_table

    assert ranges_table() in (ROOT / "docs" / "adapters.md").read_text(), (
        "docs/adapters.md: paste `python -m fusebot.bench.config`'s table")


#: The pages that quote results: each ratio, interval and success rate names its record.
QUOTING = [ROOT / "README.md", ROOT / "docs" / "paper.md", ROOT / "docs" / "benchmark.md"]


@pytest.mark.parametrize("page", QUOTING, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_number_a_page_quotes_is_its_records(page):
    """Every ratio with its interval and every success rate with its interval carries a
    marker naming its results folder and what in it (``tests/quoted_numbers.py``), and
    says what that folder's records say."""
    from quoted_numbers import problems

    assert problems(page) == []


def test_the_quoted_numbers_check_catches_a_wrong_number_and_an_unmarked_one(tmp_path):
    from quoted_numbers import problems

    page = tmp_path / "page.md"
    page.write_text("FuseBot took 0.81× [0.72, 0.91]<!-- release-0.2.0: table1 fusebot ÷ "
                    "xray-learned --> the learned network's actions, 0.74 [0.64, 0.85] the "
                    "other's; 99 % [95, 100]<!-- release-0.2.0: table1 fusebot success -->.\n")
    found = problems(page)
    assert len(found) == 2
    assert "the page says 0.81 / 0.72 / 0.91, the records 0.92 / 0.82 / 1.04" in found[1]
    assert "'0.74 [0.64, 0.85]' names no record" in found[0]


def _dotted_names(pages) -> dict[str, str]:
    """Every `fusebot.x.y` name the pages quote in code, with the first page quoting it."""
    names: dict[str, str] = {}
    for page in pages:
        for name in re.findall(r"`(fusebot(?:\.\w+)+)", page.read_text()):
            names.setdefault(name, page.name)
    return names


def test_every_fusebot_name_a_page_quotes_is_there():
    """A page's `fusebot.a.b` is a module, or a name in the longest module it starts with
    (the policies page sent users to a loop fusebot.search did not export). The results'
    pages are records of their time and are left out."""
    import importlib

    pages = [ROOT / "README.md"] + [p for p in sorted((ROOT / "docs").rglob("*.md"))
                                    if "results" not in p.parts]
    missing = []
    for name, page in _dotted_names(pages).items():
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            try:
                found = importlib.import_module(".".join(parts[:i]))
            except ModuleNotFoundError as err:
                if not err.name.startswith("fusebot"):  # an optional extra not installed
                    found = ...
                    break
                continue
            for attribute in parts[i:]:
                found = getattr(found, attribute, None)
            break
        if found is None:
            missing.append(f"{page}: {name}")
    assert not missing, missing


def test_no_source_docstring_cites_an_issue():
    """Issues close and their numbers go stale: the code says what holds and why."""
    sources = sorted([*(ROOT / "src").rglob("*.py"), *(ROOT / "benchmarks").rglob("*.py")])
    cited = [f"{path.relative_to(ROOT)}:{n}" for path in sources
             for n, line in enumerate(path.read_text().splitlines(), 1)
             if re.search(r"\bissues? \d+", line, re.IGNORECASE)]
    assert not cited, cited
