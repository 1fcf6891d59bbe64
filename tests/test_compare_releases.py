"""benchmarks/compare_releases.py on a published folder: what it prints is read from the
summaries, and a suite one folder lacks is refused in one line."""

import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
RELEASE = ROOT / "docs" / "results" / "release-0.1.0"
compare = runpy.run_path(str(ROOT / "benchmarks" / "compare_releases.py"))


def test_a_release_against_itself_moves_nothing_and_names_every_policy(capsys):
    compare["main"]([str(RELEASE), str(RELEASE), "--suites", "table1"])
    rows = [line for line in capsys.readouterr().out.splitlines()
            if line.startswith("| untagged |")]
    summary = compare["load_summary"](RELEASE)
    assert sorted(r.split(" | ")[1] for r in rows) == sorted(summary["table1"]["untagged"])
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")][2:]
        for cell in cells:
            before, _, after = cell.partition(" → ")
            assert after in ("", before), row  # the same number on both sides
    fusebot = next(r for r in rows if r.startswith("| untagged | fusebot |"))
    stats = summary["table1"]["untagged"]["fusebot"]
    assert f"{stats['successes']}/{stats['n']}" in fusebot
    assert f"{stats['paired']['xray']['actions_ratio']:.2f}" in fusebot


def test_a_suite_one_folder_lacks_is_refused_in_one_line():
    with pytest.raises(SystemExit) as stop:
        compare["main"]([str(RELEASE), str(RELEASE), "--suites", "faults"])
    assert "--suites: faults not in both folders" in str(stop.value)
    assert "\n" not in str(stop.value)
