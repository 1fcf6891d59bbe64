"""Faults the world injects, on real simulated scans and grasps; the episode never crashes
on a robot error: it retries once, or ends with the reason."""

import dataclasses

import numpy as np
import pytest

from fusebot.bench.config import RunConfig
from fusebot.bench.episode import run_sim_episode
from fusebot.geometry import pose_look_down
from fusebot.rf import SearchVolume, localize_tags
from fusebot.robot import GraspCommand, RobotError
from fusebot.search import run_scan
from fusebot.sim.faults import GHOST_OFFSET_M, Faults
from fusebot.sim.generate import generate_world
from fusebot.sim.rf_channel import tag_pose_m
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario

SMALL = Scenario(name="small", workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                 tagged_distractors=3, target="toy_block", target_visibility="visible",
                 seed=2)


@pytest.fixture(scope="module")
def built():
    world = generate_world(SMALL)
    yield world
    world.camera.close()


def _scan(built, faults):
    with SimRobot(SMALL, built=built, faults=faults) as robot:
        scan = run_scan(robot)
        return robot, scan


def test_rf_faults_drop_silence_and_move_what_the_reader_hears(built):
    robot, clean = _scan(built, None)
    world = robot.generated.world
    _, dropped = _scan(built, Faults(rf_drop=0.3))
    assert 0.6 < len(dropped.reads) / len(clean.reads) < 0.8
    _, silent = _scan(built, Faults(silent_tags=1))
    heard = sorted(set(clean.reads.epc.tolist()))
    assert len(set(silent.reads.epc.tolist())) == len(heard) - 1
    _, ghost = _scan(built, Faults(ghost_tag=True))
    moved = [e for e in heard if e not in set(silent.reads.epc.tolist())][0]  # the first
    index = next(i for i, o in enumerate(world.objects) if o.tag and o.tag.epc == moved)
    truth = tag_pose_m(world, index)[0]
    volume = SearchVolume.above(robot.workspace)
    est = localize_tags(ghost.reads, volume).estimates[moved]
    # The ghost is localized where its reads say it is, not where its item lies.
    assert np.linalg.norm(est.position_m[:2] - (truth + GHOST_OFFSET_M)[:2]) < 0.05


def test_depth_faults_make_holes_and_lose_frames(built):
    _, clean = _scan(built, None)
    _, holed = _scan(built, Faults(depth_holes=0.2))
    lost = [np.isnan(f.depth_m).mean() for f in holed.frames]
    base = [np.isnan(f.depth_m).mean() for f in clean.frames]
    assert 0.12 < np.mean(lost) - np.mean(base) < 0.25
    _, gone = _scan(built, Faults(lost_frames=1.0))
    assert all(np.isnan(f.depth_m).all() for f in gone.frames)


def test_a_slipping_grasp_holds_nothing_and_leaves_the_item_on_the_table(built):
    with SimRobot(SMALL, built=built, faults=Faults(grasp_slip=1.0)) as robot:
        world = robot.generated.world
        x, y, z = world.positions_m()[0]  # the target, in view
        feedback = robot.grasp(GraspCommand((x, y, z - 0.01), 0.0, 0.085))
        assert not feedback.holding and not world.removed[0] and world.on_table()[0]
        assert robot.outcomes[-1].lifted == ()


def test_timeouts_are_retried_and_twice_in_a_row_end_the_episode_with_the_reason():
    always = dataclasses.replace(RunConfig(), faults=Faults(timeouts=1.0))
    result = run_sim_episode(SMALL, "fusebot", always)
    assert not result.success and "robot error, twice in a row" in result.failure_reason
    assert result.robot_errors == 2 and result.n_actions == 0
    sometimes = dataclasses.replace(RunConfig(), faults=Faults(timeouts=0.1))
    result = run_sim_episode(SMALL, "fusebot", sometimes)
    assert result.robot_errors >= 1 and result.n_actions >= 1  # retried, and went on


def test_a_driver_error_is_a_robot_error():
    robot_faults = Faults(timeouts=1.0)
    with SimRobot(SMALL, faults=robot_faults) as robot, pytest.raises(RobotError, match="move"):
        robot.move_camera(pose_look_down(np.array([0.0, 0.0, 0.6])))


@pytest.mark.parametrize("field", ["rf_drop", "depth_holes", "grasp_slip", "timeouts"])
def test_a_share_outside_0_1_is_refused(field):
    with pytest.raises(ValueError, match=rf"{field}: must be in \[0, 1\] \(a (share|chance)\)"):
        Faults(**{field: 1.5})


def test_the_faults_suite_pairs_every_fault_with_no_fault_on_the_same_worlds():
    from fusebot.bench.suites import FAULT_GROUPS, get_suite

    suite = get_suite("faults")
    drawn = suite.scenarios(3, 5)
    for group in FAULT_GROUPS:
        seeds = [s.seed for g, _, s in drawn if g == group]
        assert seeds == [s.seed for g, _, s in drawn if g == "none"]
    assert suite.configure("none", RunConfig()) == RunConfig()
    assert suite.configure("rf-drop-30", RunConfig()).faults == Faults(rf_drop=0.3)


def test_the_nearest_metal_item_is_laid_beside_the_target():
    from conftest import build_handmade

    from fusebot.sim.faults import lay_metal_beside_target
    from fusebot.sim.world import SettleTolerance

    world = build_handmade([("toy_block", (0.0, 0.0)), ("soda_can", (0.2, 0.2)),
                            ("stapler", (-0.25, -0.22)), ("sponge", (-0.1, 0.0))])
    far = np.linalg.norm(world.positions_m()[1:3, :2], axis=1)
    assert lay_metal_beside_target(world, np.random.default_rng(0), SettleTolerance()) == 1
    gap = np.linalg.norm(world.positions_m()[1, :2] - world.positions_m()[0, :2])
    assert gap < 0.12 < far.min()  # aimed 6.8 cm off (block 5 cm, can 6.6 cm); it may roll
    assert world.on_table()[1]
    plain = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.15, 0.0))])
    assert lay_metal_beside_target(plain, np.random.default_rng(0), SettleTolerance()) is None
