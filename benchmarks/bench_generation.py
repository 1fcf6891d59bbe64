"""Generation benchmark: does every seed of every bundled scenario build, and how long?

    .venv/bin/python benchmarks/bench_generation.py [--seeds N] [--workers K]
        [--suite NAME --seed S] [--target KIND] [--rigid] [--out out/bench/generation.json]

Builds seeds 0..N-1 of each bundled scenario (what ``fusebot demo --seed S`` builds), or
with ``--suite`` the first N draws per group of that suite at suite seed S (what
``fusebot bench`` builds; a draw that does not build is a ``skipped`` scenario), and
reports how many built, the attempts they took and the build time (every attempt
included). A scenario that does not build is listed with the generator's message.
``--target`` and ``--rigid`` change every scenario's target and ``soft_items`` (can a
beanie be hidden under rigid piles?).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np


def build(scenario) -> dict:
    """Generate one scenario; its outcome, attempts and wall time."""
    import fusebot.sim  # noqa: F401  (GL backend, in the worker process)
    from fusebot.sim.generate import generate_world
    from fusebot.sim.scenario import ScenarioError

    row = {"scenario": scenario.name.rsplit("/", 1)[0], "seed": scenario.seed}
    t0 = time.perf_counter()
    try:
        built = generate_world(scenario)
    except ScenarioError as err:
        return row | {"built": False, "error": str(err), "s": time.perf_counter() - t0}
    built.camera.close()
    return row | {"built": True, "attempts": built.attempt + 1, "s": time.perf_counter() - t0}


def main() -> None:
    from fusebot.bench.suites import get_suite
    from fusebot.sim.scenario import bundled_scenario_names, load_scenario, scenario_from_dict

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="seeds, or draws per suite group")
    p.add_argument("--suite", default=None, help="build a suite's draws instead")
    p.add_argument("--seed", type=int, default=0, help="the suite's seed")
    p.add_argument("--target", default=None, help="every scenario's target kind")
    p.add_argument("--rigid", action="store_true",
                   help="the rigid variant of the soft items (soft_items = false)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="out/bench/generation.json")
    args = p.parse_args()
    if args.suite:
        tasks = [sc for _, _, sc in get_suite(args.suite).scenarios(args.seeds, args.seed)]
    else:
        tasks = [load_scenario(n, seed=k) for n in bundled_scenario_names()
                 for k in range(args.seeds)]  # fmt: skip
    # Only what was asked: a suite's own rigid group stays rigid without --rigid.
    change = ({"soft_items": False} if args.rigid else {}) | (
        {"target": args.target} if args.target else {})
    if change:
        tasks = [scenario_from_dict(sc.model_dump(mode="json") | change) for sc in tasks]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(build, tasks))
    names = sorted({r["scenario"] for r in rows})
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))
    print(f"{'scenario':18s} {'built':>8s} {'attempts mean':>14s} {'s median':>9s} {'s max':>7s}")
    for name in names:
        mine = [r for r in rows if r["scenario"] == name]
        ok = [r for r in mine if r["built"]]
        attempts = np.mean([r["attempts"] for r in ok]) if ok else float("nan")
        times = [r["s"] for r in mine]
        print(f"{name:18s} {len(ok):>4d}/{len(mine):<3d} {attempts:14.2f} "
              f"{np.median(times):9.1f} {np.max(times):7.1f}")  # fmt: skip
        for r in mine:
            if not r["built"]:
                print(f"  seed {r['seed']}: {r['error']}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
