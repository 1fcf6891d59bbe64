"""End-to-end success of FuseBot over seeds of a scenario (issue 5; the full comparison
with baselines is `fusebot bench`, a later issue).

    .venv/bin/python benchmarks/bench_episodes.py SCENARIO [--seeds 20] [--out FILE]

Appends one JSON line per finished episode to FILE (default out/episodes/SCENARIO.jsonl),
skips seeds already there, and prints the success rate and the actions of successes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.episode import run_sim_episode
from fusebot.policy import FuseBotPolicy
from fusebot.sim.scenario import load_scenario


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    out = Path(args.out or f"out/episodes/{args.scenario}.jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {json.loads(line)["seed"] for line in out.open()} if out.exists() else set()
    for seed in range(args.seeds):
        if seed in done:
            continue
        t = time.perf_counter()
        result = run_sim_episode(load_scenario(args.scenario, seed=seed), FuseBotPolicy())
        record = result.to_json() | {"wall_s": time.perf_counter() - t}
        with out.open("a") as fh:
            fh.write(json.dumps(record) + "\n")
        print(f"seed {seed}: {'ok ' if result.success else 'FAIL'} {result.n_actions} actions "
              f"(oracle {result.oracle_actions}) {record['wall_s']:.0f} s", flush=True)  # fmt: skip
    rows = [json.loads(line) for line in out.open()]
    wins = [r for r in rows if r["success"]]
    actions = [r["n_actions"] for r in wins]
    times = [r["motion_time_s"] for r in wins]
    print(f"{args.scenario}: success {len(wins)}/{len(rows)}; actions of successes p10/p50/p90 "
          f"{np.percentile(actions, [10, 50, 90]).round(1).tolist() if actions else '-'}; "
          f"motion time p50 {np.median(times) if times else float('nan'):.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
