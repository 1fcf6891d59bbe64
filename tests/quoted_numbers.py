"""The numbers a page quotes, checked against the records they come from.

A quoted ratio, interval or success rate carries a marker right after it, an HTML comment
a reader does not see, naming its results folder (under ``docs/results``) and what in it:

    0.92× [0.82, 1.04]<!-- release-0.2.0: table1 fusebot ÷ xray-learned -->
    1.15× [1.05, 1.26]<!-- release-0.2.0: table1 fusebot ÷ xray-learned time -->
    0.91× [0.84, 0.96]<!-- release-0.2.0: num-tags/1-2 fusebot ÷ itself -->
    99 % [95, 100]<!-- release-0.2.0: table1 fusebot success -->
    2 / 4 / 7.2<!-- release-0.2.0: table1 fusebot actions -->
    0.76× [0.53, 1.11]<!-- release-0.2.0: soft-items soft/fusebot ÷ rigid/fusebot -->

A suite without a group is its ``all``; ``÷ itself`` is the policy against itself in the
paired suite's first group; ``A/p ÷ B/p`` pairs two groups' episodes world for world by
index (the variant suites), as :func:`fusebot.bench.summary.paired_ratio` does.
"""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

from fusebot.bench.records import read_episodes
from fusebot.bench.summary import paired_ratio

RESULTS = Path(__file__).parents[1] / "docs" / "results"
MARKER = re.compile(r"<!-- ([\w./-]+): ([^>]+?) -->")
#: A ratio with its interval, and a success rate with its interval, as the pages write them.
RATIO = re.compile(r"(\d+\.\d\d)×?\**( \(\d+\))? \[(\d+\.\d\d), (\d+\.\d\d)\]\**$")
SUCCESS = re.compile(r"(\d+) % \[(\d+), (\d+)\]\**$")
PERCENTILES = re.compile(r"([\d.]+) / ([\d.]+) / ([\d.]+)\**$")
#: What must carry a marker wherever a page writes it.
QUOTED = re.compile(r"\d+\.\d\d×?\**(?: \(\d+\))? \[\d+\.\d\d, \d+\.\d\d\]|\d+ % \[\d+, \d+\]")


@cache
def summary(folder: str) -> dict:
    return json.loads((RESULTS / folder / "summary.json").read_text())


@cache
def episodes(folder: str) -> list[dict]:
    return read_episodes(RESULTS / folder / "episodes.jsonl")[0]


def _cell(folder: str, where: str, policy: str) -> dict:
    suite, _, group = where.partition("/")
    return summary(folder)[suite][group or "all"][policy]


def expected(folder: str, spec: str) -> tuple[str, tuple[float, ...]]:
    """(the kind of number, its values) that ``spec`` names in ``folder``'s records."""
    words = spec.split()
    where = words[0]
    if "÷" in words:
        left, right = spec.split(" ", 1)[1].split(" ÷ ")
        right_words = right.split()
        if "/" in left:  # two groups of a variant suite, world for world by index
            return "ratio", _by_index(folder, where, left, right_words[0])
        cell = _cell(folder, where, left)
        pair = cell["vs_first_group"] if right_words[0] == "itself" else cell["paired"][
            right_words[0]]
        key = "time_ratio" if right_words[-1] == "time" else "actions_ratio"
        return "ratio", (pair[key], *pair[f"{key}_ci95"])
    cell = _cell(folder, where, words[1])
    if words[2] == "success":
        return "success", (cell["success_rate"], *cell["success_ci95"])
    if words[2] == "actions":
        return "percentiles", tuple(cell[f"actions_p{q}"] for q in (10, 50, 90))
    raise ValueError(f"{spec!r}: not a quoted number this checker knows")


def _by_index(folder: str, suite: str, left: str, right: str) -> tuple[float, ...]:
    (group_a, policy_a), (group_b, policy_b) = left.split("/"), right.split("/")

    def results(group: str, policy: str) -> dict[int, dict]:
        return {r["index"]: r["result"] for r in episodes(folder)
                if r["suite"] == suite and r["group"] == group and r["policy"] == policy
                and r["error"] is None}

    a, b = results(group_a, policy_a), results(group_b, policy_b)
    both = [k for k in sorted(a.keys() & b.keys()) if a[k]["success"] and b[k]["success"]]
    ratio, ci = paired_ratio([(a[k]["n_actions"], b[k]["n_actions"]) for k in both])
    return (ratio, *ci)


def check_line(text_before: str, folder: str, spec: str) -> str | None:
    """Why the number just before a marker disagrees with its records, or None."""
    kind, values = expected(folder, spec)
    before = text_before.rstrip()
    pattern = {"ratio": RATIO, "success": SUCCESS, "percentiles": PERCENTILES}[kind]
    match = pattern.search(before)
    if match is None:
        return f"{spec!r}: no {kind} just before its marker: {before[-40:]!r}"
    if kind == "ratio":
        quoted = (match[1], match[3], match[4])
        want = tuple(f"{v:.2f}" for v in values)
    elif kind == "success":
        quoted = match.groups()
        want = tuple(f"{100 * v:.0f}" for v in values)
    else:
        quoted = match.groups()
        want = tuple(_short(v) for v in values)
    if quoted != want:
        return f"{spec!r}: the page says {' / '.join(quoted)}, the records {' / '.join(want)}"
    return None


def _short(value: float) -> str:
    """A percentile as the pages write it: at most one decimal, no trailing zero."""
    text = f"{value:.1f}"
    return text.rstrip("0").rstrip(".")


def problems(page: Path) -> list[str]:
    """Every quoted number of ``page`` without a marker, and every marker whose number
    disagrees with its records."""
    out = []
    for number, line in enumerate(page.read_text().splitlines(), start=1):
        for match in QUOTED.finditer(line):
            if not MARKER.match(line, match.end()):
                out.append(f"line {number}: {match[0]!r} names no record (add a marker)")
        for marker in MARKER.finditer(line):
            why = check_line(line[: marker.start()], marker[1], marker[2])
            if why is not None:
                out.append(f"line {number}: {why}")
    return out


