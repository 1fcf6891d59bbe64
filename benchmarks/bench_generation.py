"""Generation benchmark: does every seed build, how long does it take, and does anything in
how a world is built give its target away?

    .venv/bin/python benchmarks/bench_generation.py [--seeds N] [--workers K]
        [--suite NAME[,NAME] --seed S] [--target KIND] [--rigid] [--leaks]
        [--out out/bench/generation.jsonl]

Builds seeds 0..N-1 of each bundled scenario (what ``fusebot demo --seed S`` builds), or
with ``--suite`` the first N draws per group of each suite at suite seed S (what
``fusebot bench`` builds; a draw that does not build is a ``skipped`` scenario; a paired
suite's groups share their worlds, so its first group stands for them), and reports how
many built, the attempts they took and the build time (every attempt included). A
scenario that does not build is listed with the generator's message. ``--target`` and
``--rigid`` change every scenario's target and ``soft_items`` (can a beanie be hidden
under rigid piles?).

``--leaks`` reads every built world as the leak checks do (:mod:`fusebot.bench.leaks`)
and prints their tests: is the target's pile as likely as the share of hidden items each
pile holds, and do "dig the deepest unseen column first" and "largest pile first" find
the target first more often than the rule predicts? It also draws the first world's piles
from above with every hidden item marked (``hidden_items.png`` beside ``--out``).

Each world's row is appended to ``--out`` (JSON lines) as it finishes; a rerun of the
same command skips the worlds already there.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import numpy as np


def build(scenario, leaks: bool = False, picture: Path | None = None) -> dict:
    """Generate one scenario; its outcome, attempts and wall time, and with ``leaks`` the
    leak checks' reading of it (and its picture at ``picture``)."""
    import fusebot.sim  # noqa: F401  (GL backend, in the worker process)
    from fusebot.sim.generate import generate_world
    from fusebot.sim.scenario import ScenarioError

    row = {"scenario": scenario.name.rsplit("/", 1)[0], "name": scenario.name,
           "seed": scenario.seed}
    t0 = time.perf_counter()
    try:
        built = generate_world(scenario)
    except ScenarioError as err:
        return row | {"built": False, "error": str(err), "s": time.perf_counter() - t0}
    row |= {"built": True, "attempts": built.attempt + 1, "s": time.perf_counter() - t0}
    try:
        if leaks:
            from fusebot.bench.leak_reading import world_leaks

            row["leaks"] = world_leaks(built).to_json()
        if picture is not None:
            from fusebot.bench.leak_reading import hidden_items_picture

            hidden_items_picture(built, picture)
    finally:
        built.camera.close()
    return row


def scenarios(args) -> list:
    """The scenarios the command line asks for."""
    from fusebot.bench.suites import get_suite
    from fusebot.sim.scenario import bundled_scenario_names, load_scenario, scenario_from_dict

    if args.suite:
        tasks = []
        for name in args.suite.split(","):
            suite = get_suite(name)
            groups = suite.groups[:1] if suite.paired else suite.groups
            tasks += [suite.scenario(g, k, args.seed) for g in groups for k in range(args.seeds)]
    else:
        tasks = [load_scenario(n, seed=k) for n in bundled_scenario_names()
                 for k in range(args.seeds)]
    # Only what was asked: a suite's own rigid group stays rigid without --rigid.
    change = ({"soft_items": False} if args.rigid else {}) | (
        {"target": args.target} if args.target else {})
    if change:
        tasks = [scenario_from_dict(sc.model_dump(mode="json") | change) for sc in tasks]
    return tasks


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="seeds, or draws per suite group")
    p.add_argument("--suite", default=None, help="build these suites' draws instead")
    p.add_argument("--seed", type=int, default=0, help="the suites' seed")
    p.add_argument("--target", default=None, help="every scenario's target kind")
    p.add_argument("--rigid", action="store_true",
                   help="the rigid variant of the soft items (soft_items = false)")
    p.add_argument("--leaks", action="store_true", help="run the leak checks on every world")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="out/bench/generation.jsonl")
    args = p.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tasks = scenarios(args)
    done = {(r["name"], r["seed"]): r for r in _read(out)}
    todo = [sc for sc in tasks if (sc.name, sc.seed) not in done]
    picture = out.with_name("hidden_items.png") if args.leaks and not done else None
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(build, sc, args.leaks, picture if k == 0 else None)
                   for k, sc in enumerate(todo)]
        for k, future in enumerate(as_completed(futures), start=1):
            row = future.result()
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            done[row["name"], row["seed"]] = row
            print(f"\r{k}/{len(todo)} worlds built", end="", flush=True)
    print()
    rows = [done[sc.name, sc.seed] for sc in tasks]
    _print_builds(rows)
    if args.leaks:
        _print_leaks(rows)
    print(f"wrote {out}")


def _read(path: Path) -> list[dict]:
    """The rows already in ``path`` (a line cut short by a crash is dropped)."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def _print_builds(rows: list[dict]) -> None:
    print(f"{'scenario':24s} {'built':>8s} {'attempts mean':>14s} {'s median':>9s} {'s max':>7s}")
    for name in sorted({r["scenario"] for r in rows}):
        mine = [r for r in rows if r["scenario"] == name]
        ok = [r for r in mine if r["built"]]
        attempts = np.mean([r["attempts"] for r in ok]) if ok else float("nan")
        times = [r["s"] for r in mine]
        print(f"{name:24s} {len(ok):>4d}/{len(mine):<3d} {attempts:14.2f} "
              f"{np.median(times):9.1f} {np.max(times):7.1f}")
        for r in mine:
            if not r["built"]:
                print(f"  {r['name']} (seed {r['seed']}): {r['error']}")


def _print_leaks(rows: list[dict]) -> None:
    from fusebot.bench.leaks import NEAR_M, WorldLeaks, leak_tests

    read = [WorldLeaks(**r["leaks"]) for r in rows if r.get("leaks")]
    t = leak_tests(read)
    pile, deepest, largest = t["pile"], t["deepest"], t["largest"]
    counts = ", ".join(f"{k}: {n}" for k, n in t["candidates_count"].items())
    print(f"\nleak checks over {t['worlds']} worlds; items the target could be (hidden and "
          f"occluded) per world: mean {t['candidates_mean']:.2f} ({counts})")
    ranks = " / ".join(f"{o:.0f} vs {e:.1f}" for o, e in zip(pile["observed"], pile["expected"],
                                                             strict=True))
    print(f"  target's pile by size rank (largest first), {pile['worlds']} worlds of several "
          f"piles, observed vs expected: {ranks}; chi2 {pile['chi2']:.2f} on {pile['dof']} "
          f"dof, p {pile['p']:.3f}")
    for name, finds, check in (
        ("deepest unseen column first", f"picks within {NEAR_M * 100:.0f} cm of", deepest),
        ("largest pile first", "picks the pile of", largest),
    ):
        print(f"  {name}: {finds} the target in {check['observed']:.0%} of worlds, the rule "
              f"predicts {check['predicted']:.0%}; p (at least as often) {check['p']:.3f}")


if __name__ == "__main__":
    main()
