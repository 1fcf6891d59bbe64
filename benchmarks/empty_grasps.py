"""Why grasps lift nothing: the empty grasps of benchmark runs, per policy and cause.

    .venv/bin/python benchmarks/empty_grasps.py EPISODES.jsonl [...] [--markdown]

Reads every grasp of the given episode files (``fusebot bench`` records each action's
``lifted`` items and, for an empty grasp, its ``empty_cause``, told from the physics by
:func:`fusebot.bench.grasp_causes.empty_cause`) and prints per policy the grasps, the
share that lifted nothing, and that share split by cause (in percent of all its grasps).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict

from fusebot.bench.grasp_causes import EmptyCause


def tally(paths: list[str]) -> dict[str, Counter]:
    """{policy: Counter of "grasps", "empty" and each cause's value}."""
    counts: dict[str, Counter] = defaultdict(Counter)
    for path in paths:
        with open(path) as f:
            for line in f:
                record = json.loads(line)
                for action in (record.get("result") or {}).get("actions", []):
                    c = counts[record["policy"]]
                    c["grasps"] += 1
                    if not action["lifted"]:
                        c["empty"] += 1
                        c[action.get("empty_cause") or "unrecorded"] += 1
    return counts


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("episodes", nargs="+", help="episodes.jsonl files of benchmark runs")
    p.add_argument("--markdown", action="store_true", help="a Markdown table")
    args = p.parse_args()
    counts = tally(args.episodes)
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


if __name__ == "__main__":
    main()
