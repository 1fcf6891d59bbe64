"""benchmarks/compare_runs.py on published records: two runs of the same worlds paired
world by world, and a folder that is not a benchmark's refused in one line."""

import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
STUDY = ROOT / "docs" / "results" / "studies" / "several-targets"
compare = runpy.run_path(str(ROOT / "benchmarks" / "compare_runs.py"))


def _rows(capsys) -> dict[str, list[str]]:
    return {cells[2]: cells for line in capsys.readouterr().out.splitlines()
            if line.startswith("| multi-target |")
            for cells in [[c.strip() for c in line.strip("|").split("|")]]}


def test_a_run_against_itself_moves_nothing(capsys):
    compare["main"]([str(STUDY / "k3-514234019"), str(STUDY / "k3-514234019")])
    rows = _rows(capsys)
    assert sorted(rows) == ["fusebot", "fusebot-in-turn", "oracle"]
    for cells in rows.values():
        assert cells[3] == "20" and cells[4].startswith("0 / 0 (1.00)")
        assert cells[5].startswith("1.00 [1.00, 1.00]")


def test_two_commits_on_the_same_worlds_pair_order_by_order(capsys):
    """The refit rule's run against the one before it, as the study page quotes them:
    one after another lost three orders and gained none."""
    compare["main"]([str(STUDY / "k3-514234019"), str(STUDY / "k3-514234019-refit")])
    rows = _rows(capsys)
    assert sorted(rows) == ["fusebot", "fusebot-in-turn"]  # the oracle ran before only
    assert rows["fusebot-in-turn"][4] == "3 / 0 (0.25)"
    assert rows["fusebot"][5].endswith("(20)") and rows["fusebot-in-turn"][5].endswith("(16)")


@pytest.mark.parametrize(("folder", "says"), [("", "no episodes.jsonl"),
                                             ("nowhere", "no such folder")])
def test_a_folder_without_episodes_is_refused_in_one_line(tmp_path, folder, says):
    with pytest.raises(SystemExit) as stop:
        compare["main"]([str(tmp_path / folder), str(STUDY / "k3-514234019")])
    assert says in str(stop.value) and "\n" not in str(stop.value)
