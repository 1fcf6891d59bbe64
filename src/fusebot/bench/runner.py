"""The benchmark runner: every policy on the same seeded scenarios, one JSON line per
finished episode, resumable.

Records are appended and flushed to ``DIR/episodes.jsonl`` as episodes finish; a rerun of
the same command skips every episode already there, so a killed run loses only the
episodes in flight. Episodes run in a local process pool, or on Ray for users with a
cluster (``pip install fusebot[ray]``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fusebot.bench.config import RunConfig
from fusebot.bench.records import (
    LABEL_MARK,
    WORLD_PARTS,
    append_record,
    drop_partial_line,
    first_difference,
    read_episodes,
    row_name,
)
from fusebot.sim.scenario import Scenario, ScenarioError
from fusebot.validation import InputError

#: Fields of a record that describe this run and machine, not the episode; they differ
#: between runs of the same episode and are left out when records are compared.
TIMING_FIELDS = ("run_id", "wall_s", "timing", "planning_time_s", "robot_time_s",
                 "actions.planning_time_s")
BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Job:
    """Every policy on one scenario of a suite (run together, so a pair finishes together
    and a world that cannot be built is found once; jobs on one world, the groups of a
    paired suite, run together too: :func:`by_world`)."""

    suite: str
    seed: int
    group: str
    index: int
    scenario: Scenario
    policies: tuple[str, ...]
    config: RunConfig = field(default_factory=RunConfig)
    label: str | None = None

    def key(self, policy: str) -> str:
        """The record's key; other settings than the benchmark's make another episode
        (``.../policy@label``, :meth:`RunConfig.label`: the reader's name when only it
        differs), and so does a run's own ``label`` (``...#label``: a row of its own)."""
        label = self.config.label()
        tail = (f"@{label}" if label else "") + (f"{LABEL_MARK}{self.label}" if self.label else "")
        return f"{self.suite}/seed{self.seed}/{self.group}/{self.index}/{policy}{tail}"


def check_one_setting_per_row(jobs: list[Job], records: list[dict], where: str) -> None:
    """Refuse ``jobs`` that would add episodes of other settings to a row of ``records``
    (those of the folder ``where``): a row is a suite's group, a policy and a run's label,
    and its episodes are pooled in the report, so they must share their settings.

    Raises:
        InputError: one line naming the first setting that differs, its value here and
            in the folder, and how to run the new settings as a row of their own.
    """
    settled = {}
    for r in records:
        if isinstance(r.get("config"), dict):
            settled.setdefault((r["suite"], r["group"], r["policy"], r.get("label")), r["config"])
    for job in jobs:
        here = job.config.to_json()
        for policy in job.policies:
            there = settled.get((job.suite, job.group, policy, job.label))
            difference = None if there is None else first_difference(here, there)
            if difference is not None:
                setting, mine, theirs = difference
                row = row_name({"policy": policy, "label": job.label})
                raise InputError(
                    f"settings: {where} holds {row} on {job.suite}/{job.group} run with other "
                    f"settings ({setting}: {mine} here, {theirs} in {where}); resume it with "
                    "the same --config and --reader, or give --label NAME to run these as a "
                    "row of their own")


def run_job(job: Job, run_id: str | None = None) -> list[dict]:
    """One record per policy, all searching one build of the scenario's world (each a fork
    of it); a scenario that cannot be built gives records with ``error`` set
    (:func:`run_world` of one job)."""
    return run_world([job], run_id)[0]


def run_world(jobs: list[Job], run_id: str | None = None) -> list[list[dict]]:
    """The records of ``jobs`` (one list per job, one record per policy), jobs whose
    scenarios build one world (:func:`~fusebot.sim.tags.world_key`: they differ only in
    their tags, or in their run settings): the world is built once, each job searches it
    with its own tags, and each policy a fork of it. A world that cannot be built, or
    cannot hold a job's tags, gives records with ``error`` set.

    Each record's ``timing`` splits its wall time (seconds, :data:`WALL_PARTS`):
    ``generate_s``, the one build shared equally among the episodes of ``jobs``; the
    simulator's ``render_s``, ``physics_s`` and ``rf_s``; the searcher's own compute,
    ``searcher_s``; ``other_s``, the rest (world forks, ground truth, the renderer's start).
    Besides, ``build_s`` is that whole build, every attempt included, and each record's
    ``generation`` holds the build's attempts and the leak checks' reading of the world
    (:func:`~fusebot.bench.leaks.world_leaks`)."""
    import fusebot.sim  # noqa: F401  (GL backend, in the worker process)
    from fusebot.sim.world_cache import build_world

    t0 = time.perf_counter()
    try:
        built = build_world(jobs[0].scenario)
    except ScenarioError as err:
        return [_failed(job, err, time.perf_counter() - t0, run_id) for job in jobs]
    build = {"generate_s": time.perf_counter() - t0,
             "episodes": sum(len(job.policies) for job in jobs),
             "generation": {"attempts": built.attempt + 1, "leaks": _leaks(built)}}
    records = [_search(jobs[0], built, build, run_id)]
    try:
        for job in jobs[1:]:
            try:
                fork = built.retagged(job.scenario)
            except ScenarioError as err:
                records.append(_failed(job, err, 0.0, run_id))
                continue
            try:
                records.append(_search(job, fork, build, run_id))
            finally:
                fork.camera.close()
    finally:
        built.camera.close()
    return records


def _leaks(built) -> dict | None:
    """The leak checks' reading of a built world (:func:`~fusebot.bench.leaks.world_leaks`),
    where its first target is occluded (else None)."""
    from fusebot.bench.leak_reading import world_leaks
    from fusebot.sim.truth import OCCLUDED_MAX_FRACTION

    if built.target_visible_fraction > OCCLUDED_MAX_FRACTION:
        return None
    return world_leaks(built).to_json()


def _head(job: Job, policy: str, run_id: str | None) -> dict:
    """What a record of ``policy`` on ``job`` says of its episode before it runs."""
    return {"key": job.key(policy), "run_id": run_id, "suite": job.suite, "seed": job.seed,
            "group": job.group, "index": job.index, "policy": policy, "label": job.label,
            "reader": job.config.reader, "config": job.config.to_json(),
            "scenario": job.scenario.model_dump(mode="json")}


def _failed(job: Job, err: ScenarioError, wall_s: float, run_id: str | None) -> list[dict]:
    """The records of ``job``'s policies when its world could not be had."""
    return [_head(job, p, run_id) | {"error": str(err), "result": None, "wall_s": wall_s}
            for p in job.policies]


def _search(job: Job, built, build: dict, run_id: str | None) -> list[dict]:
    """Every policy of ``job`` on a fork of the world ``built``, the build's cost
    (``build``: its time, episodes and attempts) shared among the episodes."""
    from fusebot.bench.episode import run_sim_episode

    share = build["generate_s"] / build["episodes"]
    records = []
    for policy in job.policies:
        t = time.perf_counter()
        world_s: dict[str, float] = {}
        result = run_sim_episode(job.scenario, policy, job.config, built=built,
                                 world_time_s=world_s)
        wall = time.perf_counter() - t
        parts = {f"{part}_s": world_s.get(part, 0.0) for part in WORLD_PARTS}
        parts["searcher_s"] = result.planning_time_s
        timing = {"generate_s": share, **parts, "other_s": wall - sum(parts.values()),
                  "build_s": build["generate_s"]}
        records.append(_head(job, policy, run_id) | {
            "error": None, "result": result.to_json(), "generation": build["generation"],
            "wall_s": wall + share, "timing": timing})
    return records


def run_jobs(
    jobs: list[Job],
    out: Path,
    workers: int = 1,
    backend: str = "local",
    on_done: Callable[[list[dict]], None] | None = None,
    run_id: str | None = None,
) -> list[dict]:
    """Run the episodes not yet in ``out`` (a JSONL file), appending each job's records as
    it finishes (``on_done(records)`` after each), each tagged with ``run_id`` (the run's
    provenance record); return every record of ``jobs``, in the order of ``jobs`` and
    their policies."""
    if backend not in BACKENDS:
        raise InputError(f"backend: unknown {backend!r}; choose from {', '.join(BACKENDS)}")
    if workers < 1:
        raise InputError(f"workers: must be >= 1, got {workers}")
    out.parent.mkdir(parents=True, exist_ok=True)
    drop_partial_line(out)
    done = {r["key"]: r for r in read_episodes(out)[0]}
    pending = []
    for job in jobs:
        left = tuple(p for p in job.policies if job.key(p) not in done)
        if left:
            pending.append(dataclasses.replace(job, policies=left))
    run = _run_ray if backend == "ray" else _run_local
    for world in run(by_world(pending), workers, run_id):
        for records in world:
            append_record(out, *records)
            done |= {record["key"]: record for record in records}
            if on_done is not None:
                on_done(records)
    return [done[j.key(p)] for j in jobs for p in j.policies]


def by_world(jobs: list[Job]) -> list[list[Job]]:
    """``jobs`` grouped by the world they search (one suite, seed and index, scenarios of
    one :func:`~fusebot.sim.tags.world_key`), in the order each world first appears."""
    from fusebot.sim.tags import world_key

    worlds: dict[tuple, list[Job]] = {}
    for job in jobs:
        key = (job.suite, job.seed, job.index, world_key(job.scenario))
        worlds.setdefault(key, []).append(job)
    return list(worlds.values())


def _run_local(worlds: list[list[Job]], workers: int, run_id: str | None,
               ) -> Iterator[list[list[dict]]]:
    if workers == 1:
        yield from (run_world(w, run_id) for w in worlds)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")  # fresh processes: no inherited GL context
    with _workers_ignore_interrupts():
        pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_ignore_interrupts)
        futures = [pool.submit(run_world, w, run_id) for w in worlds]  # spawns the workers
    try:
        for f in as_completed(futures):
            yield f.result()
    except BaseException:  # an error, Ctrl-C or SIGTERM: no episode in flight outlives it
        pool.shutdown(wait=False, cancel_futures=True)
        for child in multiprocessing.active_children():
            child.terminate()
        raise
    pool.shutdown()


@contextlib.contextmanager
def _workers_ignore_interrupts() -> Iterator[None]:
    """Workers spawned inside it are born ignoring Ctrl-C: it is ignored here meanwhile,
    an ignored signal stays ignored across exec, and Python then installs no
    KeyboardInterrupt of its own. The terminal sends Ctrl-C to the whole process group;
    the parent decides and terminates the workers, so an interrupt prints no trace per
    worker, even one still importing (with only :func:`_ignore_interrupts`, run once a
    worker has started, a Ctrl-C 3 s in on a loaded machine had a worker print a
    traceback). A Ctrl-C in the 10-20 ms it lasts is lost (ignored, it is discarded: the
    run goes on; a second Ctrl-C stops it). Outside the main thread, where no handler can
    be set, it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ignore_interrupts() -> None:
    """A worker's initializer: Ctrl-C is the parent's to handle (for a worker the pool
    spawns later, to replace one that died)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def loopback_ray() -> None:
    """Make a local Ray cluster listen on loopback only, before Ray is imported: the setting
    Ray itself uses on macOS and Windows (``ray_constants.ENABLE_RAY_CLUSTER`` false: the
    node's address is 127.0.0.1); on Linux it would take the node's network address. Not
    when ``RAY_ADDRESS`` names a cluster to join, nor over a value the user set."""
    if "RAY_ADDRESS" not in os.environ:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


def _run_ray(worlds: list[list[Job]], workers: int, run_id: str | None,
             ) -> Iterator[list[list[dict]]]:
    loopback_ray()
    try:
        import ray
    except ImportError:
        raise InputError("backend: 'ray' needs Ray: pip install 'fusebot[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    from fusebot.sim.world_cache import WORLD_CACHE_ENV  # a cluster's workers need it too

    cache = {WORLD_CACHE_ENV: os.environ[WORLD_CACHE_ENV]} if WORLD_CACHE_ENV in os.environ else {}
    remote = ray.remote(num_cpus=1, runtime_env={"env_vars": cache})(run_world)
    try:
        waiting = [remote.remote(w, run_id) for w in worlds]
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()
