"""Where one benchmark episode's time goes: cProfile of a world's build and of one search.

    .venv/bin/python benchmarks/profile_episode.py [--suite table1] [--group untagged]
        [--index 3] [--seed 202] [--policy fusebot] [--top 15]

Builds world ``--index`` of the suite's group at suite seed ``--seed`` (what ``fusebot
bench`` builds), then searches it with ``--policy``, each under cProfile, and prints the
wall time of each and the ``--top`` functions by their own time.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.episode import run_sim_episode
from fusebot.bench.suites import get_suite
from fusebot.sim.generate import generate_world


def profiled(what: str, top: int, call):
    """``call()`` under cProfile; prints its wall time and its ``top`` functions."""
    profile = cProfile.Profile()
    t = time.perf_counter()
    out = profile.runcall(call)
    print(f"{what}: {time.perf_counter() - t:.1f} s")
    pstats.Stats(profile).sort_stats("tottime").print_stats(top)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", default="table1")
    parser.add_argument("--group", default="untagged")
    parser.add_argument("--index", type=int, default=3)
    parser.add_argument("--seed", type=int, default=202)
    parser.add_argument("--policy", default="fusebot")
    parser.add_argument("--top", type=int, default=15)
    args = parser.parse_args()
    scenario = get_suite(args.suite).scenario(args.group, args.index, args.seed)
    print(f"{scenario.name}: {scenario.piles} pile(s), {scenario.distractors} distractors")
    built = profiled("build", args.top, lambda: generate_world(scenario))
    result = profiled(f"{args.policy} episode", args.top,
                      lambda: run_sim_episode(scenario, args.policy, built=built))
    print(f"{result.n_actions} actions, success {result.success}")
    built.camera.close()


if __name__ == "__main__":
    main()
