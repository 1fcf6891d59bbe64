"""Two runs of the same suite and seed, paired world by world: what a change moved.

    .venv/bin/python benchmarks/compare_runs.py BEFORE AFTER

BEFORE and AFTER are benchmark folders (their ``episodes.jsonl``) run on the same worlds,
for example from two commits with the same ``--suite``, ``--seed`` and ``--world-cache``.
For every group and row both ran, prints AFTER against BEFORE on the worlds both ran:
successes only each had with McNemar's exact p, and AFTER's actions and time over
BEFORE's on the worlds both solved, with bootstrap 95 % intervals over the worlds.
Different seeds are different worlds: use ``compare_releases.py`` for those.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from fusebot.bench.records import read_episodes, row_name
from fusebot.bench.summary import paired_comparison


def results_by_row(folder: Path) -> dict[tuple[str, str, str], dict[tuple, dict]]:
    """{(suite, group, row): {(seed, index): result}} of ``folder``'s episodes that ran."""
    path = folder / "episodes.jsonl"
    if not folder.is_dir():
        raise SystemExit(f"{folder}: no such folder")
    if not path.is_file():
        raise SystemExit(f"{folder}: no episodes.jsonl (not a benchmark folder)")
    records, _ = read_episodes(path)
    out: dict[tuple[str, str, str], dict[tuple, dict]] = defaultdict(dict)
    for r in records:
        if r["error"] is None:
            out[r["suite"], r["group"], row_name(r)][r["seed"], r["index"]] = r["result"]
    return out


def _interval(ratio: float | None, ci: list[float] | None) -> str:
    return "–" if ratio is None else f"{ratio:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path, help="the benchmark folder of the run before")
    parser.add_argument("after", type=Path,
                        help="the benchmark folder of the run after, on the same worlds")
    args = parser.parse_args(argv)
    before, after = results_by_row(args.before), results_by_row(args.after)
    if not before.keys() & after.keys():
        raise SystemExit("before, after: no suite, group and row ran in both")
    print("| suite | group | row | worlds | solved only before / only after (McNemar p) "
          "| actions after ÷ before (both solved) | time, likewise |")
    print("|---|---|---|---|---|---|---|")
    for key in sorted(before.keys() & after.keys()):
        pair = paired_comparison({"after": after[key], "before": before[key]}, "after")["before"]
        actions = _interval(pair["actions_ratio"], pair["actions_ratio_ci95"])
        time = _interval(pair["time_ratio"], pair["time_ratio_ci95"])
        print(f"| {' | '.join(key)} | {pair['n']} | {pair['only_other']} / {pair['only_this']} "
              f"({pair['mcnemar_p']:.2f}) | {actions} ({pair['both_solved']}) | {time} |")


if __name__ == "__main__":
    main()
