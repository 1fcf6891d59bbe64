"""Grasp outcomes come from contact physics: test what a person would expect of a gripper."""

import numpy as np
from conftest import build_handmade

from fusebot.robot import GraspCommand
from fusebot.sim.gripper import GraspResult, execute_grasp
from fusebot.sim.world import SettleTolerance

TOL = SettleTolerance()


def _top_grasp(world, index, yaw, depth_m=0.015, opening=0.085):
    """A grasp at the object's xy, ``depth_m`` below the top of its bounding box."""
    box = world.aabbs_m()[index]
    x, y = box.mean(axis=0)[:2]
    return GraspCommand((float(x), float(y), float(box[1, 2] - depth_m)), yaw, opening)


def test_lone_box_is_lifted_and_binned():
    world = build_handmade([("small_box", (0.0, 0.0))])  # 12 x 8 x 6 cm, long side along x
    out = execute_grasp(world, _top_grasp(world, 0, yaw=np.pi / 2), TOL)
    assert out.result is GraspResult.ONE
    assert out.lifted == (0,)
    assert world.removed[0]
    assert out.feedback.holding
    np.testing.assert_allclose(out.feedback.finger_width_m, 0.08, atol=0.004)


def test_grasp_in_free_air_lifts_nothing():
    world = build_handmade([("small_box", (0.0, 0.0))])
    out = execute_grasp(world, GraspCommand((0.2, 0.2, 0.03), 0.0, 0.085), TOL)
    assert out.result is GraspResult.NOTHING
    assert out.lifted == ()
    assert not out.feedback.holding
    assert out.feedback.finger_width_m < 0.003
    assert not world.removed.any()


def test_box_too_wide_for_the_stroke_is_not_lifted():
    world = build_handmade([("notebook", (0.0, 0.0))])  # 21 x 15 x 1.2 cm
    out = execute_grasp(world, _top_grasp(world, 0, yaw=0.0, depth_m=0.004), TOL)
    assert 0 not in out.lifted


def test_object_under_another_comes_out_only_after_the_top_one():
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.0, 0.0))])
    assert world.positions_m()[1, 2] > world.positions_m()[0, 2] + 0.03  # sponge on the block
    block_z = float(world.positions_m()[0, 2])
    first = execute_grasp(world, GraspCommand((0.0, 0.0, block_z), 0.0, 0.06), TOL)
    assert 0 not in first.lifted
    if 1 not in first.lifted:
        # 10 x 7 cm sponge: close across its 7 cm side.
        top = execute_grasp(world, _top_grasp(world, 1, yaw=np.pi / 2, depth_m=0.012), TOL)
        assert top.lifted == (1,)
    block = execute_grasp(world, _top_grasp(world, 0, yaw=0.0), TOL)
    assert block.lifted == (0,)
