"""The ``fusebot`` command line. Thin over the library; heavy imports happen per command."""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from datetime import UTC
from functools import partial
from pathlib import Path


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from fusebot.sim.scenario import bundled_scenario_names, load_scenario

    for name in bundled_scenario_names():
        s = load_scenario(name)
        print(f"{name:20s} piles={s.piles} distractors={s.distractors} "
              f"tagged={s.tagged_distractors} target={s.target}")  # fmt: skip
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from fusebot.bench.config import is_config_file, load_config
    from fusebot.sim.scenario import load_scenario

    if is_config_file(args.file):
        print(json.dumps(load_config(args.file).to_json(), indent=2))
    else:
        print(json.dumps(load_scenario(args.file).model_dump(mode="json"), indent=2))
    return 0


def _cmd_scene(args: argparse.Namespace) -> int:
    import time

    import numpy as np
    from rich.table import Table

    from fusebot.geometry import square_scan_poses
    from fusebot.sim.camera import DepthNoise
    from fusebot.sim.generate import generate_world
    from fusebot.sim.scenario import load_scenario
    from fusebot.sim.truth import covering_objects, oracle_actions
    from fusebot.viz import label_image, save_contact_sheet

    console = _console()
    scenario = load_scenario(args.scenario, seed=args.seed)
    t0 = time.perf_counter()
    with console.status(f"building {scenario.name} (seed {scenario.seed}): drop, settle, verify"):
        gen = generate_world(scenario, noise=DepthNoise(enabled=not args.no_noise))
    built_s = time.perf_counter() - t0
    world, camera = gen.world, gen.camera
    try:
        covers = covering_objects(world)
        table = Table(title=f"{scenario.name}  seed {scenario.seed}  (attempt {gen.attempt})")
        for col in ("#", "item", "pile", "dims cm", "RF", "tag EPC", "z cm", "covers target"):
            table.add_column(col)
        pos = world.positions_m()
        for o in world.objects:
            dims = "x".join(f"{d * 100:.0f}" for d in o.kind.dims_m)
            table.add_row(
                str(o.index), o.name, str(o.pile), dims, o.kind.rf_material.value,
                o.tag.epc if o.tag else "", f"{pos[o.index, 2] * 100:.1f}",
                "yes" if o.index in covers else "",
            )  # fmt: skip
        console.print(table)
        console.print(
            f"built in {built_s:.1f} s; target visible fraction "
            f"{gen.target_visible_fraction:.2f}; oracle count {oracle_actions(world)} actions"
        )
        out = Path(args.out)
        poses = square_scan_poses(scenario.workspace)
        rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, 2]))
        titles = [f"pose {k}: ({T[0, 3]:+.2f}, {T[1, 3]:+.2f}) m" for k, T in enumerate(poses)]
        with console.status("rendering the scan"):
            rgb = [camera.rgb(T, rng) for T in poses]
            depth = [camera.depth(T, rng) for T in poses]
            seg = [label_image(camera.segmentation(T)) for T in poses]
        written = [
            save_contact_sheet(rgb, out / "scan_rgb.png", titles),
            save_contact_sheet(depth, out / "scan_depth.png", titles, cmap="viridis",
                               colorbar_label="depth (m); black: no return"),
            save_contact_sheet(seg, out / "scan_segmentation.png", titles),
        ]  # fmt: skip
        summary = {
            "scenario": scenario.model_dump(mode="json"),
            "attempt": gen.attempt,
            "build_time_s": built_s,
            "target_visible_fraction": gen.target_visible_fraction,
            "target_covered_by": sorted(covers),
            "oracle_actions": oracle_actions(world),
            "objects": [
                {"index": o.index, "name": o.name, "kind": o.kind.name, "pile": o.pile,
                 "dims_m": o.kind.dims_m.tolist(), "rf_material": o.kind.rf_material.value,
                 "epc": o.tag.epc if o.tag else None, "position_m": pos[o.index].tolist()}
                for o in world.objects
            ],
        }  # fmt: skip
        (out / "scene.json").write_text(json.dumps(summary, indent=2))
        for p in [*written, out / "scene.json"]:
            console.print(f"wrote {p}")
    finally:
        camera.close()
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    import json

    from fusebot.bench.episode import run_sim_episode
    from fusebot.bench.policies import parse_policies
    from fusebot.sim.scenario import load_scenario
    from fusebot.viz import save_step_figure

    console = _console()
    scenario = load_scenario(args.scenario, seed=args.seed)
    (policy,) = parse_policies(args.policy)
    config = _run_config(args, scenario.workspace)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    truth: dict = {}

    def remember_truth(robot):
        truth["xy"] = robot.generated.world.positions_m()[0, :2].copy()

    recorder = _recorder(args.rrd)

    def on_step(index, view, choice, mapping):
        kind = "the target" if choice.mask == -1 else f"mask {choice.mask}"
        console.print(f"step {index + 1}: grasp {kind}, score {choice.score:.4f}, "
                      f"quality {choice.grasp_quality:.2f}")  # fmt: skip
        save_step_figure(index, view, choice, out / f"step_{index + 1:02d}.png", truth.get("xy"))
        if recorder is not None:
            _record_mapping(recorder, mapping)

    wrap = None if recorder is None else partial(_recording_robot, recorder=recorder)
    with console.status(f"{scenario.name} seed {scenario.seed}: build, scan, map, search"):
        result = run_sim_episode(scenario, policy, config, on_step=on_step,
                                 truth_hook=remember_truth, wrap_robot=wrap)  # fmt: skip
    if recorder is not None:
        recorder.close()
        console.print(f"wrote {args.rrd} (Rerun: rerun {args.rrd})")
    (out / "episode.json").write_text(json.dumps(result.to_json(), indent=2))
    verdict = "retrieved the target" if result.success else f"failed: {result.failure_reason}"
    console.print(f"{verdict} in {result.n_actions} actions (oracle count "
                  f"{result.oracle_actions}); motion {result.motion_time_s:.0f} s, planning "
                  f"{result.planning_time_s:.1f} s")  # fmt: skip
    console.print(f"wrote {out / 'episode.json'} and {result.n_actions} step pictures")
    return 0


def _cmd_map(args: argparse.Namespace) -> int:
    import contextlib
    import time

    import numpy as np

    from fusebot.mapping import candidate_areas
    from fusebot.search import map_scan, run_scan
    from fusebot.viz import save_map_figure

    console = _console()
    config = _run_config(args)
    recorder = _recorder(args.rrd)
    with contextlib.ExitStack() as stack:
        if args.bag is not None:  # a recording, real or simulated: no ground truth
            from fusebot.adapters.rosbag import BagRobot

            robot = BagRobot(args.bag)
            _check_voxel(robot.workspace, args.voxel, "--voxel")
            target, database, truth = robot.target, robot.database, None
            source = f"the bag {args.bag}"
        else:
            from fusebot.sim.scenario import load_scenario

            scenario = load_scenario(args.scenario, seed=args.seed)
            _check_voxel(scenario.workspace, args.voxel, "--voxel")  # before the build
            with console.status(f"building {scenario.name} (seed {scenario.seed})"):
                robot = stack.enter_context(config.sim_robot(scenario))
            target, database = robot.target_description(), robot.tag_database()
            truth = robot.generated.world.positions_m()[0]  # ground truth, for the picture
            source = "9 RGB-D frames, RFID reads along the path"
        t0 = time.perf_counter()
        with console.status(f"scanning: {source}"):
            scan = run_scan(robot if recorder is None else _recording_robot(robot, recorder))
        with console.status("RF-Visual mapping"):
            mapping = map_scan(scan, robot.workspace, database, target, args.voxel,
                               config.episode.localizer)  # fmt: skip
        elapsed = time.perf_counter() - t0
    areas = candidate_areas(mapping.occupancy)
    tags = [mapping.localization.estimates[e].position_m for e in mapping.kernel_tags]
    path = save_map_figure(mapping.occupancy, Path(args.out) / "rf_visual_map.png", tags, truth,
                           areas)  # fmt: skip
    if args.octomap:
        from fusebot.adapters.octomap import write_octomap

        console.print(f"wrote {write_octomap(mapping.visual, args.octomap)} (OctoMap)")
    if recorder is not None:
        _record_mapping(recorder, mapping)
        recorder.close()
        console.print(f"wrote {args.rrd} (Rerun: rerun {args.rrd})")
    console.print(f"{len(scan.frames)} frames, {len(scan.reads)} RF reads, "
                  f"{len(mapping.localization.estimates)} tags heard, {len(tags)} kernels; "
                  f"scan + map in {elapsed:.2f} s")  # fmt: skip
    for rank, a in enumerate(areas[:5], start=1):
        x, y, z = a.center_m
        where = "" if truth is None else (
            f", {float(np.hypot(*(a.center_m[:2] - truth[:2]))):.2f} m from the target (truth)")
        console.print(f"  area {rank}: center ({x:+.3f}, {y:+.3f}, {z:.3f}) m, {a.n_voxels} "
                      f"voxels, mean p {a.mean_probability:.2e}, share "
                      f"{a.total_probability:.2f}{where}")  # fmt: skip
    console.print(f"wrote {path}")
    return 0


def _check_voxel(workspace, voxel_size_m: float, name: str) -> None:
    """Refuse a voxel size whose grid over ``workspace`` would be too large, naming the
    argument or field ``name``, before anything is built."""
    from fusebot.search.scan import workspace_grid

    try:
        workspace_grid(workspace, voxel_size_m)
    except ValueError as err:
        raise ValueError(f"{name}: {err}") from None


def _episode_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments of one simulated episode: scenario, seed, policy, reader."""
    s.add_argument("--scenario", default="paper-2piles-20", help="bundled name or TOML file")
    s.add_argument("--seed", type=_non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--policy", default="fusebot", help=_one_of(POLICY_NAMES))
    _settings_arguments(s)


def _settings_arguments(s: argparse.ArgumentParser) -> None:
    """The run's settings: the world's reader and a configuration file."""
    s.add_argument("--reader", choices=READER_NAMES, default=None,
                   help="the world's RFID reader (default fcc: a hopping commercial reader)")
    s.add_argument("--config", default=None, metavar="FILE.toml",
                   help="every other setting (fusebot.bench.config), e.g. the localizer's")


def _run_config(args: argparse.Namespace, *workspaces):
    """The run's settings: ``--config``'s file (default: the benchmark's), its reader
    replaced by ``--reader`` when given; its voxel size checked on every one of the
    ``workspaces`` the run will map, before any world is built."""
    import dataclasses

    from fusebot.bench.config import RunConfig, load_config

    config = load_config(args.config) if args.config else RunConfig()
    for workspace in workspaces:
        _check_voxel(workspace, config.episode.voxel_size_m, "[episode] voxel_size_m")
    return config if args.reader is None else dataclasses.replace(config, reader=args.reader)


def _cmd_record(args: argparse.Namespace) -> int:

    from fusebot.adapters.rosbag import BagRecordingRobot, BagWriter
    from fusebot.bench.episode import run_sim_episode
    from fusebot.bench.policies import parse_policies
    from fusebot.sim.scenario import load_scenario

    console = _console()
    scenario = load_scenario(args.scenario, seed=args.seed)
    (policy,) = parse_policies(args.policy)
    config = _run_config(args, scenario.workspace)
    with BagWriter(args.out) as writer:
        def recording(robot):
            return BagRecordingRobot(robot, writer, robot.target_description(),
                                     robot.tag_database())  # fmt: skip

        with console.status(f"{scenario.name} seed {scenario.seed}: the episode, recorded"):
            result = run_sim_episode(scenario, policy, config, wrap_robot=recording)
    verdict = "retrieved the target" if result.success else f"failed: {result.failure_reason}"
    console.print(f"{verdict} in {result.n_actions} actions; wrote the bag {args.out} (replay "
                  f"its scan: fusebot map --bag {args.out})")  # fmt: skip
    return 0


def _recorder(path: str | None):
    """A Rerun recorder writing to ``path`` (None: no recording)."""
    if path is None:
        return None
    from fusebot.adapters.rerun_recording import RerunRecorder

    return RerunRecorder(path)


def _recording_robot(robot, recorder):
    from fusebot.adapters.rerun_recording import RecordingRobot

    return RecordingRobot(robot, recorder)


def _record_mapping(recorder, mapping) -> None:
    """The visual map, the distribution and the tag estimates of ``mapping``, now."""
    recorder.visual_map(mapping.visual)
    recorder.distribution(mapping.occupancy)
    recorder.tags(mapping.localization)


def _cmd_rfid_bench(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    from rich.table import Table

    from fusebot.bench.policies import parse_names
    from fusebot.bench.rfid import SETTINGS, run_rfid_bench

    settings = tuple(parse_names(args.settings, "settings", SETTINGS)) if args.settings else None
    console = _console()
    with Progress(TextColumn("localizing tags"), BarColumn(), TextColumn("{task.completed}/"
                  "{task.total}"), TimeRemainingColumn(), console=console) as bar:  # fmt: skip
        task = bar.add_task("tags", total=args.tags)
        summary = run_rfid_bench(args.tags, args.seed, Path(args.out),
                                 lambda done, total: bar.update(task, completed=done),
                                 settings)  # fmt: skip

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
                      f"{within['2']:.2f} / {within['3']:.2f} of the tags")  # fmt: skip
    for face, stats in summary["by_mount_face"].items():
        console.print(f"  tags on the {face} of their item ({stats['n_localized']}): median "
                      f"{cm(stats['median_error_m'])}, p90 {cm(stats['p90_error_m'])}")  # fmt: skip
    free = summary["free_space"]
    console.print(f"  same reads, pile ignored (free space): median {cm(free['median_error_m'])}, "
                  f"p90 {cm(free['p90_error_m'])}")  # fmt: skip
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
                      f"{row['scan_motion_s_median']:.1f} s")  # fmt: skip
    console.print(table)
    console.print(f"wrote {Path(args.out) / 'summary.json'}, tags.jsonl, error_cdf.png, "
                  "error_vs_std.png")  # fmt: skip
    return 0


def _cmd_rf_localize(args: argparse.Namespace) -> int:
    from rich.table import Table

    from fusebot.adapters import READER_UNITS, load_reads
    from fusebot.rf import LocalizerConfig, SearchVolume, localize_tags

    units = READER_UNITS[args.units]
    reads, dropped = load_reads(args.reads, args.poses, units, args.clock_offset,
                                args.antenna_offset)  # fmt: skip
    if args.volume is not None:
        volume = SearchVolume(tuple(args.volume[:3]), tuple(args.volume[3:]))
    else:  # under the antenna's path, 0.3 m around it, from the table up
        lo, hi = reads.antenna_m.min(axis=0), reads.antenna_m.max(axis=0)
        volume = SearchVolume((lo[0] - 0.3, lo[1] - 0.3, 0.0),
                              (hi[0] + 0.3, hi[1] + 0.3, max(lo[2] - 0.05, 0.01)))  # fmt: skip
    config = LocalizerConfig(table_z_m=None if args.free_space else 0.0,
                             phase_period_rad=units.phase_period_rad)  # fmt: skip
    loc = localize_tags(reads, volume, config=config)
    rows = [_estimate_json(est) for est in loc.estimates.values()]
    console = _console()
    model = "free space" if args.free_space else "a table at z = 0"
    console.print(f"{len(reads)} reads of {len(rows)} tags ({dropped} outside the pose log's "
                  f"span dropped), localized in {model}")  # fmt: skip
    table = Table()
    line = any(row["line"] for row in rows)
    columns = ["EPC", "x, y, z (cm)", "std (cm), largest last", "quality", "reads"]
    for column in columns + ["along, from line (cm) +- std"] * line:
        table.add_column(column)
    def cm(values, sep, digits):
        return "-" if values is None else sep.join(
            "unobservable" if v is None else f"{v * 100:.{digits}f}" for v in values)

    for row in rows:
        cells = [row["epc"], cm(row["position_m"], ", ", 1), cm(row["std_m"], " / ", 2),
                 row["quality"] + (f": {row['reason']}" if row["reason"] else "")
                 + (f", on the volume's {' '.join(row['at_bounds'])}" if row["at_bounds"]
                    else ""),
                 str(row["n_reads"])]  # fmt: skip
        if line:
            ring = row["line"]
            cells.append("-" if ring is None else
                         f"{cm([ring['along_m'], ring['radius_m']], ', ', 1)} +- "
                         f"{cm(ring['std_m'], ' / ', 2)}")  # fmt: skip
        table.add_row(*cells)
    console.print(table)
    if line:
        console.print("along a straight-line scan the angle around the line is unobservable: "
                      "the tag is on the ring of that radius")  # fmt: skip
    if args.out:
        result = {"tags": rows, "dropped_reads": dropped, "free_space": args.free_space,
                  "volume_m": [volume.lower_m, volume.upper_m]}  # fmt: skip
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # as every other --out
        Path(args.out).write_text(json.dumps(result, indent=2))
        console.print(f"wrote {args.out}")
    if args.plot:
        from fusebot.viz import save_tag_figure

        save_tag_figure(reads.antenna_m, list(loc.estimates.values()), Path(args.plot),
                        (volume.lower_m, volume.upper_m))  # fmt: skip
        console.print(f"wrote {args.plot}")
    return 0


def _estimate_json(est) -> dict:
    """A :class:`~fusebot.rf.TagEstimate` as plain JSON types (meters, radians)."""
    import numpy as np

    def plain(a):
        return None if a is None else np.asarray(a).tolist()

    def finite(std):  # an unobservable direction's std (inf) as null
        return None if not np.isfinite(std) else float(std)

    ring = est.line
    return {"epc": est.epc, "quality": est.quality.value, "reason": est.reason,
            "n_reads": est.n_reads, "residual_rad": est.residual_rad,
            "position_m": plain(est.position_m),
            "std_m": None if est.std_m is None else [finite(v) for v in est.std_m],
            "axes": [{"direction": plain(ax.direction), "std_m": finite(ax.std_m),
                      "quality": ax.quality.value} for ax in est.axes],
            "covariance_m2": plain(est.covariance_m2),
            "unobservable": plain(est.unobservable),
            "line": None if ring is None else {
                "origin_m": plain(ring.origin_m), "direction": plain(ring.direction),
                "along_m": ring.along_m, "radius_m": ring.radius_m,
                "std_m": plain(ring.std_m), "covariance_m2": plain(ring.covariance_m2)},
            "at_bounds": list(est.at_bounds)}  # fmt: skip


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text}")
    return value


def _cmd_bench(args: argparse.Namespace) -> int:
    import os
    import platform
    import time
    from datetime import datetime

    from rich.progress import MofNCompleteColumn, Progress, TimeRemainingColumn

    from fusebot.bench.policies import parse_names, parse_policies
    from fusebot.bench.provenance import provenance
    from fusebot.bench.records import append_record, read_episodes
    from fusebot.bench.runner import Job, run_jobs
    from fusebot.bench.suites import get_suite, scenario_files_suite
    from fusebot.bench.summary import summarize

    if (args.suite is None) == (args.scenarios is None):
        raise ValueError("bench: give --suite or --scenarios, one of them")
    suite = (get_suite(args.suite) if args.suite is not None
             else scenario_files_suite(args.scenarios))  # fmt: skip
    policies = parse_policies(args.policies) if args.policies else list(suite.policies)
    groups = parse_names(args.groups, "groups", suite.groups) if args.groups else suite.groups
    out = Path(args.out or f"out/bench/{suite.name}")
    if args.episodes > MAX_EPISODES:
        raise ValueError(f"--episodes: at most {MAX_EPISODES} per group, got {args.episodes} "
                         "(a run resumes: add episodes later with a larger count)")  # fmt: skip
    drawn = [(g, k, sc) for g, k, sc in suite.scenarios(args.episodes, args.seed) if g in groups]
    workspaces = {tuple(sc.workspace_size_m): sc.workspace for *_, sc in drawn}
    config = _run_config(args, *workspaces.values())
    jobs = [Job(suite.name, args.seed, group, k, scenario, tuple(policies),
                suite.configure(group, config)) for group, k, scenario in drawn]  # fmt: skip
    episodes = out / "episodes.jsonl"
    records, rejected = read_episodes(episodes)
    _say_rejected(episodes, rejected)
    already = {r["key"] for r in records}
    todo = sum(j.key(p) not in already for j in jobs for p in j.policies)
    started, t0 = datetime.now(UTC).isoformat(timespec="seconds"), time.perf_counter()
    machine = f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}"
    run = provenance(config) | {
        "command": "fusebot " + " ".join(sys.argv[1:]), "started": started,
        "machine": f"{machine}, {args.workers} worker(s), {args.backend}",
        "episodes_to_run": todo}  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    append_record(out / "runs.jsonl", run)  # before the first episode: what ran, from what
    columns = (*Progress.get_default_columns()[:2], MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns) as progress:
        task = progress.add_task(f"{suite.name} episodes", total=todo)
        records = run_jobs(jobs, episodes, args.workers, args.backend,
                           on_done=lambda r: progress.advance(task, len(r)),
                           run_id=run["run_id"])  # fmt: skip
    append_record(out / "runs.jsonl", {"run_id": run["run_id"], "finished": True,
                                       "wall_s": time.perf_counter() - t0,
                                       "episodes_run": todo})  # fmt: skip
    report = _write_summary_and_report(out, *read_episodes(episodes))
    for group, by_policy in summarize(records).get(suite.name, {}).items():
        for policy, st in by_policy.items():
            actions = "/".join("-" if st[f"actions_p{q}"] is None else f"{st[f'actions_p{q}']:.1f}"
                               for q in (10, 50, 90))  # fmt: skip
            print(f"{group:12s} {policy:8s} success {st['successes']}/{st['n']}  actions "
                  f"p10/p50/p90 {actions}")  # fmt: skip
    print(f"wrote {episodes}, {out / 'summary.json'} and {report}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from fusebot.bench.records import read_episodes

    folder = Path(args.folder)
    episodes = folder / "episodes.jsonl"
    if not episodes.is_file():
        raise ValueError(f"folder: no episodes.jsonl in {folder} (a `fusebot bench --out` folder)")
    records, rejected = read_episodes(episodes)
    if not records:
        unread = f"{len(rejected)} line(s) not read, first {rejected[0]}" if rejected else "empty"
        raise ValueError(f"folder: {episodes} holds no episode record ({unread})")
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
                        by_pile_size(records), oracle_counts(records))


def _say_rejected(episodes: Path, rejected: list[str]) -> None:
    """One line on standard error for the lines of ``episodes`` no summary can use."""
    if rejected:
        print(f"fusebot: {len(rejected)} line(s) of {episodes} not read, first "
              f"{_one_line(rejected[0])}", file=sys.stderr)  # fmt: skip


class _Parser(argparse.ArgumentParser):
    """Bad arguments in one line, naming the argument (the usage is in ``--help``); no
    abbreviated options (``--su`` is not ``--suite``)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, allow_abbrev=False, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {_one_line(message)}\n")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default in its help, unless it has none or its help names it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        none = any(action.default is v for v in (None, False, argparse.SUPPRESS))
        if none or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def _console():
    """A Rich console. Piped or written to a file, it is as wide as its tables need: Rich
    would cut them to 80 columns (EPCs and item names cut short)."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=1000)


def _one_line(text: str) -> str:
    """``text`` with its line breaks shown, not taken (a message quoting user input)."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="fusebot", description="RF-Visual mechanical search.")
    p.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("scenarios", help="list the bundled scenarios")
    s.set_defaults(func=_cmd_scenarios)

    s = sub.add_parser("validate", help="check a scenario or a run configuration (--config) "
                       "and print it with its defaults")  # fmt: skip
    s.add_argument("file", help="a bundled scenario's name, or a scenario or configuration "
                   "TOML file")  # fmt: skip
    s.set_defaults(func=_cmd_validate)

    s = sub.add_parser("scene", help="build a scenario and write pictures of the scan")
    s.add_argument("--scenario", default="paper-2piles-20", help="bundled name or TOML file")
    s.add_argument("--seed", type=_non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--out", type=_output_folder, default="out/scene", help="output folder")
    s.add_argument("--no-noise", action="store_true", help="perfect depth")
    s.set_defaults(func=_cmd_scene)

    s = sub.add_parser("demo", help="run one search episode and write a picture per step")
    _episode_arguments(s)
    s.add_argument("--out", type=_output_folder, default="out/demo", help="output folder")
    s.add_argument("--rrd", type=_output_file, default=None, metavar="FILE.rrd",
                   help="also record the episode in 3D for Rerun")
    s.set_defaults(func=_cmd_demo)

    s = sub.add_parser("map", help="scan a scenario and write its RF-Visual map (Fig. 3)")
    s.add_argument("--scenario", default="paper-2piles-20", help="bundled name or TOML file")
    s.add_argument("--seed", type=_non_negative_int, default=None,
                   help="override the seed (default: the scenario's own)")
    s.add_argument("--voxel", type=_positive_float, default=0.025, help="voxel size (m)")
    s.add_argument("--out", type=_output_folder, default="out/map", help="output folder")
    s.add_argument("--octomap", type=_output_file, default=None, metavar="FILE.bt",
                   help="also write the visual map as a binary OctoMap")
    s.add_argument("--rrd", type=_output_file, default=None, metavar="FILE.rrd",
                   help="also record the scan and the map for Rerun")
    s.add_argument("--bag", default=None, metavar="DIR",
                   help="replay a rosbag2 recording's scan instead of building a scenario")
    _settings_arguments(s)
    s.set_defaults(func=_cmd_map)

    s = sub.add_parser("record", help="run one search episode, recording its sensor streams "
                       "as a ROS 2 bag (MCAP)")  # fmt: skip
    _episode_arguments(s)
    s.add_argument("--out", type=_output_folder, required=True, metavar="DIR",
                   help="the new bag directory")
    s.set_defaults(func=_cmd_record)

    s = sub.add_parser("bench", help="policies against each other on a suite of seeded worlds")
    s.add_argument("--suite", default=None, help=_one_of(SUITE_NAMES))
    s.add_argument("--scenarios", nargs="+", default=None, metavar="FILE.toml",
                   help="your own scenario files instead of a suite: one group per file, "
                        "--episodes seeds from each file's")  # fmt: skip
    s.add_argument("--episodes", type=_positive_int, default=10, help="scenarios per group")
    s.add_argument("--seed", type=_non_negative_int, default=0,
                   help="the suite's seed: one seed, one set of worlds")
    s.add_argument("--policies", default=None, help="comma-separated; default: the suite's")
    s.add_argument("--groups", default=None, help="comma-separated: run only these groups")
    s.add_argument("--workers", type=_positive_int, default=1, help="episodes run in parallel")
    s.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where episodes run: worker processes here, or a Ray cluster")
    _settings_arguments(s)
    s.add_argument("--out", type=_output_folder, default=None,
                   help="output folder (default out/bench/SUITE)")
    s.set_defaults(func=_cmd_bench)

    s = sub.add_parser("report", help="rewrite a bench folder's summary and report from its "
                       "records, running nothing")  # fmt: skip
    s.add_argument("folder", help="a `fusebot bench --out` folder (episodes.jsonl, runs.jsonl)")
    s.set_defaults(func=_cmd_report)

    s = sub.add_parser("rfid-bench", help="RFID localization accuracy in random piles")
    s.add_argument("--tags", type=_positive_int, default=50, help="tags to localize at least")
    s.add_argument("--seed", type=_non_negative_int, default=0, help="the piles' seed")
    s.add_argument("--out", type=_output_folder, default="out/rfid-bench", help="output folder")
    s.add_argument("--settings", default=None,
                   help="comma-separated settings to measure, the first counted (default: all)")
    s.set_defaults(func=_cmd_rfid_bench)

    rf = sub.add_parser("rf", help="RFID tools for real data").add_subparsers(
        dest="rf_command", required=True)  # fmt: skip
    s = rf.add_parser("localize", help="localize the tags of a reader log with the arm's poses")
    s.add_argument("--reads", required=True, help="reads CSV (see fusebot.adapters.reader_log)")
    s.add_argument("--poses", required=True, help="antenna pose CSV, on the reader's clock")
    s.add_argument("--units", choices=sorted(READER_UNIT_NAMES), default="impinj",
                   help="the reader's units (default impinj: LLRP)")  # fmt: skip
    s.add_argument("--free-space", action="store_true", help="no table under the tags")
    s.add_argument("--clock-offset", type=_finite_float, default=0.0,
                   help="seconds added to the reader's timestamps")  # fmt: skip
    s.add_argument("--antenna-offset", type=_finite_float, nargs=3, default=None,
                   metavar=("X", "Y", "Z"), help="antenna in the tool frame, m (tool poses)")
    s.add_argument("--volume", type=_finite_float, nargs=6, default=None,
                   metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                   help="where the tags may be, m (default: 0.3 m around the antenna's path, "
                   "from the table to below it)")  # fmt: skip
    s.add_argument("--out", type=_output_file, default=None,
                   help="write the estimates as JSON here")
    s.add_argument("--plot", type=_output_file, default=None, metavar="FILE.png",
                   help="draw the antenna's path and the estimates with their ellipses")
    s.set_defaults(func=_cmd_rf_localize)
    return p


#: The most episodes per group ``fusebot bench`` takes: its jobs are drawn before it starts,
#: and 10,000 episodes of a policy are about two days of this machine.
MAX_EPISODES = 10_000
#: The world's reader models (fusebot.sim.reader.READERS, the default first), for
#: ``--reader``; kept here so that parsing imports no simulator.
READER_NAMES = ("fcc", "etsi", "idealized")
#: The benchmark's suites and policies (fusebot.bench.suites.SUITES and
#: fusebot.bench.policies.POLICIES), for ``--help``; kept here for the same reason.
SUITE_NAMES = ("table1", "table1-tagged", "complexity", "num-tags", "tag-distance",
               "policy-ablation", "faults", "soft-items")  # fmt: skip
POLICY_NAMES = ("fusebot", "expected-payoff", "fusebot-no-rf", "expected-payoff-no-rf",
                "fusebot-paper-rf", "fusebot-rf-ceiling", "xray", "xray-learned", "xray-gq",
                "naive", "largest", "random", "oracle")  # fmt: skip
#: Reader unit conventions ``fusebot rf localize --units`` accepts (fusebot.adapters).
READER_UNIT_NAMES = ("impinj", "impinj-etsi", "thingmagic", "si")


def _one_of(names: tuple[str, ...]) -> str:
    """``names`` as a help text: "a, b or c"."""
    return f"{', '.join(names[:-1])} or {names[-1]}"


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _output_folder(text: str) -> str:
    """A folder the command may write into: not a file, under a writable folder (made
    when the command writes)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    _check_writable_ancestor(path, path)
    return text


def _output_file(text: str) -> str:
    """A file the command may write: not a folder, under a writable folder (made when the
    command writes)."""
    path = Path(text)
    if path.is_dir() or text.endswith(("/", "\\")):
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    _check_writable_ancestor(path.parent, path)
    return text


def _check_writable_ancestor(folder: Path, target: Path) -> None:
    """``folder``'s nearest existing ancestor (itself included) is a folder we may write
    in, so that ``target`` can be made there."""
    import os

    ancestor = folder
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{ancestor} is a file: {target} cannot be made")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{ancestor} is not writable")


def _int_at_least(low: int, text: str) -> int:
    """``text`` as an integer of at least ``low`` (an argparse type, by :func:`partial`)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
    return value


_positive_int = partial(_int_at_least, 1)
_non_negative_int = partial(_int_at_least, 0)


class _Terminated(Exception):
    """SIGTERM, raised where the program is, so it ends as Ctrl-C does."""


def _raise_terminated(signum, frame) -> None:
    raise _Terminated


def main(argv: list[str] | None = None) -> int:
    """Run a command; a bad input ends it in one line with exit 2, Ctrl-C with 130 and
    SIGTERM with 143 (records already written are kept; a bench resumes from them)."""
    import signal
    import threading

    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")  # fmt: skip
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if on_main_thread else None
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("fusebot: interrupted (Ctrl-C); what had finished is kept", file=sys.stderr)
        return 130
    except _Terminated:
        print("fusebot: terminated (SIGTERM); what had finished is kept", file=sys.stderr)
        return 143
    except ValueError as err:  # ScenarioError and bad arguments found by the library
        print(f"fusebot: error: {_one_line(str(err))}", file=sys.stderr)
        return 2
    except MemoryError:  # a size no check foresaw: still one line
        print("fusebot: error: out of memory (a smaller problem, or more memory)",
              file=sys.stderr)  # fmt: skip
        return 2
    except OSError as err:
        where = err.filename or ""
        print(f"fusebot: error: {_one_line(f'{err.strerror or err}: {where}')}", file=sys.stderr)
        return 2
    finally:
        if on_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
