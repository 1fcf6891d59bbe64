"""Streaming localization against the batch localizer, on the RF bench's pile sets.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_streaming_rf.py [--worlds N]
        [--seed S] [--chunk-s 0.5] [--out out/bench/streaming_rf.json]

Each pile set of ``fusebot bench-rf``'s (:func:`~fusebot.bench.rfid.bench_scenario`; seed 3
by default: a development seed) is scanned once in the default world; the scan's reads
are localized twice with the overburden the scan's frames saw: in one batch
(:func:`~fusebot.rf.localize_tags`, what the search does after its scan) and streamed
to a :class:`~fusebot.rf.streaming.StreamingLocalizer` in windows of ``--chunk-s``
seconds of reader time (what a live reader's reports give). Reported: the CPU time of a
tag update (median, p90, per update; the batch's per tag), how many updates were fresh
fits, and both localizers' accuracy on the same tags (the RF bench's statistics).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.provenance import provenance
from fusebot.bench.rfid import accuracy, bench_scenario, tag_row
from fusebot.rf import LocalizerConfig, SearchVolume, localize_tags
from fusebot.rf.streaming import StreamingLocalizer
from fusebot.search import run_scan
from fusebot.search.scan import scan_overburden
from fusebot.sim.rf_channel import tag_pose_m
from fusebot.sim.robot import SimRobot


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=4)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--chunk-s", type=float, default=0.5)
    p.add_argument("--out", default="out/bench/streaming_rf.json")
    args = p.parse_args()
    run = provenance()
    rows = {"batch": [], "streaming": []}
    updates, fresh, batch_per_tag = [], 0, []
    for index in range(args.worlds):
        scenario = bench_scenario(args.seed, index)
        with SimRobot(scenario) as robot:
            scan = run_scan(robot)
            overburden = scan_overburden(scan, robot.workspace)
            volume, config = SearchVolume.above(robot.workspace), LocalizerConfig()
            database, reads = robot.tag_database(), scan.reads
            t0 = time.process_time()
            batch = localize_tags(reads, volume, database, config, overburden)
            batch_per_tag.append((time.process_time() - t0) / max(len(batch.estimates), 1))
            stream = StreamingLocalizer(volume, database, config, overburden)
            window = np.floor(reads.timestamp_s / args.chunk_s)
            for w in np.unique(window):
                stream.add(reads.select(window == w))
            updates += stream.update_cpu_s
            fresh += stream.fresh_fits
            world = robot.generated.world
            for name, loc in (("batch", batch), ("streaming", stream.localization)):
                for i in robot.channel.tagged_objects():
                    obj, truth = world.objects[i], tag_pose_m(world, i)[0]
                    rows[name].append(tag_row(obj, truth, False, loc.estimates.get(obj.tag.epc),
                                           {"localizer": "overburden"}))
        print(f"world {index + 1}/{args.worlds}: {len(updates)} updates so far", flush=True)
    summary = {
        "run": run, "seed": args.seed, "worlds": args.worlds, "chunk_s": args.chunk_s,
        "updates": len(updates), "fresh_fits": fresh,
        "update_cpu_s_median": float(np.median(updates)),
        "update_cpu_s_p90": float(np.percentile(updates, 90)),
        "update_cpu_s_max": float(np.max(updates)),
        "batch_cpu_s_per_tag_median": float(np.median(batch_per_tag)),
        "accuracy": {name: accuracy(r) for name, r in rows.items()},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"tag update CPU s: median {summary['update_cpu_s_median']:.4f}, p90 "
          f"{summary['update_cpu_s_p90']:.4f}, max {summary['update_cpu_s_max']:.3f} over "
          f"{len(updates)} updates ({fresh} fresh fits); batch "
          f"{summary['batch_cpu_s_per_tag_median']:.3f} s per tag")
    for name, acc in summary["accuracy"].items():
        print(f"{name:>9}: {acc['n_localized']}/{acc['n_tags']} localized, median "
              f"{acc['median_error_m'] * 100:.2f} cm, p90 {acc['p90_error_m'] * 100:.2f} cm, "
              f"within 3 std {acc['within_k_std']['3']:.2f}, quality {acc['quality_counts']}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
