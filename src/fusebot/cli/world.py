"""Commands on one world: list and check scenarios, build a scene, map a scan, run and
record one search episode."""

from __future__ import annotations

import argparse
import contextlib
import json
import re
from pathlib import Path

from fusebot.cli.arguments import (
    DEFAULT_SCENARIO,
    check_search_sizes,
    checked_config,
    is_config_file,
    make_console,
    run_config,
)
from fusebot.validation import InputError


def cmd_scenarios(args: argparse.Namespace) -> int:
    from fusebot.sim.scenario import bundled_scenario_names, load_scenario

    for name in bundled_scenario_names():
        s = load_scenario(name)
        targets = ",".join(t.kind + ":tagged" * t.tagged for t in s.order())  # as --targets
        print(f"{name:20s} piles={s.piles} distractors={s.distractors} "
              f"tagged={s.tagged_distractors} targets={targets}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Check a scenario or a configuration as the commands do, sizes included: a scenario
    with the benchmark's settings, a configuration on the default scenario's workspace
    (what ``demo --config FILE`` searches)."""
    from fusebot.sim.scenario import load_scenario

    if is_config_file(args.file):
        config = checked_config(args.file, load_scenario(DEFAULT_SCENARIO).workspace)
        print(json.dumps(config.to_json(), indent=2))
    else:
        scenario = load_scenario(args.file)
        checked_config(None, scenario.workspace)
        print(json.dumps(scenario.model_dump(mode="json"), indent=2))
    return 0


def cmd_scene(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from fusebot.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed)
    from rich.table import Table  # the scenario is good: the library

    from fusebot.bench.leak_reading import hidden_items_picture
    from fusebot.geometry import square_scan_poses
    from fusebot.sim.camera import DepthNoise
    from fusebot.sim.generate import generate_world
    from fusebot.sim.truth import covering_objects, oracle_actions
    from fusebot.viz import label_image, save_contact_sheet

    console = make_console()
    t0 = time.perf_counter()
    with console.status(f"building {scenario.name} (seed {scenario.seed}): drop, settle, verify"):
        gen = generate_world(scenario, noise=DepthNoise(enabled=not args.no_noise))
    built_s = time.perf_counter() - t0
    world, camera = gen.world, gen.camera
    try:
        covers = covering_objects(world)
        table = Table(title=f"{scenario.name}  seed {scenario.seed}  (attempt {gen.attempt})")
        for col in ("#", "item", "pile", "dims cm", "RF", "tag EPC", "z cm", "covers target",
                    "hidden (shows)"):
            table.add_column(col)
        pos = world.positions_m()
        hidden = gen.hidden_fractions
        for o in world.objects:
            dims = "x".join(f"{d * 100:.0f}" for d in o.kind.dims_m)
            table.add_row(
                str(o.index), o.name, str(o.pile), dims, o.kind.rf_material.value,
                o.tag.epc if o.tag else "", f"{pos[o.index, 2] * 100:.1f}",
                "yes" if o.index in covers else "",
                f"yes ({hidden[o.index]:.0%})" if o.index in hidden else "",
            )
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
            hidden_items_picture(gen, out / "hidden_items.png"),
        ]
        summary = {
            "scenario": scenario.model_dump(mode="json"),
            "attempt": gen.attempt,
            "build_time_s": built_s,
            "target_visible_fraction": gen.target_visible_fraction,
            "hidden_fractions": {world.objects[i].name: f for i, f in hidden.items()},
            "target_covered_by": sorted(covers),
            "oracle_actions": oracle_actions(world),
            "objects": [
                {"index": o.index, "name": o.name, "kind": o.kind.name, "pile": o.pile,
                 "dims_m": o.kind.dims_m.tolist(), "rf_material": o.kind.rf_material.value,
                 "epc": o.tag.epc if o.tag else None, "position_m": pos[o.index].tolist()}
                for o in world.objects
            ],
        }
        (out / "scene.json").write_text(json.dumps(summary, indent=2))
        for p in [*written, out / "scene.json"]:
            console.print(f"wrote {p}")
    finally:
        camera.close()
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from fusebot.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed, targets=args.targets)
    config = run_config(args, scenario.workspace)
    from fusebot.bench.episode import run_sim_episode  # the inputs are good: the library
    from fusebot.bench.policies import parse_policies
    from fusebot.viz import save_step_figure

    console = make_console()
    (policy,) = parse_policies(args.policy)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _clear_earlier_demo(out)
    truth: dict = {}

    def remember_truth(robot):
        world = robot.generated.world  # every target's true position, for the pictures
        truth["xy"] = world.positions_m()[world.target_indices, :2]
        truth["robot"] = robot  # what each grasp lifted

    recorder = _recorder(args.rrd)

    def on_step(index, view, choice, mapping):
        kind = "the target" if choice.kind == "target" else f"mask {choice.mask}"
        console.print(f"step {index + 1}: grasp {kind}, score {choice.score:.4f}, "
                      f"quality {choice.grasp_quality:.2f}")
        save_step_figure(index, view, choice, out / STEP_PICTURE.format(index + 1),
                         truth.get("xy"))
        if recorder is not None:
            _record_mapping(recorder, mapping)

    def after_grasp():
        console.print(f"        {_lifted(truth['robot'])}")

    with contextlib.ExitStack() as stack:
        def searched(robot):
            robot = _saying_grasps(_rigged(args.rig, stack, robot), after_grasp)
            return robot if recorder is None else _recording_robot(robot, recorder)

        with console.status(f"{scenario.name} seed {scenario.seed}: build, scan, map, search"):
            result = run_sim_episode(scenario, policy, config, on_step=on_step,
                                     truth_hook=remember_truth, wrap_robot=searched)
    _close_recording(console, recorder, args.rrd)
    (out / "episode.json").write_text(json.dumps(result.to_json(), indent=2))
    verdict = _verdict(result)
    console.print(f"{verdict} in {result.n_actions} actions (oracle count "
                  f"{result.oracle_actions}); motion {result.motion_time_s:.0f} s, planning "
                  f"{result.planning_time_s:.1f} s")
    console.print(f"wrote {out / 'episode.json'} and {result.n_actions} step pictures")
    return 0


def cmd_map(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from fusebot.sim.scenario import load_scenario

    scenario = None if args.bag is not None else load_scenario(args.scenario, seed=args.seed)
    if scenario is not None:  # the map's size first, then the settings' (before the build)
        check_search_sizes(scenario.workspace, args.voxel, "--voxel")
    config = run_config(args)
    if scenario is not None:
        check_search_sizes(scenario.workspace, args.voxel, "--voxel", config.episode.localizer)
    from fusebot.mapping import candidate_areas  # the inputs are good: the library
    from fusebot.search import map_scan, run_scan
    from fusebot.viz import save_map_figure

    console = make_console()
    recorder = _recorder(args.rrd)
    with contextlib.ExitStack() as stack:
        if scenario is None:  # a recording, real or simulated: no ground truth
            from fusebot.adapters.rosbag import BagRobot

            robot = BagRobot(args.bag)
            check_search_sizes(robot.workspace, args.voxel, "--voxel", config.episode.localizer)
            target, database, truth = robot.target, robot.database, None
            source = f"the bag {args.bag}"
        else:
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
                               config.episode.localizer)
        elapsed = time.perf_counter() - t0
    areas = candidate_areas(mapping.occupancy)
    tags = [mapping.localization.estimates[e].position_m for e in mapping.kernel_tags]
    path = save_map_figure(mapping.occupancy, Path(args.out) / "rf_visual_map.png", tags, truth,
                           areas)
    if args.octomap:
        from fusebot.adapters.octomap import write_octomap

        console.print(f"wrote {write_octomap(mapping.visual, args.octomap)} (OctoMap)")
    if recorder is not None:
        _record_mapping(recorder, mapping)
    _close_recording(console, recorder, args.rrd)
    console.print(f"{len(scan.frames)} frames, {len(scan.reads)} RF reads, "
                  f"{len(mapping.localization.estimates)} tags heard, {len(tags)} kernels; "
                  f"scan + map in {elapsed:.2f} s")
    for rank, a in enumerate(areas[:5], start=1):
        x, y, z = a.center_m
        where = "" if truth is None else (
            f", {float(np.hypot(*(a.center_m[:2] - truth[:2]))):.2f} m from the target (truth)")
        console.print(f"  area {rank}: center ({x:+.3f}, {y:+.3f}, {z:.3f}) m, {a.n_voxels} "
                      f"voxels, mean p {a.mean_probability:.2e}, share "
                      f"{a.total_probability:.2f}{where}")
    console.print(f"wrote {path}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from fusebot.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario, seed=args.seed, targets=args.targets)
    if len(scenario.order()) > 1:
        raise InputError("targets: a bag records one target's search; give one target")
    config = run_config(args, scenario.workspace)
    from fusebot.adapters.rosbag import BagRecordingRobot, BagWriter  # the inputs are good
    from fusebot.bench.episode import run_sim_episode
    from fusebot.bench.policies import parse_policies

    console = make_console()
    (policy,) = parse_policies(args.policy)
    with BagWriter(args.out) as writer, contextlib.ExitStack() as stack:
        def recording(robot):
            return BagRecordingRobot(_rigged(args.rig, stack, robot), writer,
                                     robot.target_description(), robot.tag_database())

        with console.status(f"{scenario.name} seed {scenario.seed}: the episode, recorded"):
            result = run_sim_episode(scenario, policy, config, wrap_robot=recording)
    verdict = _verdict(result)
    console.print(f"{verdict} in {result.n_actions} actions; wrote the bag {args.out} (replay "
                  f"its scan: fusebot map --bag {args.out})")
    return 0


def _verdict(result) -> str:
    """How an episode (an :class:`~fusebot.search.records.EpisodeResult`) ended, in words."""
    found, wanted = sum(result.retrieved), len(result.retrieved)
    if result.success:
        return "retrieved the target" if wanted == 1 else f"retrieved all {wanted} targets"
    if wanted == 1:
        return f"failed: {result.failure_reason}"
    return f"retrieved {found} of {wanted} targets; failed: {result.failure_reason}"


#: The demo's picture of step k (from 1), and the names it may have given one: in an
#: --out folder used before, those and its episode.json are an earlier run's.
STEP_PICTURE = "step_{:02d}.png"
STEP_PICTURES = re.compile(r"step_\d{2,}\.png")


def _clear_earlier_demo(out: Path) -> None:
    """Remove what an earlier demo wrote into ``out`` (its episode.json and step pictures,
    nothing else), so the folder holds one run's."""
    for path in out.iterdir():
        if path.is_file() and (path.name == "episode.json" or STEP_PICTURES.fullmatch(path.name)):
            path.unlink()


def _lifted(robot) -> str:
    """What the world's ``robot`` (a :class:`~fusebot.sim.robot.SimRobot`) lifted with its
    last grasp, in words: its items' kinds (a target's said so), or that it came up empty."""
    world = robot.generated.world
    lifted = [world.objects[i] for i in robot.outcomes[-1].lifted]
    if not lifted:
        return "came up empty"
    return "lifted " + ", ".join(o.kind.name + " (a target)" * o.is_target for o in lifted)


def _saying_grasps(robot, said):
    """``robot`` (a :class:`~fusebot.robot.Robot`), calling ``said()`` after each grasp."""
    from fusebot.robot import RobotWrapper

    class Saying(RobotWrapper):
        def grasp(self, command):
            feedback = super().grasp(command)
            said()
            return feedback

    return Saying(robot)


def _rigged(rig: str, stack: contextlib.ExitStack, robot):
    """The robot the searcher talks to for the world's ``robot``: itself (``sim``), or the
    world behind the real drivers (``loopback``), closed with ``stack``."""
    if rig == "sim":
        return robot
    from fusebot.bench.loopback import loopback_robot

    return stack.enter_context(loopback_robot(robot))


def _recorder(path: str | None):
    """A Rerun recorder writing to ``path`` (None: no recording)."""
    if path is None:
        return None
    from fusebot.adapters.rerun_recording import RerunRecorder

    return RerunRecorder(path)


def _close_recording(console, recorder, path: str | None) -> None:
    """Close the Rerun recorder writing to ``path`` and say so (nothing without one)."""
    if recorder is not None:
        recorder.close()
        console.print(f"wrote {path} (Rerun: rerun {path})")


def _recording_robot(robot, recorder):
    from fusebot.adapters.rerun_recording import RecordingRobot

    return RecordingRobot(robot, recorder)


def _record_mapping(recorder, mapping) -> None:
    """The visual map, the distribution and the tag estimates of ``mapping``, now."""
    recorder.visual_map(mapping.visual)
    recorder.distribution(mapping.occupancy)
    recorder.tags(mapping.localization)
