"""Segmentation against the world's ground truth: depth alone, depth with color edges, and
the learned edge model, side by side.

    .venv/bin/python benchmarks/bench_perception.py [--scenes 6] [--first-seed 0]

For every scan pose of several seeded scenes (seeds ``first-seed`` on; 0-5 are the ones
the segmenters were designed on, 100-105 were looked at while choosing the thresholds,
200-205 reported them, 300-317 trained the edge model: report on others): the height map
of the frame, each segmenter's masks, and the ground-truth labels on the same cells (the
ground-truth segmentation image is projected exactly like the color image). Objects with
fewer than 60 visible cells (about 10 cm^2) are not counted. Reports recall (ground-truth objects
matched at IoU >= 0.5), precision (masks matching an object at IoU >= 0.5) and the mean
best IoU of the objects, and each segmenter's time per height map.
"""

from __future__ import annotations

import argparse

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.segmentation import evaluate, labelled_views
from fusebot.perception import DepthSegmenter


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=6)
    p.add_argument("--first-seed", type=int, default=0)
    args = p.parse_args()
    segmenters = {"depth only": DepthSegmenter(edges="thresholds", jump_m=0.008,
                                                          crease=0.0035, color_jump=0.0),
                  "depth + color edges": DepthSegmenter(edges="thresholds"),
                  "learned edges": DepthSegmenter(edges="learned")}
    seeds = range(args.first_seed, args.first_seed + args.scenes)
    for name, (recall, precision, iou, seg_s, n, masks) in evaluate(
        segmenters, labelled_views(seeds)
    ).items():
        print(f"{name:20s} seeds {seeds.start}-{seeds.stop - 1}: {n} objects, {masks} masks; "
              f"recall@0.5 {recall:.3f}  precision@0.5 {precision:.3f}  mean IoU {iou:.3f}  "
              f"{seg_s * 1000:.0f} ms/view")


if __name__ == "__main__":
    main()
