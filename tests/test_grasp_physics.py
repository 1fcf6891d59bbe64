"""Grasp outcomes come from contact physics: test what a person would expect of a gripper."""

import dataclasses

import numpy as np
import pytest
from conftest import build_handmade

from fusebot.bench.grasp_causes import EmptyCause, empty_cause
from fusebot.robot import GraspCommand, GraspFeedback
from fusebot.sim.catalog import CATALOG
from fusebot.sim.gripper import GraspOutcome, GraspResult, GraspTrace, execute_grasp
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


def test_each_grasp_is_traced_and_an_empty_one_told_by_its_cause():
    """Real grasps on a sponge lying on a block: aimed at the block's height, the fingers
    land on the sponge (on the item itself: it is too wide for the 6 cm opening); beside
    the stack they aim at the bare table; across the sponge's 7 cm side it comes up, and a
    grasp that lifts has no cause."""
    world = build_handmade([("toy_block", (0.0, 0.0)), ("sponge", (0.0, 0.0))])
    block_z = float(world.positions_m()[0, 2])
    low = GraspCommand((0.0, 0.0, block_z), 0.0, 0.06)
    out = execute_grasp(world.copy(), low, TOL)
    assert out.trace.aimed == 1 and out.trace.on_aimed == () and out.trace.stall_m > 0.03
    assert empty_cause(out, low) is EmptyCause.ON_ITEM
    bare = GraspCommand((0.2, 0.2, 0.03), 0.0, 0.085)
    assert empty_cause(execute_grasp(world.copy(), bare, TOL), bare) is EmptyCause.BARE
    top = _top_grasp(world, 1, yaw=np.pi / 2, depth_m=0.012)
    lifted = execute_grasp(world, top, TOL)
    assert lifted.lifted == (1,) and empty_cause(lifted, top) is None
    assert lifted.trace.squeezed == (1,) and 1 in lifted.trace.rose


def _trace(**changes) -> GraspOutcome:
    trace = GraspTrace(aimed=3, top_m=0.05, on_aimed=(), stall_m=0.0, landed_on=(),
                       squeezed=(), closed_gap_m=0.0, rose=())
    return GraspOutcome(GraspFeedback(0.0, False), GraspResult.NOTHING, (),
                        dataclasses.replace(trace, **changes))


@pytest.mark.parametrize(("changes", "cause"), [
    ({"aimed": -1}, EmptyCause.BARE),
    ({"rose": (3,)}, EmptyCause.SLIPPED),
    ({"rose": (3,), "let_go": (3,)}, EmptyCause.LET_GO),  # up at the top, the fingers empty
    ({"squeezed": (3,), "closed_gap_m": 0.04, "on_aimed": (5,)}, EmptyCause.PINNED),
    ({"squeezed": (3,), "closed_gap_m": 0.04}, EmptyCause.WEDGED),
    ({"squeezed": (3,)}, EmptyCause.SQUEEZED_OUT),  # closed past it: touched, not held
    ({"stall_m": 0.02, "landed_on": (4,)}, EmptyCause.NEIGHBOUR),
    ({"stall_m": 0.02, "landed_on": (3,)}, EmptyCause.ON_ITEM),
    ({"top_m": 0.033}, EmptyCause.ABOVE),
    ({}, EmptyCause.SQUEEZED_OUT),
])
def test_the_causes_are_told_apart_in_their_order(changes, cause):
    command = GraspCommand((0.0, 0.0, 0.03), 0.0, 0.085)  # tips 3 cm up; the top at 5 cm
    assert empty_cause(_trace(**changes), command) is cause


def test_no_grasp_that_reads_empty_carries_anything_to_the_bin():
    """Fingers closed on themselves hold nothing between them: an item that rose hooked on
    a finger's outside falls back, so the gripper's reading and the world agree (a searcher
    strikes a target off only when the grasp held). Before, the fifth grasp here carried
    item 3 off with the fingers closed to 2.7 mm."""
    rng = np.random.default_rng(2)
    kinds = sorted(k for k in CATALOG if CATALOG[k].dims_m.max() < 0.13)
    world = build_handmade([(str(kinds[i]), tuple(float(v) for v in rng.uniform(-0.05, 0.05, 2)))
                            for i in rng.integers(len(kinds), size=8)])
    outcomes = []
    for _ in range(10):  # at what is on top, off its middle, of widths that may miss it
        on_table = np.flatnonzero(~world.removed)
        index = int(on_table[np.argmax(world.aabbs_m()[on_table, 1, 2])])
        box = world.aabbs_m()[index]
        x, y = box.mean(axis=0)[:2] + rng.normal(scale=0.015, size=2)
        command = GraspCommand((float(x), float(y), float(box[1, 2] - 0.015)),
                               float(rng.uniform(0, np.pi)), float(rng.uniform(0.01, 0.085)))
        outcomes.append(execute_grasp(world, command, TOL))
    assert all(o.feedback.holding or not o.lifted for o in outcomes)
    assert any(o.lifted for o in outcomes)  # the grasps did take items off
    let_go = [o for o in outcomes if o.trace.let_go]
    assert let_go and all(o.result is GraspResult.DROPPED for o in let_go)
    assert all(empty_cause(o, GraspCommand((0, 0, 0), 0, 0.085)) is EmptyCause.LET_GO
               for o in let_go)
