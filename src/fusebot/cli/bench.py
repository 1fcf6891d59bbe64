"""The benchmark's commands: run a suite (`bench`), rewrite a folder's report (`report`)
and measure RFID localization (`rfid-bench`)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from contextlib import contextmanager
from datetime import UTC
from pathlib import Path

from fusebot.cli.arguments import (
    MAX_EPISODES,
    WORKERS_PER_CORE,
    make_console,
    one_line,
    run_config,
)
from fusebot.validation import InputError


def cmd_rfid_bench(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    from rich.table import Table

    from fusebot.bench.rfid import SETTINGS, run_rfid_bench
    from fusebot.validation import parse_names

    settings = tuple(parse_names(args.settings, "settings", SETTINGS)) if args.settings else None
    console = make_console()
    with Progress(TextColumn("localizing tags"), BarColumn(), TextColumn("{task.completed}/"
                  "{task.total}"), TimeRemainingColumn(), console=console) as bar:
        task = bar.add_task("tags", total=args.tags)
        summary = run_rfid_bench(args.tags, args.seed, Path(args.out),
                                 lambda done, total: bar.update(task, completed=done),
                                 settings)

    def cm(v):
        return "n/a" if v is None else f"{v * 100:.2f} cm"

    console.print(
        f"{summary['n_tags']} tags in {summary['worlds']} pile sets: read fraction "
        f"{summary['read_fraction']:.2f}; error median {cm(summary['median_error_m'])}, "
        f"p90 {cm(summary['p90_error_m'])}; occluded ({summary['n_occluded']}) median "
        f"{cm(summary['median_error_occluded_m'])}; {summary['mean_time_per_tag_s']:.3f} s/tag"
    )
    if (within := summary["within_k_std"])["1"] is not None:
        console.print(f"  error within 1 / 2 / 3 reported std: {within['1']:.2f} / "
                      f"{within['2']:.2f} / {within['3']:.2f} of the tags")
    for face, stats in summary["by_mount_face"].items():
        console.print(f"  tags on the {face} of their item ({stats['n_localized']}): median "
                      f"{cm(stats['median_error_m'])}, p90 {cm(stats['p90_error_m'])}")
    free = summary["free_space"]
    console.print(f"  same reads, pile ignored (free space): median {cm(free['median_error_m'])}, "
                  f"p90 {cm(free['p90_error_m'])}")
    table = Table(title="by reader model and world variant (overburden localizer)")
    for column in ("setting", "median", "p90", "occluded p90", "within 3 std", "s / tag",
                   "scan motion"):
        table.add_column(column, justify="left" if column == "setting" else "right")
    for row in summary["settings"]:
        within = row["within_k_std"]["3"]
        table.add_row(row["setting"], cm(row["median_error_m"]), cm(row["p90_error_m"]),
                      cm(row["p90_error_occluded_m"]),
                      "n/a" if within is None else f"{within:.2f}",
                      "n/a" if row["mean_time_per_tag_s"] is None
                      else f"{row['mean_time_per_tag_s']:.3f}",
                      f"{row['scan_motion_s_median']:.1f} s")
    console.print(table)
    console.print(f"wrote {Path(args.out) / 'summary.json'}, tags.jsonl, error_cdf.png, "
                  "error_vs_std.png")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    import platform
    import time
    from datetime import datetime

    from fusebot.bench.suites import get_suite, scenario_files_suite
    from fusebot.validation import parse_names

    if (args.suite is None) == (args.scenarios is None):
        raise InputError("bench: give --suite or --scenarios, one of them")
    suite = (get_suite(args.suite) if args.suite is not None
             else scenario_files_suite(args.scenarios))
    groups = parse_names(args.groups, "groups", suite.groups) if args.groups else suite.groups
    out = Path(args.out or f"out/bench/{suite.name}")
    if args.episodes > MAX_EPISODES:
        raise InputError(f"--episodes: at most {MAX_EPISODES} per group, got {args.episodes} "
                         "(a run resumes: add episodes later with a larger count)")
    most = WORKERS_PER_CORE * (os.cpu_count() or 1)
    if args.backend == "local" and args.workers > most:
        raise InputError(f"--workers: at most {most} here ({WORKERS_PER_CORE} per core; each "
                         f"holds a world, more only queue), got {args.workers}; a Ray cluster "
                         "takes more (--backend ray)")
    drawn = [(g, k, sc) for g, k, sc in suite.scenarios(args.episodes, args.seed) if g in groups]
    workspaces = {tuple(sc.workspace_size_m): sc.workspace for *_, sc in drawn}
    config = run_config(args, *workspaces.values())
    from fusebot.bench.policies import parse_policies  # the inputs are good: the library
    from fusebot.bench.provenance import provenance
    from fusebot.bench.records import append_record, read_episodes
    from fusebot.bench.runner import Job, check_one_setting_per_row, run_jobs
    from fusebot.bench.summary import several_groups, summarize

    policies = parse_policies(args.policies) if args.policies else list(suite.policies)
    jobs = [Job(suite.name, args.seed, group, k, scenario, tuple(policies),
                suite.configure(group, config), args.label)
            for group, k, scenario in drawn]
    episodes = out / "episodes.jsonl"
    records, rejected = read_episodes(episodes)
    check_one_setting_per_row(jobs, records, str(out))
    _say_rejected(episodes, rejected)
    already = {r["key"] for r in records}
    todo = sum(j.key(p) not in already for j in jobs for p in j.policies)
    started, t0 = datetime.now(UTC).isoformat(timespec="seconds"), time.perf_counter()
    machine = f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}"
    run = provenance(config) | {
        "command": "fusebot " + " ".join(sys.argv[1:]), "started": started,
        "machine": f"{machine}, {args.workers} worker(s), {args.backend}",
        "label": args.label, "episodes_to_run": todo}
    out.mkdir(parents=True, exist_ok=True)
    append_record(out / "runs.jsonl", run)  # before the first episode: what ran, from what
    with _world_cache(args.world_cache), episode_progress(make_console()) as progress:
        task = progress.add_task(f"{suite.name} episodes", total=todo)
        records = run_jobs(jobs, episodes, args.workers, args.backend,
                           on_done=lambda r: progress.advance(task, len(r)),
                           run_id=run["run_id"])
    append_record(out / "runs.jsonl", {"run_id": run["run_id"], "finished": True,
                                       "wall_s": time.perf_counter() - t0,
                                       "episodes_run": todo})
    report = _write_summary_and_report(out, *read_episodes(episodes))
    groups = summarize(records).get(suite.name, {})
    for group, by_policy in groups.items():
        if group == "all" and not several_groups(groups):  # the one group's rows again
            continue
        for policy, st in by_policy.items():
            actions = "/".join("-" if st[f"actions_p{q}"] is None else f"{st[f'actions_p{q}']:.1f}"
                               for q in (10, 50, 90))
            print(f"{group:12s} {policy:8s} success {st['successes']}/{st['n']}  actions "
                  f"p10/p50/p90 {actions}")
    print(f"wrote {episodes}, {out / 'summary.json'} and {report}")
    return 0


@contextmanager
def _world_cache(folder: str | None):
    """The world cache named ``folder`` (if given) for the workers this block starts,
    spawned or on Ray (they read it from the environment), as it was after."""
    from fusebot.sim.world_cache import WORLD_CACHE_ENV

    before = os.environ.get(WORLD_CACHE_ENV)
    if folder is not None:  # absolute: a Ray worker's working folder may be another
        os.environ[WORLD_CACHE_ENV] = os.path.abspath(folder)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(WORLD_CACHE_ENV, None)
        else:
            os.environ[WORLD_CACHE_ENV] = before


def episode_progress(console):
    """The bench's progress bar on ``console`` (a Rich console): the episodes done of
    those to run, and the time left at the pace so far (Rich's own estimate needs two
    updates within 30 s, so at a minute an episode it never said)."""
    from rich.progress import MofNCompleteColumn, Progress, ProgressColumn
    from rich.text import Text

    class TimeLeft(ProgressColumn):
        def render(self, task) -> Text:
            if not task.completed or not task.elapsed or task.remaining is None:
                return Text("-:--:--", style="progress.remaining")
            minutes, seconds = divmod(round(task.elapsed / task.completed * task.remaining), 60)
            hours, minutes = divmod(minutes, 60)
            return Text(f"{hours}:{minutes:02d}:{seconds:02d}", style="progress.remaining")

    return Progress(*Progress.get_default_columns()[:2], MofNCompleteColumn(), TimeLeft(),
                    console=console)


def cmd_report(args: argparse.Namespace) -> int:
    from fusebot.bench.records import read_episodes

    folder = Path(args.folder)
    episodes = folder / "episodes.jsonl"
    if folder.is_file():
        raise InputError(f"folder: {folder} is a file, not a folder (a `fusebot bench --out` one)")
    if not episodes.is_file():
        raise InputError(f"folder: no episodes.jsonl in {folder} (a `fusebot bench --out` folder)")
    records, rejected = read_episodes(episodes)
    if not records:
        unread = f"{len(rejected)} line(s) not read, first {rejected[0]}" if rejected else "empty"
        raise InputError(f"folder: {episodes} holds no episode record ({unread})")
    _say_rejected(episodes, rejected)
    report = _write_summary_and_report(folder, records, rejected)
    print(f"wrote {folder / 'summary.json'} and {report}")
    return 0


def _write_summary_and_report(out: Path, records: list[dict], rejected: list[str]) -> Path:
    """Summarize ``records`` (those of ``out/episodes.jsonl``, with a note per line that is
    not one: :func:`~fusebot.bench.records.read_episodes`) into ``out/summary.json`` and
    lay them out, with the provenance of ``out/runs.jsonl``, as ``out/report.md`` (and its
    figures); return the report's path. Runs nothing: the records are the results."""
    from fusebot.bench.records import finite_json, read_records
    from fusebot.bench.report import write_report
    from fusebot.bench.summary import by_pile_size, oracle_counts, summarize

    summary = summarize(records)
    text = json.dumps(finite_json(summary), indent=2, allow_nan=False)
    (out / "summary.json").write_text(text + "\n")
    return write_report(summary, out, read_records(out / "runs.jsonl"), rejected,
                        by_pile_size(records), oracle_counts(records), records)


def _say_rejected(episodes: Path, rejected: list[str]) -> None:
    """One line on standard error for the lines of ``episodes`` no summary can use."""
    if rejected:
        print(f"fusebot: {len(rejected)} line(s) of {episodes} not read, first "
              f"{one_line(rejected[0])}", file=sys.stderr)
