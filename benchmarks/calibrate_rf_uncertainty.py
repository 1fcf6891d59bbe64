"""Estimate ``LocalizerConfig.model_error_std_m``: the error of the localizer that the rest
of its covariance does not explain, on development piles.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/calibrate_rf_uncertainty.py \
        [--seed 1] [--worlds 8] [--first 100]

Piles, scan, default world and reader as ``fusebot rfid-bench``, on pile sets ``first`` ..
``first + worlds - 1`` of ``seed`` (the bench's own pile sets start at 0: calibration and
report stay apart). Each tag is localized with the model error left out; per axis, the
model error's variance is the mean squared error minus the mean variance the covariance
already gives (method of moments), x and y pooled. Prints both standard deviations and the
RMS error over std per axis before and after.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.rfid import bench_scenario
from fusebot.rf import EFFECTIVE_INDEX, LocalizerConfig, SearchVolume, localize_tags
from fusebot.search import run_scan
from fusebot.search.scan import scan_overburden
from fusebot.sim.rf_channel import tag_pose_m
from fusebot.sim.robot import SimRobot


def errors_and_variances(seed: int, worlds: int, first: int, config: LocalizerConfig):
    """(T, 3) errors, m, and (T, 3) variances along x, y, z, m^2, of every tag localized."""
    errors, variances = [], []
    for world_index in range(first, first + worlds):
        with SimRobot(bench_scenario(seed, world_index)) as robot:
            scan = run_scan(robot)
            overburden = dataclasses.replace(scan_overburden(scan, robot.workspace),
                                             effective_index=EFFECTIVE_INDEX)
            loc = localize_tags(scan.reads, SearchVolume.above(robot.workspace), None, config,
                                overburden)
            world = robot.generated.world
            for index in robot.channel.tagged_objects():
                est = loc.estimates.get(world.objects[index].tag.epc)
                if est is None or est.position_m is None:
                    continue
                errors.append(est.position_m - tag_pose_m(world, index)[0])
                variances.append(np.diag(est.covariance_m2))
        print(f"pile set {world_index}: {len(errors)} tags so far", flush=True)
    return np.array(errors), np.array(variances)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--worlds", type=int, default=8)
    parser.add_argument("--first", type=int, default=100)
    args = parser.parse_args()
    config = LocalizerConfig(model_error_std_m=(0.0, 0.0))
    err, var = errors_and_variances(args.seed, args.worlds, args.first, config)
    excess = np.mean(err**2 - var, axis=0)
    xy = float(np.sqrt(max(excess[:2].mean(), 0.0)))
    z = float(np.sqrt(max(excess[2], 0.0)))
    print(f"{len(err)} tags; model_error_std_m = ({xy:.4f}, {z:.4f})")
    for name, v in (("without", var), ("with", var + np.array([xy, xy, z]) ** 2)):
        ratio = np.sqrt(np.mean(err**2 / v, axis=0))
        print(f"RMS error / std along x, y, z {name} the model error: {np.round(ratio, 2)}")


if __name__ == "__main__":
    main()
