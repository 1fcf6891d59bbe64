"""Two benchmark folders side by side: what moved from one release to the next.

    .venv/bin/python benchmarks/compare_releases.py docs/results/release-0.1.0 \\
        docs/results/release-0.2.0 [--suites table1,num-tags]

Reads each folder's ``summary.json`` (as ``fusebot report DIR`` writes it) and prints one
Markdown table per suite: for every group and every policy both folders ran, the success
rate, the median actions of the solved worlds, the mean actions with a failure counted as
the action limit, and the actions over X-Ray's (the perfect network, paired on the worlds
both solved) and, for each RF row, over the same policy with RF off, old -> new.
The two releases ran different seeds, so their worlds differ: read a change against the
confidence intervals of each folder's own report, not as a paired difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fusebot.bench.report import RF_PAIRS
from fusebot.bench.summary import several_groups

#: Each RF row's comparison: the same policy with its RF half off, as the report pairs them.
RF_OFF = dict(RF_PAIRS)


def load_summary(folder: Path) -> dict:
    """``folder``'s summary.json: {suite: {group: {policy: statistics}}}."""
    path = folder / "summary.json"
    if not path.is_file():
        sys.exit(f"compare_releases: {path}: no summary.json (run `fusebot report {folder}`)")
    return json.loads(path.read_text())


def ratio(stats: dict | None, other: str) -> str:
    """``stats``' actions over ``other``'s on the worlds both solved, as "0.92 (57)"."""
    pair = (stats or {}).get("paired", {}).get(other)
    if not pair or pair["actions_ratio"] is None:
        return "–"
    return f"{pair['actions_ratio']:.2f} ({pair['both_solved']})"


def cells(stats: dict | None, policy: str) -> list[str]:
    """The compared columns of one release's ``stats`` for ``policy`` (– where absent)."""
    if stats is None:
        return ["–"] * 5
    p50 = stats["actions_p50"]
    return [f"{stats['successes']}/{stats['n']}", "–" if p50 is None else f"{p50:g}",
            f"{stats['actions_penalized_mean']:.2f}", ratio(stats, "xray"),
            ratio(stats, RF_OFF[policy]) if policy in RF_OFF else "–"]


def suite_table(suite: str, old: dict, new: dict) -> list[str]:
    """Markdown lines comparing one suite's groups of two summaries."""
    lines = [f"### {suite}", "",
             "| group | policy | solved | actions p50 | mean, failure = 15 | ÷ X-Ray (both) "
             "| ÷ RF off (both) |", "|---|---|---|---|---|---|---|"]
    groups = [g for g in new[suite] if g in old[suite]
              and (g != "all" or several_groups(new[suite]))]
    for group in groups:
        for policy in sorted(new[suite][group]):
            before = old[suite][group].get(policy)
            after = cells(new[suite][group][policy], policy)
            joined = [a if before is None or b == a == "–" else f"{b} → {a}"
                      for b, a in zip(cells(before, policy), after, strict=True)]
            lines.append(f"| {group} | {policy} | " + " | ".join(joined) + " |")
    return [*lines, ""]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="the earlier release's folder")
    parser.add_argument("new", type=Path, help="the later release's folder")
    parser.add_argument("--suites", default="",
                        help="comma-separated suites (default: all both ran)")
    args = parser.parse_args(argv)
    old, new = load_summary(args.old), load_summary(args.new)
    shared = [s for s in new if s in old]
    wanted = [s for s in args.suites.split(",") if s] or shared
    missing = [s for s in wanted if s not in shared]
    if missing:
        sys.exit(f"compare_releases: --suites: {', '.join(missing)} not in both folders "
                 f"(both have: {', '.join(shared) or 'none'})")
    print(f"{args.old} → {args.new}: old → new where both ran a policy, new alone otherwise.\n")
    for suite in wanted:
        print("\n".join(suite_table(suite, old, new)))


if __name__ == "__main__":
    main()
