"""Grasp outcomes in the physics by predicted quality, on sparse and dense piles: the
geometric quality against the learned chance of success.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_grasps.py [--worlds 3]
        [--per-bin 8] [--seed 0] [--rigid] [--sheet empty_grasps.png]

For each pile density (sparse: one pile of 10 items on 60 x 60 cm; dense: the paper's 42
items in 3 piles), ``worlds`` seeded worlds; in each, the view from 0.6 m over the
workspace's center, its geometric grasp map (``learned_success = false``) and the default
one (the grasp-success model's chance). Two sets of grasps run, each on its own copy of
the settled world, so none disturbs another:

- up to ``per-bin`` grasps drawn at random among the item cells in each 0.2-wide bin of
  geometric quality: the success rate by bin of either prediction, with its 95 % Wilson
  interval (a reliability table);
- for every segment, the grasp each predictor would take (its highest cell in the
  segment): the success rate of the chosen grasps, before (geometric) and after (learned).

A grasp succeeds when the gripper carries at least one item to the bin (ground truth).
Also the median wall time of a grasp. ``--rigid`` builds the same worlds with the rigid
variant of the soft items (``soft_items = false``: gloves, socks, beanies and stuffed
animals as rigid shapes). The worlds are
not table1's, on which the model was fitted. ``--sheet`` draws a few of the empty grasps
of each cause (:mod:`fusebot.bench.grasp_causes`).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.grasp_causes import EmptyCause, empty_cause
from fusebot.bench.summary import wilson_interval
from fusebot.geometry import pose_look_down
from fusebot.perception import AnalyticGrasps, DepthSegmenter
from fusebot.robot import GraspCommand
from fusebot.search.views import workspace_heightmap
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario, load_scenario
from fusebot.sim.world import SettleTolerance

BINS = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0 + 1e-9])
TAU = 0.8


def densities(seed: int, soft: bool) -> dict[str, Scenario]:
    sparse = Scenario(name="sparse", workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                      tagged_distractors=0, target="toy_block", target_visibility="visible",
                      seed=seed)
    dense = load_scenario("paper-3piles-42", seed=seed)
    return {k: v.model_copy(update={"soft_items": soft})
            for k, v in (("sparse", sparse), ("dense", dense))}


#: Half-edge of an empty grasp's picture on the sheet, cells of the height map.
PICTURE_HALF = 20


@dataclass
class Empty:
    """An empty grasp for the picture sheet: its cause, the (2H, 2H, 3) color crop of the
    height map around it, and the finger pads' (2, 2) crop pixel positions."""

    cause: EmptyCause
    rgb: np.ndarray
    fingers: np.ndarray


def grasp_outcomes(scenario: Scenario, per_bin: int, rng: np.random.Generator,
                   empties: list[Empty]):
    """Of the grasps in ``scenario``'s world: the drawn ones as (geometric quality, learned
    chance, success, wall seconds), and the chosen ones as (geometric's success, learned's
    success) per segment; every empty one goes to ``empties``."""
    drawn, chosen = [], []
    with SimRobot(scenario) as robot:
        ws = robot.workspace
        robot.move_camera(pose_look_down(ws.center_m + [0.0, 0.0, 0.6]))
        hm = workspace_heightmap(robot.capture(), ws, 0.004)
        geometric = AnalyticGrasps(learned_success=False).predict(hm)
        learned = AnalyticGrasps().predict(hm)

        def succeeds(grasps, r: int, c: int) -> tuple[bool, float]:
            world = robot.generated.world.copy()
            t0 = time.perf_counter()
            command = grasps.command_at(hm, r, c)
            outcome = execute_grasp(world, command, SettleTolerance())
            if not outcome.lifted:
                empties.append(_picture(hm, command, r, c, empty_cause(outcome, command)))
            return bool(outcome.lifted), time.perf_counter() - t0

        items = np.isfinite(hm.height_m) & (np.nan_to_num(hm.height_m) > 0.01)
        for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
            rows, cols = np.nonzero(items & (geometric.quality >= lo) & (geometric.quality < hi))
            for k in rng.permutation(len(rows))[:per_bin]:
                r, c = rows[k], cols[k]
                drawn.append((float(geometric.quality[r, c]), float(learned.quality[r, c]),
                              *succeeds(geometric, r, c)))
        labels = DepthSegmenter().segment(hm)
        for m in np.unique(labels[labels > 0]):
            before, after = (np.unravel_index(np.argmax(np.where(labels == m, g.quality, -1.0)),
                                              hm.height_m.shape) for g in (geometric, learned))
            if geometric.quality[before] > 0:
                chosen.append((succeeds(geometric, *before)[0], succeeds(learned, *after)[0]))
    return drawn, chosen


def _picture(hm, command: GraspCommand, r: int, c: int, cause: EmptyCause) -> Empty:
    h = PICTURE_HALF
    rgb = np.pad(hm.rgb, ((h, h), (h, h), (0, 0)))[r : r + 2 * h, c : c + 2 * h]
    half = (command.opening_m / 2 + 0.006) / hm.cell_m
    along = np.array([np.cos(command.yaw_rad), np.sin(command.yaw_rad)]) * half  # (col, row)
    fingers = np.array([[h + along[0], h + along[1]], [h - along[0], h - along[1]]])
    return Empty(cause, rgb, fingers)


def picture_sheet(empties: list[Empty], path: Path, per_cause: int = 4) -> None:
    """A few empty grasps of each cause: the height map's colors around the grasp point
    (16 cm square, seen from above), the finger pads as white bars, a cross at the point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    causes = [c for c in EmptyCause if any(e.cause is c for e in empties)]
    fig, axes = plt.subplots(len(causes), per_cause, figsize=(2.2 * per_cause,
                                                              2.3 * len(causes)), squeeze=False)
    for row, cause in zip(axes, causes, strict=True):
        shown = [e for e in empties if e.cause is cause][:per_cause]
        for k, ax in enumerate(row):
            ax.set_axis_off()
            if k < len(shown):
                e = shown[k]
                ax.imshow(e.rgb, origin="lower")
                ax.plot(*e.fingers.T, "w|", markersize=14, markeredgewidth=4)
                ax.plot(PICTURE_HALF, PICTURE_HALF, "w+", markersize=8)
        count = sum(e.cause is cause for e in empties)
        row[0].set_title(f"{cause.value} ({count})", loc="left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _rate(ok: np.ndarray) -> str:
    low, high = wilson_interval(int(ok.sum()), int(ok.size))
    rate = ok.mean() if ok.size else float("nan")
    return f"{ok.size:3d} grasps, success {rate:.2f} [{low:.2f}, {high:.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=3)
    parser.add_argument("--per-bin", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rigid", action="store_true",
                        help="the rigid variant of the soft items (soft_items = false)")
    parser.add_argument("--sheet", type=Path, help="write a picture sheet of empty grasps")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    empties: list[Empty] = []
    for density in ("sparse", "dense"):
        drawn, chosen = [], []
        for k in range(args.worlds):
            scenario = densities(args.seed * 1000 + k, not args.rigid)[density]
            d, c = grasp_outcomes(scenario, args.per_bin, rng, empties)
            drawn, chosen = drawn + d, chosen + c
        q, p, ok, wall = (np.array(v) for v in zip(*drawn, strict=True))
        print(f"{density}: {len(drawn)} drawn grasps in {args.worlds} worlds")
        for name, pred in (("geometric quality", q), ("learned chance", p)):
            print(f"  by {name}:")
            for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
                sel = (pred >= lo) & (pred < hi)
                mean = f"mean {pred[sel].mean():.2f}, " if sel.any() else ""
                print(f"    [{lo:.1f}, {min(hi, 1.0):.1f}): {mean}{_rate(ok[sel])}")
            print(f"    >= tau {TAU}: {_rate(ok[pred >= TAU])}")
        before, after = (np.array(v, bool) for v in zip(*chosen, strict=True))
        print(f"  each segment's chosen grasp ({len(chosen)} segments):")
        print(f"    geometric (before): {_rate(before)}")
        print(f"    learned (after):    {_rate(after)}")
        print(f"  grasp wall time, median: {np.median(wall):.2f} s")
    if args.sheet:
        picture_sheet(empties, args.sheet)
        print(f"wrote {args.sheet}")


if __name__ == "__main__":
    main()
