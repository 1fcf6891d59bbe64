"""Grasp outcomes in the physics by predicted quality, on sparse and dense piles (issue 17).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_grasps.py [--worlds 3]
        [--per-bin 8] [--seed 0] [--soft]

For each pile density (sparse: one pile of 10 items on 60 x 60 cm; dense: the paper's 42
items in 3 piles), ``worlds`` seeded worlds; in each, the analytic grasp map of the view
from 0.6 m over the workspace's center, and up to ``per-bin`` grasps drawn at random among
the item cells in each 0.2-wide quality bin. Every grasp runs on its own copy of the
settled world, so none disturbs another. A grasp succeeds when the gripper carries at
least one item to the bin (ground truth). Prints per density and bin the grasps, the
success rate and its 95 % Wilson interval, then the rate at quality >= tau = 0.8, and the
median wall time of a grasp. ``--soft`` builds the same worlds with soft items
(``soft_items``: gloves, socks, beanies and stuffed animals articulated).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.geometry import pose_look_down
from fusebot.perception import AnalyticGrasps
from fusebot.robot import GraspCommand
from fusebot.search.episode import workspace_heightmap
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario, load_scenario
from fusebot.sim.world import SettleTolerance

BINS = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0 + 1e-9])
TAU = 0.8


def densities(seed: int, soft: bool) -> dict[str, Scenario]:
    sparse = Scenario(name="sparse", workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                      tagged_distractors=0, target="toy_block", target_visibility="visible",
                      seed=seed)  # fmt: skip
    dense = load_scenario("paper-3piles-42", seed=seed)
    return {k: v.model_copy(update={"soft_items": soft})
            for k, v in (("sparse", sparse), ("dense", dense))}  # fmt: skip


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return float("nan"), float("nan")
    p = successes / n
    center = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return center - half, center + half


def grasp_outcomes(scenario: Scenario, per_bin: int, rng: np.random.Generator):
    """(quality, success, wall seconds) of the grasps drawn in ``scenario``'s world."""
    out = []
    with SimRobot(scenario) as robot:
        ws = robot.workspace
        robot.move_camera(pose_look_down(ws.center_m + [0.0, 0.0, 0.6]))
        hm = workspace_heightmap(robot.capture(), ws, 0.004)
        grasps = AnalyticGrasps().predict(hm)
        items = np.isfinite(hm.height_m) & (np.nan_to_num(hm.height_m) > 0.01)
        for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
            rows, cols = np.nonzero(items & (grasps.quality >= lo) & (grasps.quality < hi))
            for k in rng.permutation(len(rows))[:per_bin]:
                r, c = rows[k], cols[k]
                x, y = hm.xy_m(np.array([r]), np.array([c]))[0]
                command = GraspCommand((float(x), float(y), grasps.grasp_height_m(hm, r, c)),
                                       float(grasps.angle_rad[r, c]),
                                       float(grasps.width_m[r, c]))  # fmt: skip
                world = robot.generated.world.copy()
                t0 = time.perf_counter()
                outcome = execute_grasp(world, command, SettleTolerance())
                out.append((float(grasps.quality[r, c]), bool(outcome.lifted),
                            time.perf_counter() - t0))  # fmt: skip
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=3)
    parser.add_argument("--per-bin", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--soft", action="store_true", help="soft items (soft_items = true)")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    for density in ("sparse", "dense"):
        results = []
        for k in range(args.worlds):
            scenario = densities(args.seed * 1000 + k, args.soft)[density]
            results += grasp_outcomes(scenario, args.per_bin, rng)
        q = np.array([r[0] for r in results])
        ok = np.array([r[1] for r in results])
        print(f"{density}: {len(results)} grasps in {args.worlds} worlds")
        for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
            sel = (q >= lo) & (q < hi)
            low, high = wilson(int(ok[sel].sum()), int(sel.sum()))
            rate = ok[sel].mean() if sel.any() else float("nan")
            print(f"  quality [{lo:.1f}, {min(hi, 1.0):.1f}): {sel.sum():3d} grasps, success "
                  f"{rate:.2f} [{low:.2f}, {high:.2f}]")  # fmt: skip
        sel = q >= TAU
        low, high = wilson(int(ok[sel].sum()), int(sel.sum()))
        print(f"  quality >= tau {TAU}: {sel.sum()} grasps, success {ok[sel].mean():.2f} "
              f"[{low:.2f}, {high:.2f}]")  # fmt: skip
        print(f"  grasp wall time, median: {np.median([r[2] for r in results]):.2f} s")


if __name__ == "__main__":
    main()
