"""Throughput: how many episodes an hour the benchmark runs, and what each part costs;
against another checkout of the code in the same run.

    .venv/bin/python benchmarks/bench_throughput.py [--worlds N] [--seed S]
        [--policies a,b] [--workers K] [--against PATH/src] [--rounds R]
        [--out out/bench/throughput]

Runs ``fusebot bench --suite table1`` over the same worlds (the first ``--worlds`` draws of
seed ``--seed``, every row of ``--policies``) into a fresh folder per run, with no world
cache (a build is part of what a study pays). With ``--against`` (another checkout's
``src`` folder, say a worktree of the last release) each round runs both, in ABBA order
over the rounds so a machine that slows or speeds up weighs on both alike, and the ratio
of their rates is printed per round and over all. The parts come from the records' own
``timing`` (:func:`fusebot.bench.runner.run_world`): the build's share, physics, rendering,
the RF channel, the searcher and the rest, mean seconds per episode.

Everything measured is written to ``--out``/throughput.json, with each run's folder.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

#: The parts of an episode's wall time its record gives (``timing``), in the order printed.
PARTS = ("generate_s", "physics_s", "render_s", "rf_s", "searcher_s", "other_s")
#: table1's 13 rows as release 0.2.0 ran them.
TABLE1_ROWS = ",".join((
    "fusebot", "fusebot-no-rf", "fusebot-paper-rf", "fusebot-rf-ceiling", "expected-payoff",
    "expected-payoff-no-rf", "xray", "xray-learned", "xray-gq", "oracle", "naive", "largest",
    "random"))


def run_once(src: Path | None, out: Path, args: argparse.Namespace) -> dict:
    """One ``fusebot bench`` of the chosen worlds and rows with the code at ``src`` (None:
    this checkout's); its episodes an hour and the mean parts of an episode, seconds."""
    env = {k: v for k, v in os.environ.items() if k != "FUSEBOT_WORLD_CACHE"}
    if src is not None:
        env["PYTHONPATH"] = str(src)
    command = [sys.executable, "-m", "fusebot.cli", "bench", "--suite", "table1",
               "--episodes", str(args.worlds), "--seed", str(args.seed), "--policies",
               args.policies, "--workers", str(args.workers), "--out", str(out)]
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    finished = next(r for r in runs if r.get("finished"))
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    timed = [r["timing"] for r in records if r.get("timing")]
    return {
        "code": str(src or "this checkout"), "folder": str(out),
        "commit": runs[0].get("commit"), "dirty": runs[0].get("dirty"),
        "episodes": finished["episodes_run"], "wall_s": finished["wall_s"],
        "episodes_an_hour": 3600.0 * finished["episodes_run"] / finished["wall_s"],
        "parts_s": {p: float(np.mean([t[p] for t in timed])) for p in PARTS},
    }


def _print(run: dict) -> None:
    parts = "  ".join(f"{p[:-2]} {run['parts_s'][p]:.2f}" for p in PARTS)
    print(f"  {run['code']}: {run['episodes']} episodes in {run['wall_s']:.0f} s, "
          f"{run['episodes_an_hour']:.0f} an hour; per episode, s: {parts}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", type=int, default=4, help="table1 worlds (default 4)")
    parser.add_argument("--seed", type=int, default=202, help="suite seed (default 202)")
    parser.add_argument("--policies", default=TABLE1_ROWS, help="rows (default: table1's)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--against", type=Path, default=None, metavar="PATH/src",
                        help="another checkout's src folder, run in the same rounds")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("out/bench/throughput"))
    args = parser.parse_args()
    if args.out.exists():
        raise SystemExit(f"--out: {args.out} exists; each run needs fresh folders")
    codes = [None] if args.against is None else [None, args.against.resolve()]
    rounds = []
    for k in range(args.rounds):
        order = codes if k % 2 == 0 else codes[::-1]  # ABBA
        print(f"round {k + 1} of {args.rounds}")
        runs = {}
        for code in order:
            name = "this" if code is None else "against"
            runs[name] = run_once(code, args.out / f"round{k}-{name}", args)
            _print(runs[name])
        if "against" in runs:
            this, against = runs["this"], runs["against"]
            runs["rate_ratio"] = this["episodes_an_hour"] / against["episodes_an_hour"]
            print(f"  this ÷ against, episodes an hour: {runs['rate_ratio']:.2f} x")
        rounds.append(runs)
    ratios = [r["rate_ratio"] for r in rounds if "rate_ratio" in r]
    if ratios:
        print(f"over {len(ratios)} round(s): {float(np.exp(np.mean(np.log(ratios)))):.2f} x "
              "(geometric mean)")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "throughput.json").write_text(json.dumps(
        {"worlds": args.worlds, "seed": args.seed, "policies": args.policies.split(","),
         "workers": args.workers, "rounds": rounds}, indent=2))
    print(f"wrote {args.out / 'throughput.json'}")


if __name__ == "__main__":
    main()
