"""Segmentation against the world's ground truth (issues 5 and 17), depth alone and depth
with color edges side by side.

    .venv/bin/python benchmarks/bench_perception.py [--scenes 6] [--first-seed 0]

For every scan pose of several seeded scenes (seeds ``first-seed`` on; 0-5 are the ones
the segmenter was designed on and 100-105 were looked at while choosing it: report on
others): the height map of the frame, each segmenter's masks, and the ground-truth labels
on the same cells (the ground-truth segmentation image is projected exactly like the color
image). Objects with fewer than
60 visible cells (about 10 cm^2) are not counted. Reports recall (ground-truth objects
matched at IoU >= 0.5), precision (masks matching an object at IoU >= 0.5) and the mean
best IoU of the objects, and each segmenter's time per height map.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.geometry import square_scan_poses
from fusebot.perception import DepthSegmenter, heightmap_from_frame
from fusebot.robot import RGBDFrame
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import load_scenario

MIN_CELLS = 60


def scores(pred: np.ndarray, truth: np.ndarray) -> tuple[list[float], int, int]:
    """Best IoU of every ground-truth object, masks matched, masks in all."""
    ious, matched = [], set()
    objects = [t for t in np.unique(truth) if t > 0 and np.sum(truth == t) >= MIN_CELLS]
    masks = [m for m in np.unique(pred) if m > 0]
    for t in objects:
        gt = truth == t
        best, best_m = 0.0, None
        for m in np.unique(pred[gt]):
            if m == 0:
                continue
            p = pred == m
            iou = np.sum(gt & p) / np.sum(gt | p)
            if iou > best:
                best, best_m = iou, m
        ious.append(best)
        if best >= 0.5:
            matched.add(best_m)
    return ious, len(matched), len(masks)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=6)
    p.add_argument("--first-seed", type=int, default=0)
    args = p.parse_args()
    segmenters = {"depth only (issue 5)": DepthSegmenter(jump_m=0.008, crease=0.0035,
                                                          color_jump=0.0),
                  "depth + color edges": DepthSegmenter()}  # fmt: skip
    stats = {name: ([], [0], [0], []) for name in segmenters}  # ious, matched, masks, times
    names = ["paper-2piles-20", "paper-3piles-25", "paper-3piles-42"]
    for k in range(args.first_seed, args.first_seed + args.scenes):
        with SimRobot(load_scenario(names[k % 3], seed=k)) as robot:
            ws = robot.workspace
            lo, hi = (ws.x_min_m, ws.y_min_m), (ws.x_max_m, ws.y_max_m)
            camera = robot.generated.camera
            for T in square_scan_poses(ws):
                robot.move_camera(T)
                frame = robot.capture()
                labels = camera.segmentation(T) + 1  # 0: table and background
                coded = np.zeros((*labels.shape, 3), np.uint8)
                coded[..., 0] = labels
                truth_hm = heightmap_from_frame(
                    RGBDFrame(coded, frame.depth_m, T, frame.intrinsics), lo, hi
                )
                hm = heightmap_from_frame(frame, lo, hi)
                truth = truth_hm.rgb[..., 0].astype(int) * np.isfinite(hm.height_m)
                for name, segmenter in segmenters.items():
                    all_ious, n_matched, n_masks, seg_s = stats[name]
                    t = time.perf_counter()
                    pred = segmenter.segment(hm)
                    seg_s.append(time.perf_counter() - t)
                    ious, matched, masks = scores(pred, truth)
                    all_ious += ious
                    n_matched[0] += matched
                    n_masks[0] += masks
    seeds = f"seeds {args.first_seed}-{args.first_seed + args.scenes - 1}"
    for name, (all_ious, n_matched, n_masks, seg_s) in stats.items():
        ious = np.array(all_ious)
        recall, precision = np.mean(ious >= 0.5), n_matched[0] / max(n_masks[0], 1)
        print(f"{name:20s} {seeds}: {len(ious)} objects, {n_masks[0]} masks; recall@0.5 "
              f"{recall:.3f}  precision@0.5 {precision:.3f}  mean IoU {ious.mean():.3f}  "
              f"{np.median(seg_s) * 1000:.0f} ms/view")  # fmt: skip


if __name__ == "__main__":
    main()
