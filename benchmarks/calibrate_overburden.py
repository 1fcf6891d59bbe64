"""Calibrate the overburden's effective refractive index, ``fusebot.rf.EFFECTIVE_INDEX``.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/calibrate_overburden.py \
        [--seed 1] [--tags 60] [--indices 1.0 1.05 1.1 1.15 1.2]

Piles are drawn as by ``fusebot rfid-bench``, from another seed (the bench reports seed 0),
with the default channel; one scan per pile set, and its reads are localized with each
candidate index. Prints the median and p90 3D error per index and the index with the
lowest p90 (ties, to 0.01 cm, go to the lower median): the value to put in
``fusebot/rf/overburden.py``.
"""

from __future__ import annotations

import argparse

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.rfid import bench_scenario, localization_rows
from fusebot.sim.rf_channel import ChannelConfig
from fusebot.sim.robot import SimRobot


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--tags", type=int, default=60, help="tags placed, at least")
    p.add_argument("--indices", type=float, nargs="+", default=[1.0, 1.05, 1.1, 1.15, 1.2])
    args = p.parse_args()
    localizers = {f"{n:.3f}": n for n in args.indices}
    rows, world_index = [], 0
    while len(rows) // len(localizers) < args.tags:
        scenario = bench_scenario(args.seed, world_index)
        with SimRobot(scenario) as robot:
            rows += localization_rows(robot, ChannelConfig(), scenario.seed, {}, localizers)
        world_index += 1
        print(f"{len(rows) // len(localizers)} tags placed", flush=True)
    print(f"{'index':>6} {'localized':>9} {'median cm':>9} {'p90 cm':>7} {'p90 occluded cm':>15}")
    p90, median = {}, {}
    for name, n in localizers.items():
        mine = [r for r in rows if r["localizer"] == name and r["error_m"] is not None]
        e = np.array([r["error_m"] for r in mine]) * 100
        occ = np.array([r["error_m"] for r in mine if r["occluded"]]) * 100
        p90[n], median[n] = np.percentile(e, 90), np.median(e)
        occ_p90 = np.percentile(occ, 90) if len(occ) else float("nan")
        print(f"{n:6.3f} {len(e):9d} {median[n]:9.2f} {p90[n]:7.2f} {occ_p90:15.2f}")
    best = min(p90, key=lambda n: (round(p90[n], 2), median[n]))
    print(f"lowest p90 (then median) at effective index {best:.3f}")


if __name__ == "__main__":
    main()
