"""Scenario worlds: determinism, target visibility, ground truth, depth noise."""

import numpy as np
import pytest
from conftest import build_handmade

from fusebot.cli import main
from fusebot.geometry import pose_look_down, square_scan_poses
from fusebot.robot import GraspCommand, Robot
from fusebot.sim.camera import DepthNoise
from fusebot.sim.generate import generate_world
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Visibility, load_scenario
from fusebot.sim.truth import (
    OCCLUDED_MAX_FRACTION,
    covering_objects,
    oracle_actions,
    visible_fraction,
)


@pytest.fixture(scope="module")
def _occluded_builds():
    """The same occluded scenario built twice."""
    scenario = load_scenario("paper-1pile", seed=3)
    builds = [generate_world(scenario), generate_world(scenario)]
    yield scenario, builds
    for built in builds:
        built.camera.close()


@pytest.fixture
def occluded_pair(_occluded_builds):
    """A robot in each of the two builds, forks of its own for each test (what one test
    grasps or reads does not reach the next)."""
    scenario, builds = _occluded_builds
    robots = [SimRobot(scenario, built=built) for built in builds]
    yield robots
    for r in robots:
        r.close()


def test_sim_robot_implements_the_protocol(occluded_pair):
    assert isinstance(occluded_pair[0], Robot)


def test_occluded_target_is_hidden_from_every_scan_pose(occluded_pair):
    gen = occluded_pair[0].generated
    assert gen.target_visible_fraction <= OCCLUDED_MAX_FRACTION
    poses = square_scan_poses(gen.world.workspace)
    assert visible_fraction(gen.camera, poses) == gen.target_visible_fraction
    assert len(covering_objects(gen.world)) >= 1
    assert np.all(gen.world.on_table()[~gen.world.removed])


def test_same_scenario_and_seed_give_identical_worlds(occluded_pair):
    a, b = occluded_pair
    np.testing.assert_array_equal(a.generated.world.positions_m(), b.generated.world.positions_m())
    for robot in (a, b):
        robot.move_camera(square_scan_poses(robot.workspace)[3])
    fa, fb = a.capture(), b.capture()
    np.testing.assert_array_equal(fa.rgb, fb.rgb)
    np.testing.assert_array_equal(fa.depth_m, fb.depth_m)
    # The same grasp has the same physical outcome.
    top = int(np.argmax(a.generated.world.positions_m()[:, 2]))
    x, y, z = a.generated.world.positions_m()[top]
    command = GraspCommand((float(x), float(y), float(z)), 0.3, 0.085)
    assert a.grasp(command) == b.grasp(command)
    assert a.outcomes[-1] == b.outcomes[-1]
    np.testing.assert_array_equal(a.generated.world.positions_m(), b.generated.world.positions_m())
    assert a.motion_time_s == b.motion_time_s > 0


def test_visible_target_scenario():
    scenario = load_scenario("paper-1pile", seed=1).model_copy(
        update={"target_visibility": Visibility.VISIBLE}
    )
    with SimRobot(scenario) as robot:
        assert robot.generated.target_visible_fraction >= 0.5


def test_covering_ground_truth_on_a_handmade_stack(perfect_camera):
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.0, 0.0)),
                            ("eraser", (0.15, 0.0))])
    assert covering_objects(world) == {1}
    assert oracle_actions(world) == 2
    assert covering_objects(world, 2) == set()
    camera = perfect_camera(world)
    assert visible_fraction(camera, [pose_look_down(np.array([0.0, 0.0, 0.6]))]) < 0.05
    world.move_to_bin(1)
    assert covering_objects(world) == set()
    assert visible_fraction(camera, [pose_look_down(np.array([0.0, 0.0, 0.6]))]) > 0.95


def test_depth_noise_grows_with_distance_and_drops_edges():
    rng = np.random.default_rng(0)
    noise = DepthNoise(shadow=False, random_dropout=0.0)
    stds = []
    for z in (0.4, 0.8, 1.6):
        truth = np.full((200, 200), z, dtype=np.float32)
        stds.append(np.nanstd(noise.apply(truth, 615.0, rng) - truth))
    assert stds[0] < stds[1] < stds[2]
    assert stds[2] / stds[1] == pytest.approx(4.0, rel=0.25)  # sigma ~ z^2
    step = np.full((100, 100), 0.6, dtype=np.float32)
    step[:, 50:] = 0.45
    noisy = DepthNoise().apply(step, 615.0, rng)
    assert np.isnan(noisy[:, 40:50]).mean() > 0.5  # the stereo shadow beside the edge
    assert np.isnan(noisy[:, :30]).mean() < 0.01
    clean = DepthNoise(enabled=False).apply(step, 615.0, rng)
    np.testing.assert_array_equal(clean, step)
    assert np.isnan(noise.apply(np.full((4, 4), 0.1, np.float32), 615.0, rng)).all()  # too near


def test_cli_scene_writes_pictures(tmp_path):
    assert main(["scene", "--scenario", "paper-1pile", "--seed", "3", "--out", str(tmp_path)]) == 0
    for name in ("scan_rgb.png", "scan_depth.png", "scan_segmentation.png", "scene.json"):
        assert (tmp_path / name).stat().st_size > 1000


def test_sim_robot_collects_rfid_reads_along_its_motion(occluded_pair):
    robot = occluded_pair[0]
    robot.read_rfid()
    poses = square_scan_poses(robot.workspace)
    for T in [*poses, poses[0]]:
        robot.move_camera(T)
    reads = robot.read_rfid()
    database = robot.tag_database()
    assert len(database) == robot.scenario.tagged_distractors + robot.scenario.target_tagged
    assert set(reads.epc.tolist()) <= {item.epc for item in database}
    # Reads come from many antenna positions along the path, not only the waypoints.
    assert len(np.unique(reads.antenna_m, axis=0)) > 4 * len(poses)
    assert len(robot.read_rfid()) == 0  # the buffer empties on read


def test_the_stereo_shadow_kernel_marks_what_a_pass_per_shift_marks():
    """The shadow's kernel against the plain reference it replaced: a pixel is hidden from
    the right imager when a pixel s columns to its right is nearer by more than s pixels of
    disparity; NaN hides nothing."""
    from fusebot.sim.camera import _stereo_shadow

    rng = np.random.default_rng(3)
    for _ in range(20):
        disparity = rng.uniform(20, 80, size=(30, 90))
        disparity[rng.random(disparity.shape) < 0.1] = np.nan
        disparity[:, ::7] += rng.uniform(0, 40, size=(30, 1))  # near edges cast shadows
        max_shift, start = int(rng.integers(1, 64)), rng.random(disparity.shape) < 0.05
        reference, kernel = start.copy(), start.copy()
        for s in range(1, max_shift + 1):
            reference[:, :-s] |= disparity[:, s:] - disparity[:, :-s] > s
        _stereo_shadow(disparity, max_shift, kernel)
        np.testing.assert_array_equal(kernel, reference)
        assert reference.sum() > start.sum()  # it did mark shadows
