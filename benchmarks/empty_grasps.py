"""Why grasps lift nothing: the empty grasps of benchmark runs, per policy and cause.

    .venv/bin/python benchmarks/empty_grasps.py EPISODES.jsonl [...] [--markdown]

Reads every grasp of the given episode files (``fusebot bench`` records each action's
``lifted`` items and, for an empty grasp, its ``empty_cause``, told from the physics by
:func:`fusebot.bench.grasp_causes.empty_cause`) and prints per policy the grasps, the
share that lifted nothing, and that share split by cause (in percent of all its grasps);
then per policy the episodes, how the failed ones ended (``failure_reason``) and the
median ``planning_time_s`` of an action (the searcher's whole step: perception, map
update, RF tracking, the choice).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict

import numpy as np

from fusebot.bench.grasp_causes import EmptyCause


def tally(paths: list[str]) -> tuple[dict[str, Counter], dict[str, Counter], dict[str, list]]:
    """Per policy: a Counter of "grasps", "empty" and each cause's value; a Counter of
    "episodes", "solved" and each failure reason; every action's planning seconds."""
    counts: dict[str, Counter] = defaultdict(Counter)
    endings: dict[str, Counter] = defaultdict(Counter)
    planning: dict[str, list] = defaultdict(list)
    for path in paths:
        with open(path) as f:
            for line in f:
                record = json.loads(line)
                result = record.get("result")
                if not result:
                    continue
                policy = record["policy"]
                endings[policy]["episodes"] += 1
                endings[policy][result["failure_reason"] or "solved"] += 1
                for action in result["actions"]:
                    c = counts[policy]
                    c["grasps"] += 1
                    planning[policy].append(action["planning_time_s"])
                    if not action["lifted"]:
                        c["empty"] += 1
                        c[action.get("empty_cause") or "unrecorded"] += 1
    return counts, endings, planning


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("episodes", nargs="+", help="episodes.jsonl files of benchmark runs")
    p.add_argument("--markdown", action="store_true", help="a Markdown table")
    args = p.parse_args()
    counts, endings, planning = tally(args.episodes)
    causes = [c.value for c in EmptyCause]
    if any(c["unrecorded"] for c in counts.values()):
        causes.append("unrecorded")
    short = [c.split(":")[0].split(" (")[0] for c in causes]
    if args.markdown:
        print("| policy | grasps | empty | " + " | ".join(short) + " |")
        print("|---|---|---|" + "---|" * len(causes))
    for policy, c in sorted(counts.items()):
        shares = [100 * c[k] / c["grasps"] for k in causes]
        if args.markdown:
            print(f"| {policy} | {c['grasps']} | {100 * c['empty'] / c['grasps']:.0f} % | "
                  + " | ".join(f"{s:.0f}" for s in shares) + " |")
        else:
            print(f"{policy}: {c['grasps']} grasps, {100 * c['empty'] / c['grasps']:.0f} % empty")
            for name, share, k in zip(causes, shares, causes, strict=True):
                if c[k]:
                    print(f"  {share:5.1f} %  {c[k]:4d}  {name}")

    print()
    for policy, e in sorted(endings.items()):
        ends = ", ".join(f"{n} {reason}" for reason, n in e.most_common()
                         if reason not in ("episodes", "solved"))
        print(f"{policy}: {e['solved']} / {e['episodes']} solved; failed: {ends or 'none'}; "
              f"planning per action, median {np.median(planning[policy]):.3f} s")


if __name__ == "__main__":
    main()
