"""How much each RF model's map says about where the target is, against the ceiling.

For each world of a suite (default: num-tags' 6-9 group on development seed 1), one scan
and one localization; then the occupancy distribution with every model of what the tagged
items fill: none (RF off), the paper's kernels, the body model's variants, and the truth
(the negative-RF ceiling's). Per model:

- **target mass**: the probability on the voxel columns under the target's footprint
  (what Eq. 1 scores a mask over the target by), over the same with RF off, geometric mean
  over worlds, with how many worlds it lowered (RF misleading the search);
- **removed**: the unseen volume the model takes as filled (liters), and the share of it
  that a tagged item truly fills (precision) and of the truly filled unseen volume it finds
  (recall).

    python benchmarks/rf_map_quality.py --episodes 20 --seed 1 --group 6-9

Development seeds only: the models were chosen on what this prints.
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.ceiling import TrueTagBodies
from fusebot.bench.config import RunConfig
from fusebot.bench.suites import get_suite
from fusebot.mapping import PaperKernels, TagBodyKernels, occupancy_distribution
from fusebot.search import map_scan, run_scan
from fusebot.search.scan import kernel_inputs

MODELS = {
    "paper": PaperKernels(),
    "body, whole box": TagBodyKernels(volume_share=1.0, fill_seen=False),
    "body, whole box, seen hold": TagBodyKernels(volume_share=1.0),
    "body, half its box": TagBodyKernels(volume_share=0.5, fill_seen=False),
    "body, half, seen hold": TagBodyKernels(volume_share=0.5),
    "body, quarter, seen hold": TagBodyKernels(volume_share=0.25),
    "body (default: pi/6, seen hold)": TagBodyKernels(),
}


class ScannedWorld(NamedTuple):
    """One world after the scan: what each model's map is built from, and the truth."""

    world: object  # fusebot.sim.world.World
    grid: object  # fusebot.geometry.VoxelGrid
    state: np.ndarray  # the visual map's voxel states
    C: np.ndarray  # visual uncertainty
    tags: list  # TagKernel of the other tagged items, as localized
    target: object  # TargetDescription
    truth: TrueTagBodies


@contextmanager
def scanned(scenario, config: RunConfig):
    """The :class:`ScannedWorld` of ``scenario`` (its robot closed on exit)."""
    with config.sim_robot(scenario) as robot:
        target, database = robot.target_description(), robot.tag_database()
        mapping = map_scan(run_scan(robot), robot.workspace, database, target)
        tags, _, _ = kernel_inputs(mapping.localization, database, target)
        world = robot.generated.world
        yield ScannedWorld(world, mapping.occupancy.grid, mapping.visual.state,
                           mapping.visual.uncertainty(), tags, target, TrueTagBodies(world))


def _columns_mass(P: np.ndarray, target_share: np.ndarray) -> float:
    """Probability on the voxel columns that the target occupies anywhere."""
    return float(P[target_share.max(axis=2) > 0].sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="num-tags")
    parser.add_argument("--group", default="6-9")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    suite, config = get_suite(args.suite), RunConfig()
    names = ["truth", *MODELS]
    gains: dict[str, list[float]] = {n: [] for n in names}
    removed: dict[str, list[tuple[float, float, float]]] = {n: [] for n in names}
    unseen_l: list[float] = []
    t0 = time.perf_counter()
    for k in range(args.episodes):
        scenario = suite.scenario(args.group, k, args.seed)
        with scanned(scenario, config) as (_, grid, state, C, tags, target, truth):
            target_share = truth.share(grid, [0])
            unseen_l.append(float(C.sum()) * grid.voxel_size_m**3 * 1e3)
            true_fill = C * truth.filled(grid, state, tags)
            base = _columns_mass(occupancy_distribution(grid, C, None, target).probability,
                                 target_share)
            fills = {"truth": truth.filled(grid, state, tags)}
            fills |= {n: m.filled(grid, state, tags) for n, m in MODELS.items()}
            for name, F in fills.items():
                P = occupancy_distribution(grid, C, F, target).probability
                gains[name].append(_columns_mass(P, target_share) / max(base, 1e-12))
                R = C * F
                liters = float(R.sum()) * grid.voxel_size_m**3 * 1e3
                hit = float((R * true_fill).sum())
                removed[name].append((liters, hit / max(float(R.sum()), 1e-9),
                                      hit / max(float(true_fill.sum()), 1e-9)))
        print(f"world {k}: {len(tags)} tags, target mass x "
              + ", ".join(f"{n} {gains[n][-1]:.2f}" for n in names), flush=True)
    print(f"\n{args.suite}/{args.group}, seed {args.seed}, {args.episodes} worlds, "
          f"{time.perf_counter() - t0:.0f} s; unseen space {np.mean(unseen_l):.2f} L a world")
    print(f"{'model':26s} {'target mass x (geo mean)':>24s} {'worlds lowered':>15s} "
          f"{'removed L':>10s} {'precision':>10s} {'recall':>7s}")
    for name in names:
        g = np.asarray(gains[name])
        liters, precision, recall = np.mean(removed[name], axis=0)
        print(f"{name:26s} {np.exp(np.mean(np.log(g))):24.3f} {int(np.sum(g < 0.99)):15d} "
              f"{liters:10.2f} {precision:10.2f} {recall:7.2f}")


if __name__ == "__main__":
    main()
