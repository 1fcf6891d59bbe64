"""Statistics of benchmark records: success with a Wilson interval, percentiles of actions
and time over successes, the gap to the oracle, the paired ratio to X-Ray."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

#: The paper's percentiles (Tables I-III).
PERCENTILES = (10, 50, 90)


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % (by default) Wilson score interval of a binomial proportion; (0, 1) if n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    center = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, center - half), min(1.0, center + half)


def percentiles(values, qs=PERCENTILES) -> list[float | None]:
    """Linearly interpolated percentiles (NumPy's default); None for each if empty."""
    if len(values) == 0:
        return [None] * len(qs)
    return [float(v) for v in np.percentile(np.asarray(values, dtype=float), qs)]


def episode_time_s(result: dict) -> float:
    """Search and retrieval time (Table II): the robot's motion plus this machine's
    planning, seconds."""
    return result["motion_time_s"] + result["planning_time_s"]


def summarize(records: list[dict]) -> dict:
    """{suite: {group or "all": {policy: statistics}}} over the records that ran (records
    whose scenario could not be built are counted as ``skipped`` in each group)."""
    cells: dict[tuple[str, str], dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    skipped: dict[tuple[str, str], set[tuple]] = defaultdict(set)
    for r in records:
        for group in (r["group"], "all"):
            if r["error"] is not None:
                skipped[r["suite"], group].add(_scenario_key(r))
            else:
                cells[r["suite"], group][r["policy"]].append(r)
    out: dict = defaultdict(dict)
    for (suite, group), by_policy in sorted(cells.items()):
        xray = {_scenario_key(r): r["result"] for r in by_policy.get("xray", [])}
        out[suite][group] = {
            policy: _policy_stats(rows, xray) | {"skipped": len(skipped[suite, group])}
            for policy, rows in sorted(by_policy.items())
        }
    return dict(out)


def _scenario_key(record: dict) -> tuple:
    return record["seed"], record["group"], record["index"]


def _policy_stats(rows: list[dict], xray: dict) -> dict:
    results = [r["result"] for r in rows]
    wins = [res for res in results if res["success"]]
    low, high = wilson_interval(len(wins), len(results))
    actions = [res["n_actions"] for res in wins]
    times = [episode_time_s(res) for res in wins]
    gaps = [res["n_actions"] - res["oracle_actions"] for res in wins]
    stats = {"n": len(results), "successes": len(wins), "success_rate": len(wins) / len(results),
             "success_ci95": [low, high]}  # fmt: skip
    stats |= dict(zip([f"actions_p{q}" for q in PERCENTILES], percentiles(actions), strict=True))
    stats |= dict(zip([f"time_p{q}_s" for q in PERCENTILES], percentiles(times), strict=True))
    stats["oracle_gap_mean"] = float(np.mean(gaps)) if gaps else None
    pairs = []
    for r, res in zip(rows, results, strict=True):
        other = xray.get(_scenario_key(r))
        if res["success"] and other is not None and other["success"]:
            pairs.append((res["n_actions"], other["n_actions"]))
    stats["paired_with_xray"] = len(pairs)
    stats["actions_ratio_to_xray"] = (
        sum(a for a, _ in pairs) / sum(b for _, b in pairs) if pairs else None
    )
    return stats
