"""RF-Visual mapping benchmark: full map build and local update at 2.5 cm and 1 cm.

    .venv/bin/python benchmarks/bench_mapping.py [--repeats N]

Workspace 1.0 x 0.8 x 0.35 m; the scan of a paper-3piles-42 world (9 RGB-D frames with
D415 noise, RFID reads along the path). "Full build" = integrate the 9 frames + RF
kernels of every localized tag + FFT convolution with the target kernel + normalisation
(tag localization itself is timed by `fusebot rfid-bench`). "Local update" = re-integrate
one frame in the 10 cm cube around a grasp point and rebuild the distribution. If
`octomap-python` is installed, the same frames are also inserted into an OctoMap
(discretize=True) and its labels queried at the voxel centers, for comparison.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.geometry import Workspace, points_from_depth
from fusebot.mapping import TagBodyKernels, VisualMap, occupancy_distribution
from fusebot.rf import Quality, SearchVolume, localize_tags
from fusebot.search import run_scan, workspace_grid
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import load_scenario


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    workspace = Workspace.centered(1.0, 0.8, 0.35)
    with SimRobot(load_scenario("paper-3piles-42", seed=0)) as robot:
        scan = run_scan(robot)
        target = robot.target_description()
        database = robot.tag_database()
        grasp_frame = scan.frames[0]
    volume = SearchVolume.above(workspace)
    loc = localize_tags(scan.reads, volume, database)
    tags = [(e.position_m, np.asarray(database.get(epc).dims_m))
            for epc, e in loc.estimates.items()
            if e.quality is not Quality.TOO_FEW_READS and database.get(epc)]
    print(f"{len(scan.frames)} frames, {len(tags)} tag kernels, best of {args.repeats}")
    print(f"{'voxel':>7s} {'voxels':>9s} {'integrate':>10s} {'R + conv':>9s} {'full':>7s} "
          f"{'local':>7s} {'octomap':>8s}")
    for voxel in (0.025, 0.01):
        grid = workspace_grid(workspace, voxel)

        def integrate(grid=grid):
            vm = VisualMap(grid)
            vm.integrate(scan.frames)
            return vm

        vm = integrate()

        def fuse(vm=vm, grid=grid):
            filled = TagBodyKernels().filled(grid, vm.state, tags)
            return occupancy_distribution(grid, vm.uncertainty(), filled, target)

        def full(grid=grid):
            return fuse(integrate(), grid)

        def local(vm=vm, grid=grid):
            center = np.array([0.1, 0.05, 0.05])
            vm.local_update([grasp_frame], center - 0.05, center + 0.05)
            return fuse(vm, grid)

        t_int, t_fuse = best_of(integrate, args.repeats), best_of(fuse, args.repeats)
        t_full, t_local = best_of(full, args.repeats), best_of(local, args.repeats)
        t_octo = _octomap_s(scan.frames, grid, voxel, args.repeats)
        octo = "n/a" if t_octo is None else f"{t_octo:.3f}"
        print(f"{voxel * 100:5.1f}cm {int(np.prod(grid.shape)):9d} {t_int:10.3f} {t_fuse:9.3f} "
              f"{t_full:7.3f} {t_local:7.3f} {octo:>8s}   (seconds)")


def _octomap_s(frames, grid, voxel, repeats):
    try:
        import octomap
    except ImportError:
        return None
    clouds = [points_from_depth(f.depth_m, f.intrinsics, f.T_world_cam) for f in frames]
    centers = grid.centers_m().reshape(-1, 3)

    def run():
        tree = octomap.OcTree(voxel)
        for f, cloud in zip(frames, clouds, strict=True):
            tree.insertPointCloud(cloud, f.T_world_cam[:3, 3].copy(), -1.0, False, True)
        return tree.getLabels(centers)

    return best_of(run, repeats)


if __name__ == "__main__":
    main()
