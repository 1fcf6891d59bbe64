"""Depth segmentation against the world's ground truth (issue 5).

    .venv/bin/python benchmarks/bench_perception.py [--scenes 6]

For every scan pose of several seeded scenes: the height map of the frame, the depth
segmenter's masks, and the ground-truth labels on the same cells (the ground-truth
segmentation image is projected exactly like the color image). Objects with fewer than
60 visible cells (about 10 cm^2) are not counted. Reports recall (ground-truth objects
matched at IoU >= 0.5), precision (masks matching an object at IoU >= 0.5) and the mean
best IoU of the objects, and the segmenter's time per height map.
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
    args = p.parse_args()
    segmenter = DepthSegmenter()
    all_ious, n_matched, n_masks, seg_s = [], 0, 0, []
    names = ["paper-2piles-20", "paper-3piles-25", "paper-3piles-42"]
    for k in range(args.scenes):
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
                t = time.perf_counter()
                pred = segmenter.segment(hm)
                seg_s.append(time.perf_counter() - t)
                truth = truth_hm.rgb[..., 0].astype(int) * np.isfinite(hm.height_m)
                ious, matched, masks = scores(pred, truth)
                all_ious += ious
                n_matched += matched
                n_masks += masks
    ious = np.array(all_ious)
    print(f"{len(ious)} objects, {n_masks} masks over {args.scenes} scenes x 8 views")
    recall, precision = np.mean(ious >= 0.5), n_matched / n_masks
    print(f"recall@0.5 {recall:.3f}  precision@0.5 {precision:.3f}  mean IoU {ious.mean():.3f}"
          f"  segmentation {np.median(seg_s) * 1000:.0f} ms/view")  # fmt: skip


if __name__ == "__main__":
    main()
