"""The benchmark runner: every policy on the same seeded scenarios, one JSON line per
finished episode, resumable.

Records are appended and flushed to ``DIR/episodes.jsonl`` as episodes finish; a rerun of
the same command skips every episode already there, so a killed run loses only the
episodes in flight. Episodes run in a local process pool, or on Ray for users with a
cluster (``pip install fusebot[ray]``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from fusebot.sim.scenario import Scenario, ScenarioError

#: Fields of a record that measure this machine, not the episode; they differ between
#: runs of the same episode and are left out when records are compared.
TIMING_FIELDS = ("wall_s", "planning_time_s", "actions.planning_time_s")
BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Job:
    """Every policy on one scenario of a suite (run together, so a pair finishes together
    and a world that cannot be built is found once)."""

    suite: str
    seed: int
    group: str
    index: int
    scenario: Scenario
    policies: tuple[str, ...]

    def key(self, policy: str) -> str:
        return f"{self.suite}/seed{self.seed}/{self.group}/{self.index}/{policy}"


def run_job(job: Job) -> list[dict]:
    """One record per policy; a scenario that cannot be built gives records with
    ``error`` set."""
    import fusebot.sim  # noqa: F401  (GL backend, in the worker process)
    from fusebot.bench.episode import run_sim_episode

    records = []
    for policy in job.policies:
        t0 = time.perf_counter()
        head = {"key": job.key(policy), "suite": job.suite, "seed": job.seed,
                "group": job.group, "index": job.index, "policy": policy,
                "scenario": job.scenario.model_dump(mode="json")}  # fmt: skip
        try:
            result = run_sim_episode(job.scenario, policy).to_json()
        except ScenarioError as err:
            error = {"error": str(err), "wall_s": time.perf_counter() - t0}
            return [{**head, "key": job.key(p), "policy": p} | error for p in job.policies]
        records.append(head | {"error": None, "result": result,
                               "wall_s": time.perf_counter() - t0})  # fmt: skip
    return records


def read_records(path: Path) -> list[dict]:
    """Every complete record of a JSONL file (a line cut short by a crash is ignored)."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def run_jobs(
    jobs: list[Job],
    out: Path,
    workers: int = 1,
    backend: str = "local",
    on_done: Callable[[list[dict]], None] | None = None,
) -> list[dict]:
    """Run the episodes not yet in ``out`` (a JSONL file), appending each job's records as
    it finishes (``on_done(records)`` after each); return every record of ``jobs``, in
    the order of ``jobs`` and their policies."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: unknown {backend!r}; choose from {', '.join(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    out.parent.mkdir(parents=True, exist_ok=True)
    _drop_partial_line(out)
    done = {r["key"]: r for r in read_records(out)}
    pending = []
    for job in jobs:
        left = tuple(p for p in job.policies if job.key(p) not in done)
        if left:
            pending.append(dataclasses.replace(job, policies=left))
    run = _run_ray if backend == "ray" else _run_local
    with out.open("a") as fh:
        for records in run(pending, workers):
            for record in records:
                fh.write(json.dumps(record) + "\n")
                done[record["key"]] = record
            fh.flush()
            os.fsync(fh.fileno())
            if on_done is not None:
                on_done(records)
    return [done[j.key(p)] for j in jobs for p in j.policies]


def _drop_partial_line(path: Path) -> None:
    """Cut a last line left unfinished by a crash, so appends start on a fresh line."""
    data = path.read_bytes() if path.exists() else b""
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])


def _run_local(jobs: list[Job], workers: int) -> Iterator[list[dict]]:
    if workers == 1:
        yield from map(run_job, jobs)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")  # fresh processes: no inherited GL context
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_job, j) for j in jobs]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()


def _run_ray(jobs: list[Job], workers: int) -> Iterator[list[dict]]:
    try:
        import ray
    except ImportError:
        raise ValueError("backend: 'ray' needs Ray: pip install 'fusebot[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_job)
    try:
        waiting = [remote.remote(j) for j in jobs]
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()
