"""Scoring segmentation against the world's ground truth, on the world's labelled views
(``benchmarks/bench_perception.py``, ``benchmarks/train_edge_model.py``)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator

import numpy as np

from fusebot.geometry import square_scan_poses
from fusebot.perception import HeightMap, Segmenter, heightmap_from_frame
from fusebot.robot import RGBDFrame
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import load_scenario

#: Objects with fewer visible cells (about 10 cm^2 at 4 mm) are not counted.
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


#: The scenarios the views come from, by seed modulo 3.
SCENARIOS = ("paper-2piles-20", "paper-3piles-25", "paper-3piles-42")


def labelled_views(seeds: range) -> Iterator[tuple[HeightMap, np.ndarray]]:
    """(height map, (H, W) ground-truth labels: 0 table or unseen, k + 1 object k) of every
    scan pose's frame of the scenes of ``seeds`` (scenario ``SCENARIOS[seed % 3]``)."""
    for k in seeds:
        with SimRobot(load_scenario(SCENARIOS[k % 3], seed=k)) as robot:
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
                yield hm, truth_hm.rgb[..., 0].astype(int) * np.isfinite(hm.height_m)


def evaluate(
    segmenters: dict[str, Segmenter], views: Iterable[tuple[HeightMap, np.ndarray]]
) -> dict[str, tuple[float, float, float, float, int, int]]:
    """Per segmenter: recall, precision, mean IoU, median seconds per view, objects, masks."""
    stats = {name: ([], [0], [0], []) for name in segmenters}  # ious, matched, masks, times
    for hm, truth in views:
        for name, segmenter in segmenters.items():
            all_ious, n_matched, n_masks, seg_s = stats[name]
            t = time.perf_counter()
            pred = segmenter.segment(hm)
            seg_s.append(time.perf_counter() - t)
            ious, matched, masks = scores(pred, truth)
            all_ious += ious
            n_matched[0] += matched
            n_masks[0] += masks
    out = {}
    for name, (all_ious, n_matched, n_masks, seg_s) in stats.items():
        ious = np.array(all_ious)
        out[name] = (float(np.mean(ious >= 0.5)), n_matched[0] / max(n_masks[0], 1),
                     float(ious.mean()), float(np.median(seg_s)), len(ious),
                     n_masks[0])
    return out
