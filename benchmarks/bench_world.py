"""World benchmark: pile build + settle, RGB-D render, physical grasp + resettle.

    .venv/bin/python benchmarks/bench_world.py [--seeds N] [--out out/bench/world.json]

Reports medians over seeds on this machine, each scenario with rigid items and with soft
ones (``soft_items``; the same seeds, in the same run, so their ratio is what to read).
Build time is one attempt (drop every item, settle, verify visibility); generation may take
several attempts, reported separately.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.geometry import D415_640x480, square_scan_poses
from fusebot.robot import GraspCommand
from fusebot.sim.generate import generate_world
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.layout import plan_layout
from fusebot.sim.scenario import load_scenario
from fusebot.sim.world import SettleTolerance, World


def _median(xs):
    return float(np.median(xs))


def bench_scenario(name: str, seeds: int, soft: bool) -> dict:
    tol = SettleTolerance()
    attempt_s, generate_s, attempts, rgbd_s, grasp_s, n_objects = [], [], [], [], [], 0
    for seed in range(seeds):
        scenario = load_scenario(name, seed=seed).model_copy(update={"soft_items": soft})
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
        t = time.perf_counter()
        world = World(plan_layout(scenario, rng), scenario.workspace, D415_640x480)
        world.build_piles(rng, tol)
        attempt_s.append(time.perf_counter() - t)
        n_objects = len(world.objects)

        t = time.perf_counter()
        gen = generate_world(scenario)
        generate_s.append(time.perf_counter() - t)
        attempts.append(gen.attempt + 1)
        frame_rng = np.random.default_rng(0)
        for T in square_scan_poses(scenario.workspace):
            t = time.perf_counter()
            gen.camera.rgb(T, frame_rng)
            gen.camera.depth(T, frame_rng)
            rgbd_s.append(time.perf_counter() - t)
        for _ in range(3):  # grasp the highest item three times
            pos = gen.world.positions_m()
            pos[gen.world.removed, 2] = -1.0
            x, y, z = pos[int(np.argmax(pos[:, 2]))]
            t = time.perf_counter()
            execute_grasp(gen.world, GraspCommand((x, y, z), 0.0, 0.085), tol)
            grasp_s.append(time.perf_counter() - t)
        gen.camera.close()
    return {
        "scenario": f"{name}{' soft' if soft else ''}",
        "objects": n_objects,
        "seeds": seeds,
        "build_settle_s_median": _median(attempt_s),
        "build_settle_s_max": float(np.max(attempt_s)),
        "generate_s_median": _median(generate_s),
        "attempts_median": _median(attempts),
        "rgbd_frame_s_median": _median(rgbd_s),
        "grasp_resettle_s_median": _median(grasp_s),
        "grasp_resettle_s_max": float(np.max(grasp_s)),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--out", default="out/bench/world.json")
    args = p.parse_args()
    rows = [bench_scenario(n, args.seeds, soft)
            for n in ("paper-3piles-25", "paper-3piles-42") for soft in (False, True)]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))
    keys = [k for k in rows[0] if k != "scenario"]
    print(f"{'':28s}" + "".join(f"{r['scenario']:>21s}" for r in rows))
    for k in keys:
        print(f"{k:28s}" + "".join(f"{r[k]:21.3f}" for r in rows))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
