"""Leak checks: does anything in how a world is built tell its target apart from the other
items it could be? Ground truth, for the benchmark only.

The world hides items in every pile alike and draws the target among those that ended
hidden (:func:`fusebot.sim.layout.plan_layout`), so given everything the camera sees, the
target is any of them with equal chance. :func:`fusebot.bench.leak_reading.world_leaks`
reads one built world as two policies that know everything the camera sees but not the
target would: "dig the deepest unseen column first" and "largest pile first" (a
:class:`WorldLeaks`, kept in the benchmark's records). :func:`leak_tests` checks over many worlds
that the target's pile is as likely as the share of hidden items each pile holds, and
that neither policy finds the target first more often than that rule predicts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

from fusebot.bench.summary import NEAR_TARGET_M

#: A first pick this close to the target, in x-y, finds it: the report's column's rule, m.
NEAR_M = NEAR_TARGET_M


@dataclass(frozen=True)
class WorldLeaks:
    """One built world as the leak checks read it (world frame, meters).

    Attributes:
        piles: how many piles it has.
        target_pile: the pile holding the (first) target.
        candidates: the items its piles were built to hide that ended occluded, the
            target among them: the items the target could be.
        candidate_piles: each candidate's pile.
        candidate_xy_m: (C, 2) where each candidate lies.
        target_xy_m: (2,) where the target lies.
        deepest_xy_m: (2,) the deepest unseen column: the top of the tallest grasp-wide
            window of the surface the camera sees.
        pile_rank: per pile, its rank by the volume under the surface the camera sees
            over it (0: the largest).
    """

    piles: int
    target_pile: int
    candidates: list[int]
    candidate_piles: list[int]
    candidate_xy_m: list[list[float]]
    target_xy_m: list[float]
    deepest_xy_m: list[float]
    pile_rank: list[int]

    def to_json(self) -> dict:
        return asdict(self)


def leak_tests(rows: list[WorldLeaks]) -> dict:
    """The checks over many worlds, each against what the rule predicts (the target is
    any of a world's candidates with equal chance):

    - ``pile``: which pile holds the target, by the pile's rank in size as the camera
      sees it, over the worlds of several piles: observed counts against the summed
      shares of the candidates, Pearson's chi-square and its p;
    - ``deepest`` and ``largest``: how often "dig the deepest unseen column first" picks
      within :data:`NEAR_M` of the target and "largest pile first" picks its pile,
      against the predicted count (the summed share of candidates its pick finds), with
      the one-sided p of finding it at least that often (Poisson-binomial).

    Beside them: the worlds, the mean candidates per world and their distribution."""
    several = [r for r in rows if r.piles > 1]
    ranks = max((r.piles for r in several), default=0)
    observed, expected = np.zeros(ranks), np.zeros(ranks)
    for r in several:
        observed[r.pile_rank[r.target_pile]] += 1
        for pile in r.candidate_piles:
            expected[r.pile_rank[pile]] += 1 / len(r.candidates)
    used = expected > 0
    chi2 = float(np.sum((observed[used] - expected[used]) ** 2 / expected[used]))
    dof = max(int(used.sum()) - 1, 1)
    deepest = [_near(r, r.deepest_xy_m) for r in rows]
    largest = [_in_largest(r) for r in rows]
    counts = np.bincount([len(r.candidates) for r in rows])
    return {
        "worlds": len(rows),
        "candidates_mean": float(np.mean([len(r.candidates) for r in rows])) if rows else None,
        "candidates_count": {int(k): int(n) for k, n in enumerate(counts) if n},
        "pile": {"worlds": len(several), "observed": observed.tolist(),
                 "expected": expected.tolist(), "chi2": chi2, "dof": dof,
                 "p": float(stats.chi2.sf(chi2, dof)) if several else None},
        "deepest": _against_rule(deepest),
        "largest": _against_rule(largest),
    }


def _near(r: WorldLeaks, xy_m) -> tuple[bool, float]:
    """(whether a pick at ``xy_m`` finds the target, the rule's chance that it does)."""
    near = np.linalg.norm(np.asarray(r.candidate_xy_m) - xy_m, axis=1) <= NEAR_M
    hit = float(np.linalg.norm(np.asarray(r.target_xy_m) - xy_m)) <= NEAR_M
    return hit, float(near.mean())


def _in_largest(r: WorldLeaks) -> tuple[bool, float]:
    """(whether the largest pile holds the target, the rule's chance that it does)."""
    largest = r.pile_rank.index(0)
    return r.target_pile == largest, float(np.mean([p == largest for p in r.candidate_piles]))


def _against_rule(picks: list[tuple[bool, float]]) -> dict:
    """Hits against the rule's chances: the observed and predicted shares and the
    one-sided p of at least the observed hits."""
    if not picks:
        return {"observed": None, "predicted": None, "p": None}
    hits = sum(hit for hit, _ in picks)
    chances = [p for _, p in picks]
    p = float(stats.poisson_binom(chances).sf(hits - 1)) if hits else 1.0
    return {"observed": hits / len(picks), "predicted": float(np.mean(chances)), "p": p}
