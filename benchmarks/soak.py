"""Soak: many episodes in one process, its resident memory, open files and child processes
sampled after each.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/soak.py [--episodes 300] [--out DIR]

Small worlds (one pile of 10 in a 60 cm workspace, the target occluded, three tagged
items; a new seed per episode), FuseBot and X-Ray alternating, one process, the
benchmark's own runner and record file. Writes ``DIR/runs.jsonl`` (the provenance: commit,
dirty flag, versions), ``DIR/soak.jsonl`` (episode, RSS in MiB,
open file descriptors, child processes, wall seconds), ``DIR/soak.png`` and prints the RSS
growth after warm-up (the first 10 % of the episodes), the largest number of open files
and of children.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.provenance import provenance
from fusebot.bench.records import append_record
from fusebot.bench.runner import Job, run_jobs
from fusebot.sim.scenario import Scenario


def rss_mib() -> float:
    """This process's resident set size, MiB (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


def children() -> int:
    """Processes whose parent is this one."""
    me, count = str(os.getpid()), 0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if stat.rsplit(")", 1)[1].split()[1] == me:
            count += 1
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--out", default="out/soak")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    samples = out / "soak.jsonl"
    samples.write_text("")
    append_record(out / "runs.jsonl", provenance() | {"episodes": args.episodes})
    policies = ("fusebot", "xray")
    jobs = [Job("soak", 0, "small", k, Scenario(
        name=f"soak/{k}", seed=k, workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
        tagged_distractors=3, target="toy_block"), (policies[k % 2],))
        for k in range(args.episodes)]
    t0, done = time.perf_counter(), [0]

    def sample(records: list[dict]) -> None:
        done[0] += len(records)
        row = {"episode": done[0], "rss_mib": rss_mib(), "open_files": open_files(),
               "children": children(), "wall_s": time.perf_counter() - t0}
        with samples.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        if done[0] % 25 == 0:
            print(row, flush=True)

    run_jobs(jobs, out / "episodes.jsonl", on_done=sample)
    rows = [json.loads(line) for line in samples.read_text().splitlines()]
    rss = np.array([r["rss_mib"] for r in rows])
    warm = max(1, len(rss) // 10)
    growth = (rss[-1] - rss[warm - 1]) / rss[warm - 1]
    print(f"{len(rows)} episodes in {rows[-1]['wall_s'] / 60:.1f} min; RSS {rss[warm - 1]:.0f} MiB "
          f"after warm-up, {rss[-1]:.0f} MiB at the end ({100 * growth:+.1f} %); open files "
          f"at most {max(r['open_files'] for r in rows)} (first "
          f"{rows[0]['open_files']}); children at most {max(r['children'] for r in rows)}")
    _plot(rows, warm, out / "soak.png")


def _plot(rows: list[dict], warm: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = [r["episode"] for r in rows]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True)
    ax.plot(episodes, [r["rss_mib"] for r in rows])
    ax.axvline(warm, color="gray", ls=":", label="end of warm-up")
    ax.set_ylabel("resident memory (MiB)")
    ax.legend()
    bx.plot(episodes, [r["open_files"] for r in rows], label="open files")
    bx.plot(episodes, [r["children"] for r in rows], label="child processes")
    bx.set_xlabel("episodes")
    bx.legend()
    fig.suptitle("Soak: one process, one episode after another")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
