"""One world's RF-Visual map without RF, with the paper's kernels, with the body model and
with the truth (the negative-RF ceiling), top-down: what each takes the tagged items to
fill of the unseen space (top row) and the target's distribution it leaves (bottom row).

    python benchmarks/picture_rf_map.py --index 3 --out docs/results/rf/rf_map_6-9.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from rf_map_quality import scanned  # noqa: E402

from fusebot.bench.config import RunConfig  # noqa: E402
from fusebot.bench.suites import get_suite  # noqa: E402
from fusebot.mapping import PaperKernels, TagBodyKernels, occupancy_distribution  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="num-tags")
    parser.add_argument("--group", default="6-9")
    parser.add_argument("--index", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("out/rf_map.png"))
    args = parser.parse_args()
    scenario = get_suite(args.suite).scenario(args.group, args.index, args.seed)
    with scanned(scenario, RunConfig()) as (world, grid, state, C, tags, target, truth):
        fills = {"RF off": None,
                 "paper's kernels": PaperKernels().filled(grid, state, tags),
                 "body model (default)": TagBodyKernels().filled(grid, state, tags),
                 "truth (ceiling)": truth.filled(grid, state, tags)}
        target_xy = world.positions_m()[0, :2]
        fig, axes = plt.subplots(2, 4, figsize=(16, 7.4))
        extent = (grid.origin_m[0], grid.origin_m[0] + grid.shape[0] * grid.voxel_size_m,
                  grid.origin_m[1], grid.origin_m[1] + grid.shape[1] * grid.voxel_size_m)
        v = grid.voxel_size_m**3 * 1e3
        for col, (name, F) in enumerate(fills.items()):
            P = occupancy_distribution(grid, C, F, target).probability
            removed = np.zeros(grid.shape[:2]) if F is None else (C * F).sum(axis=2) * v
            on_target = P[truth.share(grid, [0]).max(axis=2) > 0].sum()
            for row, (image, title) in enumerate(
                    [(removed, f"{name}\nremoves {removed.sum():.2f} L of unseen space"),
                     (P.sum(axis=2), f"{name}\non the target's columns {on_target:.3f}")]):
                ax = axes[row, col]
                shown = ax.imshow(image.T, origin="lower", extent=extent, cmap="magma",
                                  vmin=0, vmax=(0.1 if row == 0 else None))
                ax.plot(*target_xy, "*", color="lime", ms=14, mec="k")
                for t in tags:
                    ax.plot(*t.position_m[:2], "x", color="cyan", ms=7, mew=2)
                ax.set_title(title, fontsize=9)
                fig.colorbar(shown, ax=ax, shrink=0.8)
        axes[0, 0].set_ylabel("taken as a tagged item's body\n(L per column)")
        axes[1, 0].set_ylabel("target probability\n(per column)")
        fig.suptitle(f"{scenario.name} (seed {args.seed}): {len(tags)} tags localized "
                     "(cyan x); the untagged target (green star, truth)")
        fig.tight_layout()
        args.out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.out, dpi=100)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
