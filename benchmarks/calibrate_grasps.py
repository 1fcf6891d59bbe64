"""Calibrate grasp success against predicted quality, ``fusebot.policy.GraspSuccess``.

    .venv/bin/python benchmarks/calibrate_grasps.py EPISODES.jsonl [...] [--bins 10]

Reads every grasp of the given benchmark episode files (``fusebot bench`` writes them:
each action's predicted ``grasp_quality`` and whether the gripper was ``holding``
something after it), bins the predicted quality and prints, per bin, the grasps, their
mean prediction, the share that held something and the isotonic (non-decreasing) fit of
those shares, then the knots to put in ``GraspSuccess``. Use runs of development seeds
only.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.optimize import isotonic_regression


def grasps(paths: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(predicted quality, held) of every grasp in the episode files."""
    quality, held = [], []
    for path in paths:
        with open(path) as f:
            for line in f:
                record = json.loads(line)
                for action in (record.get("result") or {}).get("actions", []):
                    quality.append(action["grasp_quality"])
                    held.append(action["holding"])
    return np.asarray(quality, float), np.asarray(held, float)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("episodes", nargs="+", help="episodes.jsonl files of benchmark runs")
    p.add_argument("--bins", type=int, default=10)
    args = p.parse_args()
    quality, held = grasps(args.episodes)
    if quality.size == 0:
        raise SystemExit("episodes: no grasps in the given files")
    edges = np.linspace(0.0, 1.0, args.bins + 1)
    index = np.clip(np.digitize(quality, edges) - 1, 0, args.bins - 1)
    count = np.bincount(index, minlength=args.bins)
    rate = np.bincount(index, weights=held, minlength=args.bins) / np.maximum(count, 1)
    mean = np.bincount(index, weights=quality, minlength=args.bins) / np.maximum(count, 1)
    kept = count > 0
    fit = isotonic_regression(rate[kept], weights=count[kept]).x
    centers = (edges[:-1] + edges[1:])[kept] / 2
    print(f"{quality.size} grasps")
    print(f"{'quality':>11s} {'grasps':>7s} {'mean':>6s} {'held':>6s} {'isotonic':>9s}")
    for lo, n, m, r, f in zip(edges[:-1][kept], count[kept], mean[kept], rate[kept], fit,
                              strict=True):  # fmt: skip
        print(f"{lo:4.2f}-{lo + 1 / args.bins:4.2f} {n:7d} {m:6.2f} {r:6.2f} {f:9.2f}")
    print("quality =", tuple(round(float(c), 3) for c in centers))
    print("success =", tuple(round(float(f), 2) for f in fit))


if __name__ == "__main__":
    main()
