"""Decision-time benchmark: the searcher's own compute per grasp, on one core.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_decision.py [--worlds N]
        [--seed S] [--policies fusebot,expected-payoff,xray] [--suite table1 --group G]
        [--out out/bench/decision.json]

Runs every policy on N worlds of a suite's group (table1's by default; ``--suite
multi-target --group k3`` for orders of three; seed 1 by default: a development seed) one
episode at a time and reports, per policy, the median searcher time per step: choosing a
grasp (looks, perception of every look frame, mapping it, the policy), and the whole
episode's searcher time (scan mapping and RF localization, every update after a grasp
included) divided by its grasps. The simulator's rendering and physics are not counted
(``TimedRobot``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.episode import run_sim_episode
from fusebot.bench.policies import parse_policies
from fusebot.bench.suites import get_suite
from fusebot.sim.generate import generate_world


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--policies", default="fusebot,expected-payoff,xray")
    p.add_argument("--suite", default="table1")
    p.add_argument("--group", default=None, help="default: the suite's first")
    p.add_argument("--out", default="out/bench/decision.json")
    args = p.parse_args()
    suite, policies = get_suite(args.suite), parse_policies(args.policies)
    group = args.group or suite.groups[0]
    if group not in suite.groups:
        raise SystemExit(f"group: {group!r} is not one of {', '.join(suite.groups)}")
    steps: dict[str, list[float]] = {name: [] for name in policies}
    per_grasp: dict[str, list[float]] = {name: [] for name in policies}
    for index in range(args.worlds):
        scenario = suite.scenario(group, index, args.seed)
        built = generate_world(scenario)
        try:
            for name in policies:
                result = run_sim_episode(scenario, name, built=built)
                steps[name] += [a.planning_time_s for a in result.actions]
                per_grasp[name].append(result.planning_time_s / max(result.n_actions, 1))
        finally:
            built.camera.close()
    rows = {name: {"steps": len(steps[name]),
                   "choose_s_median": float(np.median(steps[name])),
                   "choose_s_p90": float(np.percentile(steps[name], 90)),
                   "episode_s_per_grasp_median": float(np.median(per_grasp[name]))}
            for name in policies}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))
    print(f"{'policy':18s} {'steps':>6s} {'choose, median':>15s} {'p90':>7s} "
          f"{'all per grasp':>14s}")
    for name, r in rows.items():
        print(f"{name:18s} {r['steps']:6d} {r['choose_s_median']:13.3f} s "
              f"{r['choose_s_p90']:6.3f} {r['episode_s_per_grasp_median']:12.3f} s")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
