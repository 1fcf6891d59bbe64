"""Generation benchmark: does every seed of every bundled scenario build, and how long?

    .venv/bin/python benchmarks/bench_generation.py [--seeds N] [--workers K]
                                                    [--out out/bench/generation.json]

Builds seeds 0..N-1 of each bundled scenario (what ``fusebot demo --seed S`` builds) and
reports, per scenario, how many built, the attempts they took and the build time (every
attempt included). A seed that does not build is listed with the generator's message.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np


def build(name: str, seed: int) -> dict:
    """Generate one seed of a bundled scenario; its outcome, attempts and wall time."""
    import fusebot.sim  # noqa: F401  (GL backend, in the worker process)
    from fusebot.sim.generate import generate_world
    from fusebot.sim.scenario import ScenarioError, load_scenario

    t0 = time.perf_counter()
    try:
        built = generate_world(load_scenario(name, seed=seed))
    except ScenarioError as err:
        return {"scenario": name, "seed": seed, "built": False, "error": str(err),
                "s": time.perf_counter() - t0}  # fmt: skip
    built.camera.close()
    return {"scenario": name, "seed": seed, "built": True, "attempts": built.attempt + 1,
            "s": time.perf_counter() - t0}  # fmt: skip


def main() -> None:
    from fusebot.sim.scenario import bundled_scenario_names

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="out/bench/generation.json")
    args = p.parse_args()
    names = bundled_scenario_names()
    tasks = [(n, s) for n in names for s in range(args.seeds)]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(build, *zip(*tasks, strict=True)))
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
