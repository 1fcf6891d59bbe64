"""Statistics of benchmark records: success with a Wilson interval, percentiles of actions
and time over successes, a failure-penalized mean, the gap to the oracle, and paired
comparisons between the policies of a cell (McNemar's exact test on success; the action
ratio on the scenarios both solved, with a bootstrap interval); where the wall time went."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Iterable

import numpy as np
from scipy.stats import binomtest

from fusebot.bench.records import WALL_PARTS, row_name
from fusebot.search.episode import EpisodeConfig
from fusebot.search.timed_robot import MOTION_PARTS

#: The paper's percentiles (Tables I-III).
PERCENTILES = (10, 50, 90)
#: What a failed episode counts as in the failure-penalized mean: the action limit.
FAILURE_ACTIONS = EpisodeConfig().max_actions
#: Table I's bins of the distractors in a world (inclusive): the paper's 10-40 in thirds.
PILE_SIZE_BINS = {"10-19": (10, 19), "20-29": (20, 29), "30-40": (30, 40)}
#: Bootstrap resamples of the paired action ratio (fixed seed: the interval is
#: reproducible from the records).
BOOTSTRAP_RESAMPLES = 2000
#: A first grasp this close to a target, in x-y, went straight to it (a world that gives
#: its target away lets a policy that knows nothing of it do that often), meters.
NEAR_TARGET_M = 0.15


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


def first_grasp_near_target(result: dict) -> bool | None:
    """Whether an episode's first grasp lay within :data:`NEAR_TARGET_M` (x-y) of where a
    target was as the search began; None without a grasp or without that truth."""
    truth = result.get("truth")
    targets = truth.get("targets_xy_m") if isinstance(truth, dict) else None
    if not targets or not result["actions"]:
        return None
    try:
        first = np.asarray(result["actions"][0]["position_m"][:2], dtype=float)
        gaps = np.linalg.norm(np.asarray(targets, dtype=float)[:, :2] - first, axis=1)
    except (KeyError, IndexError, TypeError, ValueError):  # a record that does not say
        return None
    return bool(np.min(gaps) <= NEAR_TARGET_M)


def mcnemar_exact_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pairs: scenarios only policy A
    solved and only policy B solved (1.0 when there are none)."""
    n = only_a + only_b
    return 1.0 if n == 0 else float(binomtest(min(only_a, only_b), n, 0.5).pvalue)


def paired_ratio(pairs: list[tuple[int, int]], resamples: int = BOOTSTRAP_RESAMPLES,
                 ) -> tuple[float | None, list[float] | None]:
    """Sum of A's actions over sum of B's on paired (a, b) counts, and a percentile
    bootstrap 95 % interval over the pairs (None, None with no pairs)."""
    if not pairs:
        return None, None
    a, b = np.asarray(pairs, dtype=float).T
    picks = np.random.default_rng(0).integers(len(a), size=(resamples, len(a)))
    ratios = a[picks].sum(axis=1) / b[picks].sum(axis=1)
    return float(a.sum() / b.sum()), [float(v) for v in np.percentile(ratios, [2.5, 97.5])]


def summarize(records: list[dict]) -> dict:
    """{suite: {group or "all": {row: statistics}}} over the records that ran, a row per
    policy and run label (:func:`~fusebot.bench.records.row_name`; records
    whose scenario could not be built are counted as ``skipped`` in each group). In a
    paired suite (one world per index, each group's tags on it), each group's statistics
    also pair every policy with itself in the suite's first group (``"vs_first_group"``)."""
    cells: dict[tuple[str, str], dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    skipped: dict[tuple[str, str], set[tuple]] = defaultdict(set)
    for r in records:
        for group in (r["group"], "all"):
            if r["error"] is not None:
                skipped[r["suite"], group].add(_scenario_key(r))
            else:
                cells[r["suite"], group][row_name(r)].append(r)
    out: dict = defaultdict(dict)
    for (suite, group), by_policy in sorted(cells.items()):
        results = {p: {_scenario_key(r): r["result"] for r in rows}
                   for p, rows in by_policy.items()}
        out[suite][group] = {
            policy: _policy_stats(rows) | {"skipped": len(skipped[suite, group]),
                                           "paired": paired_comparison(results, policy)}
            for policy, rows in sorted(by_policy.items())
        }
    for suite, groups in out.items():
        _pair_with_first_group(suite, groups, cells)
    return dict(out)


def several_groups(groups: Iterable[str]) -> list[str]:
    """A suite's own groups (not "all") when it has more than one, else none: in a suite of
    one group, that group and "all" (as :func:`summarize` makes it) hold the same rows."""
    own = [g for g in groups if g != "all"]
    return own if len(own) > 1 else []


def by_pile_size(records: list[dict], suite: str = "table1") -> dict:
    """{bin: {policy: statistics}} of ``suite``'s records, binned by their scenario's
    distractors (:data:`PILE_SIZE_BINS`) and paired within each bin as :func:`summarize`
    pairs the policies of a group (records of other sizes are left out)."""
    binned = [r | {"group": b} for r in records if r["suite"] == suite
              for b, (lo, hi) in PILE_SIZE_BINS.items()
              if lo <= _distractors(r) <= hi]
    groups = summarize(binned).get(suite, {})
    return {b: groups[b] for b in PILE_SIZE_BINS if b in groups}


def _distractors(record: dict) -> float:
    """The distractors of a record's scenario (NaN where it does not say: in no bin)."""
    scenario = record.get("scenario")
    count = scenario.get("distractors") if isinstance(scenario, dict) else None
    return count if isinstance(count, int) and not isinstance(count, bool) else math.nan


def oracle_counts(records: list[dict], suite: str = "table1") -> dict[int, int]:
    """{oracle count: scenarios} over ``suite``'s built scenarios: the count (objects lying
    directly on the target + 1) is the world's, the same for every policy."""
    counts = {_scenario_key(r): r["result"]["oracle_actions"] for r in records
              if r["suite"] == suite and r["error"] is None
              and r["result"]["oracle_actions"] is not None}
    return dict(sorted(Counter(counts.values()).items()))


def _pair_with_first_group(suite: str, groups: dict, cells: dict) -> None:
    """Add ``vs_first_group`` to each policy of each group but the first of a paired suite:
    the policy against itself in the first group, world for world (by seed and index)."""
    from fusebot.bench.suites import SUITES

    if suite not in SUITES or not SUITES[suite].paired:
        return
    first = next(g for g in SUITES[suite].groups if g in groups)
    for group in groups:
        if group in (first, "all"):
            continue
        for policy, stats in groups[group].items():
            reference = cells[suite, first].get(policy, [])
            results = {"this": {_world_key(r): r["result"] for r in cells[suite, group][policy]},
                       "first": {_world_key(r): r["result"] for r in reference}}
            stats["vs_first_group"] = paired_comparison(results, "this")["first"]


def _world_key(record: dict) -> tuple:
    """A paired suite's world: the same seed and index in every group."""
    return record["seed"], record["index"]


def _scenario_key(record: dict) -> tuple:
    return record["seed"], record["group"], record["index"]


def _policy_stats(rows: list[dict]) -> dict:
    results = [r["result"] for r in rows]
    wins = [res for res in results if res["success"]]
    low, high = wilson_interval(len(wins), len(results))
    actions = [res["n_actions"] for res in wins]
    times = [episode_time_s(res) for res in wins]
    gaps = [res["n_actions"] - res["oracle_actions"] for res in wins
            if res["oracle_actions"] is not None]
    penalized = [res["n_actions"] if res["success"] else FAILURE_ACTIONS for res in results]
    steps = [a for res in results for a in res["actions"]]
    stats = {"n": len(results), "successes": len(wins), "success_rate": len(wins) / len(results),
             "success_ci95": [low, high]}
    stats |= dict(zip([f"actions_p{q}" for q in PERCENTILES], percentiles(actions), strict=True))
    stats["actions_mean"] = float(np.mean(actions)) if actions else None
    stats["actions_penalized_mean"] = float(np.mean(penalized))
    stats |= dict(zip([f"time_p{q}_s" for q in PERCENTILES], percentiles(times), strict=True))
    per_action = [episode_time_s(res) / res["n_actions"] for res in wins if res["n_actions"]]
    stats["time_per_action_p50_s"] = float(np.median(per_action)) if per_action else None
    for part in ("motion", "planning"):
        values = percentiles([res[f"{part}_time_s"] for res in wins])
        stats |= dict(zip([f"{part}_p{q}_s" for q in PERCENTILES], values, strict=True))
    split = [res["motion_parts_s"] for res in wins if res.get("motion_parts_s")]
    stats["motion_parts_p50_s"] = {part: float(np.median([m.get(part, 0.0) for m in split]))
                                   for part in MOTION_PARTS} if split else None
    stats["oracle_gap_mean"] = float(np.mean(gaps)) if gaps else None
    near = [n for res in results if (n := first_grasp_near_target(res)) is not None]
    stats["first_grasp_near_share"] = float(np.mean(near)) if near else None
    retrieved = [bool(v) for res in results for v in (res.get("retrieved") or [res["success"]])]
    stats["targets"], stats["targets_retrieved"] = len(retrieved), sum(retrieved)
    step_s = [a["planning_time_s"] for a in steps if "planning_time_s" in a]
    stats["step_p50_s"] = float(np.median(step_s)) if step_s else None
    stats["fallback_share"] = (
        sum(a.get("fallback") is not None for a in steps) / len(steps) if steps else None
    )
    timed = [r["timing"] | {"wall_s": r["wall_s"]} for r in rows if "timing" in r]
    stats["wall_s_mean"] = {part: float(np.mean([t[part] for t in timed])) for part in
                            (("wall_s", *WALL_PARTS) if timed else ())}
    built = [(r["generation"]["attempts"], r["timing"]["build_s"]) for r in rows
             if "generation" in r]
    stats["build_attempts_mean"] = float(np.mean([a for a, _ in built])) if built else None
    stats["build_s_median"] = float(np.median([b for _, b in built])) if built else None
    return stats


def paired_comparison(results: dict[str, dict[tuple, dict]], policy: str) -> dict[str, dict]:
    """``policy`` against every other policy of the cell, on the scenarios both ran: how
    many each solved alone, McNemar's exact p, and ``policy``'s actions (and its search
    and retrieval time) over the other's on the scenarios both solved, each with its
    bootstrap 95 % interval."""
    mine = results[policy]
    out = {}
    for other, theirs in sorted(results.items()):
        if other == policy:
            continue
        common = sorted(mine.keys() & theirs.keys())
        only_mine = sum(mine[k]["success"] and not theirs[k]["success"] for k in common)
        only_theirs = sum(theirs[k]["success"] and not mine[k]["success"] for k in common)
        both = [k for k in common if mine[k]["success"] and theirs[k]["success"]]
        ratio, interval = paired_ratio([(mine[k]["n_actions"], theirs[k]["n_actions"])
                                        for k in both])
        time_ratio, time_interval = paired_ratio([(episode_time_s(mine[k]),
                                                   episode_time_s(theirs[k])) for k in both])
        out[other] = {"n": len(common), "only_this": only_mine, "only_other": only_theirs,
                      "mcnemar_p": mcnemar_exact_p(only_mine, only_theirs),
                      "both_solved": len(both), "actions_ratio": ratio,
                      "actions_ratio_ci95": interval, "time_ratio": time_ratio,
                      "time_ratio_ci95": time_interval}
    return out
