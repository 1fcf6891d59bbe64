"""How well the recorded grasp chance predicts what held: the reliability table of
``fusebot bench`` runs.

    .venv/bin/python benchmarks/calibrate_grasps.py EPISODES.jsonl [...] [--bins 10]

Reads every grasp of the given benchmark episode files (each action's recorded
``grasp_quality``, the chance it would hold, and whether the gripper was ``holding``
something after it) and prints, per bin of recorded chance, the grasps, their mean
chance and the share that held. ``train_grasp_success.py --calibrate`` fits the
calibration on such runs (development seeds only); this script checks it on others.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def grasps(paths: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(recorded chance, held) of every grasp in the episode files, each (N,)."""
    quality, held = [], []
    for path in paths:
        with open(path) as f:
            for line in f:
                record = json.loads(line)
                for action in (record.get("result") or {}).get("actions", []):
                    quality.append(action["grasp_quality"])
                    held.append(action["holding"])
    return np.asarray(quality, float), np.asarray(held, float)


def reliability(p: np.ndarray, y: np.ndarray, bins: int = 10) -> list[str]:
    """Lines of the reliability table of chances ``p`` (N,) against outcomes ``y`` (N,):
    per bin of chance, the grasps, their mean chance and the measured rate."""
    lines = []
    edges = np.linspace(0, 1, bins + 1)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (p >= lo) & ((p < hi) | (hi == 1.0))
        if sel.any():
            lines.append(f"  [{lo:.1f}, {hi:.1f}): {sel.sum():4d} grasps, predicted "
                         f"{p[sel].mean():.2f}, measured {y[sel].mean():.2f}")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("episodes", nargs="+", help="episodes.jsonl files of benchmark runs")
    p.add_argument("--bins", type=int, default=10)
    args = p.parse_args()
    quality, held = grasps(args.episodes)
    if quality.size == 0:
        raise SystemExit("episodes: no grasps in the given files")
    print(f"{quality.size} grasps, {held.mean():.2f} held")
    print("\n".join(reliability(quality, held, args.bins)))


if __name__ == "__main__":
    main()
