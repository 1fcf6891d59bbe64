"""Soft items: articulated gloves, socks, beanies and stuffed animals drape, are grasped by
the physical gripper and go to the bin; rigid stays the default."""

import numpy as np
import pytest
from conftest import build_handmade

from fusebot.geometry import pose_look_down
from fusebot.robot import GraspCommand
from fusebot.sim.catalog import CATALOG, SOFT_CATALOG, item_kind
from fusebot.sim.gripper import GraspResult, execute_grasp
from fusebot.sim.layout import plan_layout
from fusebot.sim.scenario import Scenario, load_scenario
from fusebot.sim.truth import column_stack
from fusebot.sim.world import BIN_ORIGIN_M, SettleTolerance

TOL = SettleTolerance()
BEANIE_ON_BLOCK = [("toy_block", (0.0, 0.0)), ("beanie", (0.0, 0.0))]


def test_the_soft_models_are_the_catalogs_soft_items_and_soft_is_the_default():
    assert set(SOFT_CATALOG) == {"glove", "sock", "beanie", "stuffed_animal"}
    assert all(k.soft for k in SOFT_CATALOG.values())
    assert not any(k.soft for k in CATALOG.values())
    assert item_kind("beanie") is CATALOG["beanie"]
    assert item_kind("toy_block", soft=True) is CATALOG["toy_block"]
    assert Scenario().soft_items is True


def test_soft_and_rigid_scenarios_draw_the_same_items():
    scenario = load_scenario("paper-3piles-25", seed=4)
    rigid = plan_layout(scenario, np.random.default_rng(0))
    soft = plan_layout(scenario.model_copy(update={"soft_items": True}),
                       np.random.default_rng(0))
    assert [o.kind.name for o in rigid.objects] == [o.kind.name for o in soft.objects]
    assert [o.tag for o in rigid.objects] == [o.tag for o in soft.objects]
    assert any(o.kind.soft for o in soft.objects)


@pytest.mark.parametrize("soft", [False, True])
def test_a_beanie_drapes_over_a_block_only_when_soft(soft, perfect_camera):
    world = build_handmade(BEANIE_ON_BLOCK, soft=soft)
    block_top = world.aabbs_m()[0, 1, 2]
    beanie_low = world.aabbs_m()[1, 0, 2]
    assert world.positions_m()[1, 2] > block_top  # its crown lies on the block
    # A soft beanie's flaps hang down the block's sides to the table; a rigid one tilts.
    assert (beanie_low < block_top - 0.03) == soft
    # Every segment is the beanie's to the rays that probe the pile and to the camera:
    # nothing above the table is seen as table.
    assert column_stack(world, 0.0, 0.0)[:2] == [1, 0]
    camera = perfect_camera(world)
    above = pose_look_down(np.array([0.0, 0.0, 0.6]))
    seen_as_table = (camera.segmentation(above) == -1) & (camera.true_depth(above) < 0.595)
    assert seen_as_table.sum() == 0


def test_a_settled_soft_pile_is_at_rest_and_the_same_twice():
    items = [("toy_block", (0.0, 0.0)), ("glove", (0.02, 0.0)), ("sock", (-0.03, 0.02)),
             ("stuffed_animal", (0.0, -0.05)), ("beanie", (0.01, 0.01))]
    a, b = build_handmade(items, soft=True), build_handmade(items, soft=True)
    lin, ang = a.object_speeds()
    assert np.all(lin < TOL.linear_m_s) and np.all(ang < TOL.angular_rad_s)
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)


def test_a_soft_beanie_is_grasped_by_its_crown_and_goes_to_the_bin(perfect_camera):
    world = build_handmade(BEANIE_ON_BLOCK, soft=True)
    x, y, z = world.positions_m()[1]
    camera = perfect_camera(world)
    above = pose_look_down(np.array([0.0, 0.0, 0.6]))
    assert not (camera.segmentation(above) == 0).any()  # the block is hidden under it
    out = execute_grasp(world, GraspCommand((float(x), float(y), float(z) - 0.01), 0.0,
                                            0.085), TOL)
    assert out.result is GraspResult.ONE and out.lifted == (1,)
    assert np.linalg.norm(world.positions_m()[1] - BIN_ORIGIN_M) < 0.01
    assert (camera.segmentation(above) == 0).any()  # and shows once the beanie is gone


def test_the_soft_items_suite_pairs_table1s_worlds_rigid_and_soft():
    from fusebot.bench.suites import get_suite

    suite, table1 = get_suite("soft-items"), get_suite("table1")
    rigid, soft = suite.scenario("rigid", 2, seed=9), suite.scenario("soft", 2, seed=9)
    assert (rigid.soft_items, soft.soft_items) == (False, True)
    same = {"seed", "piles", "distractors", "tagged_distractors", "target"}
    for scenario in (rigid, soft):
        assert scenario.model_dump(include=same) == table1.scenario("untagged", 2, 9).model_dump(
            include=same)
