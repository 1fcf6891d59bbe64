"""Train X-Ray's occupancy network on our world, and score it on held-out worlds.

    OPENBLAS_NUM_THREADS=1 MUJOCO_GL=egl .venv/bin/python benchmarks/train_xray_network.py
        [--seed 21] [--worlds 100] [--validate-seed 22] [--validate-worlds 20]
        [--hidden 64] [--epochs 30] [--workers 2] [--views DIR]
        [--out src/fusebot/perception/weights/xray_mlp.npz]

Views, as X-Ray's code gathers them: the work-area height maps of X-Ray's own searches
(``xray``, the perfect network) of table1's worlds ``seed`` (development seeds; each
world's every step), with the target's box. Label, as X-Ray's code defines it: the cells
some hidden placement of the target covers (the support of
:func:`~fusebot.policy.xray.xray_distribution`), as each coarse cell's share. Examples:
every coarse cell in the label, and twice as many others drawn at random (seed 0). The
network (:class:`~fusebot.perception.xray_network.XRayNetwork`) is fitted with NumPy
(:func:`~fusebot.perception.perceptron.fit_perceptron`), then scored on the views of the
``validate-seed`` worlds in the form X-Ray's code reports: balanced accuracy and IoU of
the cells it puts above one half against the cells more than half in the label, and its
inference time per view. ``--views DIR`` keeps the gathered views there and reads them
back on a rerun.
"""

from __future__ import annotations

import argparse
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.episode import run_sim_episode
from fusebot.bench.suites import get_suite
from fusebot.perception import HeightMap
from fusebot.perception.perceptron import fit_perceptron
from fusebot.perception.xray_network import (
    XRayNetwork,
    coarse,
    coarse_heights,
    xray_features,
)
from fusebot.policy.xray import xray_distribution
from fusebot.sim.scenario import ScenarioError

OTHERS_PER_LABELLED = 2


def world_views(job: tuple[int, int]) -> list[tuple[HeightMap, tuple[float, float, float]]]:
    """(work-area height map, target box) at every step of X-Ray's search of table1's world
    ``index`` of ``seed`` (none if it cannot be built)."""
    seed, index = job
    scenario = get_suite("table1").scenario("untagged", index, seed)
    views, dims = [], []
    try:
        run_sim_episode(scenario, "xray",
                        truth_hook=lambda robot: dims.append(robot.target_description().dims_m),
                        on_step=lambda step, view, choice, mapping: views.append(view.heightmap))
    except ScenarioError:
        return []
    return [(hm, tuple(float(d) for d in dims[0])) for hm in views]


def gather(seed: int, worlds: int, workers: int, cache: Path | None) -> list:
    """The views of ``worlds`` worlds of ``seed``, from ``cache`` (an .npz) if it is there."""
    if cache is not None and cache.exists():
        with np.load(cache, allow_pickle=False) as f:
            n = int(f["n"])
            return [(HeightMap(tuple(f[f"origin_{k}"]), float(f[f"cell_{k}"]), f[f"height_{k}"],
                               np.zeros((*f[f"height_{k}"].shape, 3), np.uint8)),
                     tuple(f[f"dims_{k}"])) for k in range(n)]
    t0 = time.perf_counter()
    views = []
    with Pool(workers) as pool:
        for k, got in enumerate(pool.imap(world_views, [(seed, i) for i in range(worlds)])):
            views += got
            print(f"seed {seed}: world {k + 1}/{worlds}, {len(views)} views, "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"n": np.array(len(views))}
        for k, (hm, dims) in enumerate(views):
            arrays |= {f"origin_{k}": np.array(hm.origin_m), f"cell_{k}": np.array(hm.cell_m),
                       f"height_{k}": hm.height_m, f"dims_{k}": np.array(dims)}
        np.savez_compressed(cache, **arrays)
    return views


def labelled(views) -> tuple[np.ndarray, np.ndarray]:
    """(N, F) features and (N,) label shares of every coarse cell of ``views``."""
    xs, ys = [], []
    for hm, dims in views:
        x = xray_features(coarse_heights(hm.height_m, hm.cell_m), dims)
        label = coarse((xray_distribution(hm, dims) > 0).astype(float), hm.cell_m)
        xs.append(x.reshape(-1, x.shape[-1]))
        ys.append(label.ravel())
    return np.concatenate(xs), np.concatenate(ys)


def scores(net: XRayNetwork, views) -> dict[str, float]:
    """Balanced accuracy and IoU over the coarse cells of ``views``, and the median time of
    one view's distribution."""
    predicted, truth, times = [], [], []
    for hm, dims in views:
        t = time.perf_counter()
        net.distribution(hm, dims)
        times.append(time.perf_counter() - t)
        predicted.append(net.coarse_probability(hm, dims).ravel() > 0.5)
        truth.append(coarse((xray_distribution(hm, dims) > 0).astype(float),
                            hm.cell_m).ravel() > 0.5)
    p, t = np.concatenate(predicted), np.concatenate(truth)
    recall, specificity = np.mean(p[t]), np.mean(~p[~t])
    return {"balanced_accuracy": float((recall + specificity) / 2),
            "iou": float(np.sum(p & t) / max(np.sum(p | t), 1)),
            "recall": float(recall), "specificity": float(specificity),
            "cells": int(t.size), "views": len(views),
            "median_inference_s": float(np.median(times))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=21)
    p.add_argument("--worlds", type=int, default=100)
    p.add_argument("--validate-seed", type=int, default=22)
    p.add_argument("--validate-worlds", type=int, default=20)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--views", type=Path, default=None)
    p.add_argument("--out", default="src/fusebot/perception/weights/xray_mlp.npz")
    args = p.parse_args()
    def cache(seed: int) -> Path | None:
        return None if args.views is None else args.views / f"views_{seed}.npz"

    train = gather(args.seed, args.worlds, args.workers, cache(args.seed))
    held = gather(args.validate_seed, args.validate_worlds, args.workers,
                  cache(args.validate_seed))
    x, y = labelled(train)
    rng = np.random.default_rng(0)
    inside, others = np.flatnonzero(y > 0), np.flatnonzero(y == 0)
    others = rng.choice(others, size=min(len(others), OTHERS_PER_LABELLED * len(inside)),
                        replace=False)
    keep = np.concatenate([inside, others])
    print(f"seed {args.seed}: {len(train)} views, {len(y)} coarse cells, {len(inside)} in the "
          f"label; training on {len(keep)}")
    net = fit_perceptron(XRayNetwork, x[keep], y[keep], args.hidden, args.epochs)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    net.save(out)
    print(f"wrote {out}")
    for name, views in (("training", train), ("held-out", held)):
        s = scores(net, views)
        seed = args.seed if name == "training" else args.validate_seed
        print(f"{name} (seed {seed}, {s['views']} views, {s['cells']} cells): balanced "
              f"accuracy {s['balanced_accuracy']:.3f}, IoU {s['iou']:.3f} (recall "
              f"{s['recall']:.3f}, specificity {s['specificity']:.3f}); inference "
              f"{1000 * s['median_inference_s']:.1f} ms median per view")


if __name__ == "__main__":
    main()
