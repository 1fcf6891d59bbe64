"""The honest world: every pile is built alike, and nothing in how it is built tells the
target apart from the other items it could be (docs/world.md, "Where the target lies")."""

import numpy as np
import pytest
from scipy import stats

from fusebot.bench.leak_reading import world_leaks
from fusebot.bench.leaks import NEAR_M, WorldLeaks, leak_tests
from fusebot.sim import layout
from fusebot.sim.catalog import HIDEABLE_KINDS, TARGET_COLORS
from fusebot.sim.generate import generate_world
from fusebot.sim.scenario import Scenario
from fusebot.sim.truth import OCCLUDED_MAX_FRACTION

THREE_PILES = Scenario(piles=3, distractors=24, tagged_distractors=0, target="toy_block")


def test_every_pile_hides_items_by_its_size_alone():
    assert layout.hidden_counts([8, 8, 9]) == [1, 1, 1]
    assert layout.hidden_counts([41]) == [5]
    assert layout.hidden_counts([4, 4]) == [1, 1]  # at least one, however small
    assert layout.hidden_counts([12, 11, 11], at_least=5) == [3, 1, 1]  # an order's targets
    assert THREE_PILES.pile_sizes() == [9, 8, 8]  # dealt in turn, whatever a pile holds
    for seed in range(20):
        plan = layout.plan_layout(THREE_PILES, np.random.default_rng(seed))
        for pile in range(3):
            members = [o for o in plan.objects if o.pile == pile]
            hidden = [o for o in members if o.hidden]
            assert len(hidden) == layout.hidden_counts([len(members)])[0]
            assert all(o.kind.name in HIDEABLE_KINDS or o.is_target for o in hidden)
            # Every hidden item is covered by items of its own pile, aimed at it.
            for h in hidden:
                assert any(o.cover_of == h.index for o in members)
        assert plan.objects[0].hidden and plan.objects[0].is_target


def test_the_target_is_any_hidden_item_with_equal_chance():
    piles = np.array([layout.plan_layout(THREE_PILES, np.random.default_rng(s)).objects[0].pile
                      for s in range(300)])
    counts = np.bincount(piles, minlength=3)
    assert stats.chisquare(counts).pvalue > 0.001, counts


def test_nothing_but_its_color_and_place_in_the_list_tells_the_target_apart(monkeypatch):
    """With every hidden item of the target's kind, two plans of one seed that draw
    different targets are the same world: the same items dropped at the same places, in
    the same order, with the same poses; only which of them is red and first differs."""
    monkeypatch.setattr(layout, "HIDEABLE_KINDS", ("toy_block",))

    def world(choice: int):
        draw = layout._target_slots
        monkeypatch.setattr(layout, "_target_slots",
                            lambda order, hidden, rng: [np.flatnonzero(hidden)[choice]])
        plan = layout.plan_layout(THREE_PILES, np.random.default_rng(7))
        monkeypatch.setattr(layout, "_target_slots", draw)
        return plan

    a, b = world(0), world(2)
    assert a.objects[0].pile != b.objects[0].pile
    np.testing.assert_array_equal(a.centers_m, b.centers_m)

    def items(plan):  # every item as it is dropped, in drop order, with what it covers
        by_rank = sorted(plan.objects, key=lambda o: o.drop_rank)
        where = {o.index: o.drop_xy_m for o in plan.objects}
        return [(o.kind.name, o.pile, o.drop_xy_m, o.drop_rank, o.drop_quat, o.hidden,
                 where.get(o.cover_of)) for o in by_rank]

    assert items(a) == items(b)
    assert a.objects[0].rgba == b.objects[0].rgba == TARGET_COLORS[0][1]  # red, and first


def test_a_built_world_hides_an_item_in_every_pile_and_the_target_among_them():
    built = generate_world(Scenario(piles=3, distractors=15, tagged_distractors=0,
                                    target="toy_block", seed=2))
    try:
        world = built.world
        hidden = built.hidden_fractions
        assert {world.objects[i].pile for i in hidden} == {0, 1, 2}
        assert 0 in hidden and hidden[0] == built.target_visible_fraction
        assert hidden[0] <= OCCLUDED_MAX_FRACTION
        leaks = world_leaks(built)
        assert 0 in leaks.candidates and sorted(leaks.pile_rank) == [0, 1, 2]
    finally:
        built.camera.close()


def _row(target_pile: int, piles: int = 3) -> WorldLeaks:
    """A world with one candidate per pile, 1 m apart, the largest pile 0 and the deepest
    column over pile 0's candidate."""
    xy = [[float(p), 0.0] for p in range(piles)]
    return WorldLeaks(piles, target_pile, list(range(piles)), list(range(piles)), xy,
                      xy[target_pile], xy[0], list(range(piles)))


def test_the_leak_checks_pass_an_honest_generator_and_catch_one_that_gives_the_target_away():
    honest = [_row(k % 3) for k in range(30)]
    t = leak_tests(honest)
    assert t["pile"]["p"] > 0.5 and t["candidates_mean"] == 3
    assert t["deepest"]["predicted"] == pytest.approx(1 / 3) and t["deepest"]["p"] > 0.01
    leaky = [_row(0) for _ in range(30)]  # the target always under the biggest, deepest pile
    t = leak_tests(leaky)
    assert t["pile"]["p"] < 1e-6
    assert t["deepest"]["observed"] == 1.0 and t["deepest"]["p"] < 1e-6
    assert t["largest"]["p"] < 1e-6


@pytest.mark.parametrize("seed", [11])
def test_on_built_worlds_neither_leak_policy_beats_the_rule(seed):
    """The small version of the leak benchmark (benchmarks/bench_generation.py --leaks)."""
    rows = []
    for k in range(4):
        built = generate_world(Scenario(piles=3, distractors=12, tagged_distractors=0,
                                        target="eraser", seed=seed + k))
        try:
            rows.append(world_leaks(built))
        finally:
            built.camera.close()
    t = leak_tests(rows)
    assert t["pile"]["p"] > 0.01
    assert t["deepest"]["p"] > 0.01 and t["largest"]["p"] > 0.01
    assert NEAR_M == 0.15


def test_the_report_reads_each_world_once_and_shows_the_checks():
    from fusebot.bench.report_leaks import leaks_section, world_readings

    def record(group: str, index: int, target_pile: int) -> dict:
        reading = _row(target_pile).to_json()
        return {"suite": "num-tags", "seed": 1, "index": index, "group": group,
                "generation": {"attempts": 1, "leaks": reading}}

    records = [record(g, k, k % 3) for g in ("0", "6-9") for k in range(6)]  # paired groups
    records.append({"suite": "num-tags", "seed": 1, "index": 9, "group": "0",
                    "generation": {"attempts": 1, "leaks": {"piles": "three"}}})  # foreign
    assert len(world_readings(records)["num-tags"]) == 6
    lines = leaks_section(records)
    assert lines[0] == "## Does the world give its target away?"
    assert any(line.startswith("| `num-tags` | 6 | 3.00 |") for line in lines)
    assert leaks_section([{"suite": "x", "seed": 0, "index": 0}]) == []
    odd = _row(0).to_json() | {"pile_rank": "largest"}
    lines = leaks_section([{"suite": "x", "seed": 0, "index": 0, "generation": {"leaks": odd}}])
    assert "could not be read" in lines[-2]
