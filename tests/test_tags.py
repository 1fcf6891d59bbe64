"""Tags never change the world: chosen on the settled piles from a stream of their own,
nested across counts, placed by the settled geometry."""

import numpy as np
import pytest

from fusebot.bench.runner import Job, by_world
from fusebot.bench.suites import SUITES, TAG_BINS
from fusebot.sim.generate import generate_world
from fusebot.sim.scenario import Scenario, ScenarioError, TagPlacement
from fusebot.sim.tags import surface_gap_m, touching, world_key

BASE = Scenario(workspace_size_m=(0.8, 0.6), piles=2, distractors=14, tagged_distractors=0,
                target="toy_block", seed=12)


def _with(**changes) -> Scenario:
    return BASE.model_copy(update=changes)


@pytest.fixture(scope="module")
def built():
    """The same seed built with no tag and with 9 (each from scratch)."""
    plain, tagged = generate_world(BASE), generate_world(_with(tagged_distractors=9))
    yield plain, tagged
    plain.camera.close()
    tagged.camera.close()


def _tagged(world) -> list[int]:
    return [o.index for o in world.objects if o.tag is not None]


def test_the_same_seed_settles_bit_for_bit_the_same_with_0_and_9_tags(built):
    plain, tagged = built
    assert _tagged(plain.world) == [] and len(_tagged(tagged.world)) == 9
    assert plain.attempt == tagged.attempt
    np.testing.assert_array_equal(plain.world.data.qpos, tagged.world.data.qpos)
    np.testing.assert_array_equal(plain.world.data.qvel, tagged.world.data.qvel)
    assert [o.kind.name for o in plain.world.objects] == [o.kind.name for o in tagged.world.objects]


def test_a_retagged_fork_is_the_world_built_with_those_tags(built):
    plain, tagged = built
    fork = plain.retagged(_with(tagged_distractors=9))
    fewer = tagged.retagged(_with(tagged_distractors=2, tag_placement=TagPlacement.OPPOSITE))
    try:
        assert [o.tag for o in fork.world.objects] == [o.tag for o in tagged.world.objects]
        assert _tagged(plain.world) == []  # the original keeps its own (none)
        # From 9 tags to 2: the 9 come off, as if the world were built with the 2.
        again = plain.retagged(_with(tagged_distractors=2, tag_placement=TagPlacement.OPPOSITE))
        assert [o.tag for o in fewer.world.objects] == [o.tag for o in again.world.objects]
        assert len(_tagged(fewer.world)) == 2
        again.camera.close()
    finally:
        fork.camera.close()
        fewer.camera.close()


def test_tagged_sets_are_nested_across_counts_with_the_same_epcs(built):
    plain, _ = built
    sets = []
    for n in (1, 2, 5, 9):
        fork = plain.retagged(_with(tagged_distractors=n))
        sets.append({o.index: o.tag.epc for o in fork.world.objects if o.tag is not None})
        fork.camera.close()
    for smaller, larger in zip(sets, sets[1:], strict=False):
        assert smaller.items() <= larger.items()
    assert [len(s) for s in sets] == [1, 2, 5, 9]


def test_placements_follow_the_settled_geometry(built):
    plain, _ = built
    world = plain.world
    target_pile = world.objects[0].pile
    gaps = {i: surface_gap_m(world, 0, i) for i in range(1, len(world.objects))
            if world.objects[i].pile == target_pile}
    near = plain.retagged(_with(tagged_distractors=2, tag_placement=TagPlacement.TOUCHING))
    other = plain.retagged(_with(tagged_distractors=3, tag_placement=TagPlacement.OTHER_PILES))
    far = plain.retagged(_with(tagged_distractors=2, tag_placement=TagPlacement.OPPOSITE))
    try:
        first = _tagged(near.world)
        assert sorted(gaps[i] for i in first) == sorted(gaps.values())[:2]  # the nearest two
        assert touching(world, min(first, key=gaps.get))  # something touches a buried target
        assert all(world.objects[i].pile != target_pile for i in _tagged(other.world))
        pos = world.positions_m()[:, :2]
        center = pos[[0, *gaps]].mean(axis=0)
        toward = pos[0] - center
        assert all((pos[i] - center) @ toward < 0 for i in _tagged(far.world))  # across
        assert all(world.objects[i].pile == target_pile for i in _tagged(far.world))
    finally:
        for fork in (near, other, far):
            fork.camera.close()
    with pytest.raises(ScenarioError, match="tagged_distractors"):
        plain.retagged(_with(tagged_distractors=10, tag_placement=TagPlacement.OTHER_PILES))


def test_paired_suites_draw_one_world_per_index_and_nested_tag_counts():
    suite = SUITES["num-tags"]
    for index in range(6):
        scenarios = [suite.scenario(group, index, 5) for group in suite.groups]
        assert len({world_key(s) for s in scenarios}) == 1
        counts = [s.tagged_distractors for s in scenarios]
        assert counts == sorted(counts)
        assert all(TAG_BINS[g][0] <= n <= TAG_BINS[g][1]
                   for g, n in zip(suite.groups, counts, strict=True))
    distance = SUITES["tag-distance"]
    scenarios = [distance.scenario(group, 3, 5) for group in distance.groups]
    assert len({world_key(s) for s in scenarios}) == 1
    assert len({s.tagged_distractors for s in scenarios}) == 1
    assert [s.tag_placement.value for s in scenarios] == list(distance.groups)
    table1 = SUITES["table1"]
    assert table1.scenario("untagged", 0, 5) != table1.scenario("untagged", 1, 5)


def test_the_runner_builds_each_world_once_for_its_groups():
    suite = SUITES["num-tags"]
    jobs = [Job(suite.name, 5, group, k, suite.scenario(group, k, 5), ("fusebot",))
            for group in suite.groups for k in range(3)]
    worlds = by_world(jobs)
    assert [len(w) for w in worlds] == [4, 4, 4]
    assert [[j.group for j in w] for w in worlds] == [list(suite.groups)] * 3
