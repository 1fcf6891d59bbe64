"""Train the segmenter's edge model on the world's own labelled views.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/train_edge_model.py
        [--first-seed 300] [--scenes 48] [--hidden 64] [--epochs 30]
        [--validate-first-seed 0 --validate-scenes 6]
        [--out src/fusebot/perception/weights/edge_mlp.npz]

Views: every scan pose of scenes ``first-seed`` on (``fusebot.bench.segmentation.labelled_views``).
Examples: every edge between two seen item cells; positive where the ground truth puts the
two cells on different items; the negatives subsampled to six per positive. A two-layer
perceptron (NumPy, Adam, seed 0, cross-entropy) learns them; the weights are written as
plain arrays. Then the segmenter with the new model is scored on the validation scenes
(the design scenes 0-5 by default) at several edge probabilities, to choose one.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.segmentation import evaluate, labelled_views
from fusebot.perception import DepthSegmenter
from fusebot.perception.edge_model import FEATURES, EdgeModel, edge_features
from fusebot.perception.perceptron import fit_perceptron

NEGATIVES_PER_POSITIVE = 6


def examples(views, table_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, F) features and (N,) 0/1 labels of the item-item edges of ``views``."""
    xs, ys = [], []
    for hm, truth in views:
        for axis, (features, mask) in enumerate(edge_features(hm.height_m, hm.rgb, table_m)):
            m = truth.shape[axis]
            a = np.take(truth, np.arange(m - 1), axis=axis)
            b = np.take(truth, np.arange(1, m), axis=axis)
            use = mask & (a > 0) & (b > 0)
            xs.append(features[use])
            ys.append((a != b)[use].astype(float))
    return np.concatenate(xs), np.concatenate(ys)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--first-seed", type=int, default=300)
    p.add_argument("--scenes", type=int, default=48)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--validate-first-seed", type=int, default=0)
    p.add_argument("--validate-scenes", type=int, default=6)
    p.add_argument("--out", default="src/fusebot/perception/weights/edge_mlp.npz")
    args = p.parse_args()
    table_m = DepthSegmenter().table_m
    train = range(args.first_seed, args.first_seed + args.scenes)
    x, y = examples(labelled_views(train), table_m)
    rng = np.random.default_rng(0)
    pos, neg = np.flatnonzero(y == 1), np.flatnonzero(y == 0)
    neg = rng.choice(neg, size=min(len(neg), NEGATIVES_PER_POSITIVE * len(pos)), replace=False)
    keep = np.concatenate([pos, neg])
    print(f"scenes {train.start}-{train.stop - 1}: {len(y)} item edges, {len(pos)} boundaries;"
          f" training on {len(keep)} ({', '.join(FEATURES)})")
    model = fit_perceptron(EdgeModel, x[keep], y[keep], args.hidden, args.epochs)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    print(f"wrote {out}")
    validate = range(args.validate_first_seed, args.validate_first_seed + args.validate_scenes)
    views = list(labelled_views(validate))
    base = DepthSegmenter(edge_weights=str(out))
    with_model = {f"edge probability {q}": dataclasses.replace(base, edge_probability=q)
                  for q in (0.2, 0.3, 0.4, 0.5)}
    for name, (recall, precision, iou, *_) in evaluate(with_model, views).items():
        print(f"validation scenes {validate.start}-{validate.stop - 1}, {name}: recall "
              f"{recall:.3f}, precision {precision:.3f}, mean IoU {iou:.3f}")


if __name__ == "__main__":
    main()
