"""Estimate ``LocalizerConfig.line_phase_error_rad``: how far the channel model's error bends
a straight-line scan's phase profile, from development line scans of the world.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/calibrate_line_uncertainty.py \
        [--seed 3] [--worlds 3] [--first 100] [--settings fcc-line,fcc-line-far,...]

The RF bench's pile sets ``first`` .. ``first + worlds - 1`` of ``seed`` (its own start at
0: calibration and report stay apart) are read along each line setting of
:data:`fusebot.bench.rfid.LINE_SCANS` and localized without the term. Each tag's distance
from the line is off by ``d`` with a reported std ``s`` and a curvature factor
``g = 2 lambda r^2 / (pi L^2)`` (distance ``r``, aperture ``L``); the error ``e`` is the
maximum-likelihood value of ``d ~ N(0, s^2 + (e g)^2)`` over all tags pooled. Prints it,
and per setting the share of tags within 3 std and the RMS of error over std (1 for an
honest std), before and after.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import minimize_scalar

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.rfid import LINE_SCANS, bench_scenario, read_along_line, setting
from fusebot.rf import LocalizerConfig, SearchVolume, localize_tags
from fusebot.rf.phase_model import C_M_S
from fusebot.rf.uncertainty import curvature_gain_m
from fusebot.search import run_scan
from fusebot.search.scan import scan_overburden
from fusebot.sim.rf_channel import RFChannel, tag_pose_m
from fusebot.sim.robot import SimRobot


def line_rows(seed: int, worlds: int, first: int, names: list[str]) -> list[dict]:
    """Per tag localized on a line: its setting, distance error ``d``, reported std ``s``
    and curvature factor ``g`` (meters per radian of curvature error)."""
    rows = []
    for world_index in range(first, first + worlds):
        scenario = bench_scenario(seed, world_index)
        with SimRobot(scenario) as robot:
            for name in names:
                channel, reader = setting(name)
                robot.channel = RFChannel(robot.generated.world, channel,
                                          np.random.default_rng(scenario.seed), reader)
                scan = run_scan(robot)
                reads = read_along_line(robot, LINE_SCANS[name])
                overburden = scan_overburden(scan, robot.workspace)
                config = LocalizerConfig(phase_period_rad=reader.phase_period_rad,
                                         line_phase_error_rad=0.0)
                loc = localize_tags(reads, SearchVolume.above(robot.workspace), None, config,
                                    overburden)
                world = robot.generated.world
                for index in robot.channel.tagged_objects():
                    epc = world.objects[index].tag.epc
                    est = loc.estimates.get(epc)
                    if est is None or est.line is None:
                        continue
                    line, mine = est.line, reads.select(reads.epc == epc)
                    aperture = float(np.ptp((mine.antenna_m - line.origin_m) @ line.direction))
                    wavelength = C_M_S / float(np.mean(mine.frequency_hz))
                    truth = line.of(tag_pose_m(world, index)[0])
                    rows.append({"setting": name, "d": abs(truth[1] - line.radius_m),
                                 "s": float(line.std_m[1]),
                                 "g": curvature_gain_m(wavelength, line.radius_m, aperture)})
        print(f"pile set {world_index}: {len(rows)} tags so far", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--worlds", type=int, default=3)
    parser.add_argument("--first", type=int, default=100)
    parser.add_argument("--settings", default=",".join(LINE_SCANS))
    args = parser.parse_args()
    names = args.settings.split(",")
    rows = line_rows(args.seed, args.worlds, args.first, names)
    d, s, g = (np.array([r[k] for r in rows]) for k in "dsg")

    def neg_log_likelihood(log_e: float) -> float:
        var = s**2 + (np.exp(log_e) * g) ** 2
        return float(np.sum(np.log(var) + d**2 / var))

    e = float(np.exp(minimize_scalar(neg_log_likelihood, bounds=(-8, 2), method="bounded").x))
    print(f"{len(rows)} tags; line_phase_error_rad = {e:.3f}")
    for name in names:
        mine = np.array([r["setting"] == name for r in rows])
        z_before = d[mine] / s[mine]
        z_after = d[mine] / np.sqrt(s[mine] ** 2 + (e * g[mine]) ** 2)
        print(f"  {name}: {mine.sum()} tags within 3 std {np.mean(z_before <= 3):.2f} -> "
              f"{np.mean(z_after <= 3):.2f}, RMS error / std {np.sqrt(np.mean(z_before**2)):.2f}"
              f" -> {np.sqrt(np.mean(z_after**2)):.2f}")


if __name__ == "__main__":
    main()
