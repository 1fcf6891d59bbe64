"""RF during the search, on a real simulated world: the scan localizes the tags; a tagged
item lifted away loses its kernel, a tag left in place keeps it, a rarely heard tag's
silence says little and a silent tag that answers again returns, a tag the grasp may have
moved stays in the map widened and is localized again."""

import dataclasses

import numpy as np
import pytest

from fusebot.geometry import pose_look_down
from fusebot.perception import update_surface
from fusebot.rf import LocalizerConfig, Overburden, Quality, SearchVolume, localize_tags, streaming
from fusebot.rf.localize import TagFit
from fusebot.search import map_scan, rf_tracking, run_scan
from fusebot.search.belief import SearchBelief
from fusebot.search.rf_tracking import TagTracker
from fusebot.search.scan import grid_volume, scan_overburden
from fusebot.sim.rf_channel import tag_pose_m


@pytest.fixture(scope="module")
def _scanned_world():
    """A world with tagged items, built once, and one robot's scan of it mapped."""
    from fusebot.sim.generate import generate_world
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=12,
                        tagged_distractors=4, target="toy_block", seed=4)
    built = generate_world(scenario)
    with SimRobot(scenario, built=built) as robot:
        scan = run_scan(robot)
        mapping = map_scan(scan, robot.workspace, robot.tag_database(),
                           robot.target_description())
    yield scenario, built, mapping, scan
    built.camera.close()


@pytest.fixture
def scanned(_scanned_world):
    """A robot of its own in that world (a fork: what a test moves, lifts or reads is its
    own), the scan's mapping, the tags' item indices, and the scan."""
    from fusebot.sim.robot import SimRobot

    scenario, built, mapping, scan = _scanned_world
    with SimRobot(scenario, built=built) as robot:
        world = robot.generated.world
        index = {o.tag.epc: i for i, o in enumerate(world.objects) if o.tag is not None}
        yield robot, mapping, index, scan


def test_the_search_scan_with_the_default_fcc_reader_localizes_the_tags(scanned):
    """The search's own scan on a small pile, through the robot: the reader hops on the
    motion's clock and the arm reports the antenna about 1 mm off its true path. The
    default scan reads RF along the camera's square alone, no RF-only loop: the RF bench
    measured it at 1.6 cm median and 4.3 cm p90 over 150 tags (the loop: 0.9 and 2.5;
    docs/rf.md), so the bounds are those, not the loop's 1.5 cm."""
    robot, _, _, scan = scanned
    assert robot.channel.reader.name == "fcc"
    world = robot.generated.world
    loc = localize_tags(scan.reads, SearchVolume.above(robot.workspace),
                        overburden=scan_overburden(scan, robot.workspace))
    errors = [np.linalg.norm(loc.estimates[world.objects[i].tag.epc].position_m
                             - tag_pose_m(world, i)[0])
              for i in robot.channel.tagged_objects()
              if world.objects[i].tag.epc in loc.estimates]
    assert len(errors) >= 3 and np.median(errors) < 0.025 and max(errors) < 0.05
    dwell = np.floor(scan.reads.timestamp_s / 0.4)  # the 0.4 s dwell each read fell in
    hops = np.unique(dwell)
    assert all(len(np.unique(scan.reads.frequency_hz[dwell == d])) == 1 for d in hops)
    # a new channel each dwell, none again before all 50 were used (the 11 s scan: 29)
    assert len(np.unique(scan.reads.frequency_hz)) == min(50, len(hops)) and len(hops) > 20


def _reads_after_a_move(robot, xy):
    """The reads along the look-again move: from just over the pile up to 0.6 m over xy."""
    robot.move_camera(pose_look_down(np.array([*xy, 0.2])))
    robot.read_rfid()
    robot.move_camera(pose_look_down(np.array([*xy, 0.6])))
    return robot.read_rfid()


def test_a_lifted_tag_loses_its_kernel_and_the_others_keep_theirs(scanned):
    robot, mapping, index, _ = scanned
    located = {e: est for e, est in mapping.localization.estimates.items()
               if est.position_m is not None}
    assert len(located) >= 3
    taken, kept = sorted(located)[:2]
    tracker = TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid))
    world = robot.generated.world
    world.move_to_bin(index[taken])  # the gripper lifted it away
    reads = _reads_after_a_move(robot, located[taken].position_m[:2])
    box = located[taken].position_m - 0.05, located[taken].position_m + 0.05
    assert tracker.after_grasp(reads, *box, held=True, overburden=Overburden(mapping.surface))
    assert taken not in tracker.localization.estimates and tracker.dropped[taken] == "silent"
    assert kept in tracker.localization.estimates  # still answering, elsewhere: unchanged
    np.testing.assert_array_equal(tracker.localization.estimates[kept].position_m,
                                  located[kept].position_m)


def test_a_tag_where_the_grasp_changed_the_scene_is_localized_again(scanned):
    robot, mapping, index, _ = scanned
    located = {e: est for e, est in mapping.localization.estimates.items()
               if est.quality == Quality.OK and not robot.generated.world.removed[index[e]]}
    epc, est = sorted(located.items())[-1]
    tracker = TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid))
    surface = Overburden(mapping.surface)
    reads = _reads_after_a_move(robot, est.position_m[:2])
    box = est.position_m - 0.05, est.position_m + 0.05
    tracker.after_grasp(reads, *box, held=True, overburden=surface)
    kept = tracker.localization.estimates[epc]  # may have moved: still in the map, widened
    np.testing.assert_array_equal(kept.position_m, est.position_m)
    assert kept.quality is Quality.AMBIGUOUS and epc in tracker.moved
    box_m2 = 0.1**2 / 12
    np.testing.assert_allclose(np.diag(kept.covariance_m2), np.diag(est.covariance_m2) + box_m2)
    for xy in ([-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]):  # the next looks
        robot.move_camera(pose_look_down(np.array([*xy, 0.6])))
        tracker.observe(robot.read_rfid(), surface)
    again = tracker.localization.estimates[epc]
    assert not np.array_equal(again.position_m, est.position_m)  # refitted from new reads
    truth, _ = tag_pose_m(robot.generated.world, index[epc])
    assert np.linalg.norm(again.position_m - truth) < 0.05


def test_a_silence_drops_a_tag_heard_every_time_sooner_than_one_heard_now_and_then(scanned):
    """Grasps far from both tags: one is heard after each of ten, the other after every
    third; after two grasps heard by neither, the first has left the map (not after one),
    the second stays; the first answers again and comes back, to be localized again."""
    robot, mapping, index, _ = scanned
    located = sorted(e for e, est in mapping.localization.estimates.items()
                     if est.position_m is not None)
    always, rarely = located[:2]
    reads = _reads_after_a_move(robot, np.zeros(2))
    assert {always, rarely} <= set(reads.epc.tolist())
    tracker = TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid))
    far = np.full(3, 10.0), np.full(3, 11.0)  # a box holding no tag

    def grasp(*silent):
        tracker.after_grasp(reads.select(~np.isin(reads.epc, silent)), *far, held=True,
                            overburden=None)
        return set(tracker.localization.estimates)

    for k in range(10):
        grasp() if k % 3 == 0 else grasp(rarely)
    assert {always, rarely} <= grasp(always, rarely)
    left = grasp(always, rarely)
    assert always not in left and tracker.dropped[always] == "silent"
    assert rarely in left  # heard in 4 of 10: two silences in a row are usual
    assert always in grasp() and always not in tracker.dropped and always in tracker.moved


@pytest.mark.parametrize("fit_as", ["failed", "ambiguous", "ambiguous and wide"])
def test_a_tag_the_reads_cannot_fix_is_refitted_only_as_its_reads_double(scanned, fit_as,
                                                                         monkeypatch):
    """Without a position its widened estimate stays in the map; an ambiguous fit tighter
    than it replaces it (both weighted down), and one wider does not (in k3/12 of seed
    514234019 a buried target's tag was refitted from a few channels 36 cm off with a
    spread of 0.9 m, and the search dug elsewhere for 15 grasps); either way it is refitted
    as its reads double, not on every look."""
    robot, mapping, index, _ = scanned
    chosen, est = next(
        (e, x)
        for e, x in sorted(mapping.localization.estimates.items())
        if x.position_m is not None and not robot.generated.world.removed[index[e]]
    )
    tracker = TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid))
    reads = _reads_after_a_move(robot, est.position_m[:2])
    mine = reads.select(reads.epc == chosen)
    assert len(mine) >= 8
    fits = []

    fit = streaming.fit_tag

    def unfixable(antenna_m, frequency_hz, phase_rad, volume, epc=None, **kwargs):
        fitted = fit(antenna_m, frequency_hz, phase_rad, volume, epc=epc, **kwargs)
        if epc != chosen:  # another tag in the grasp's box: refitted as it would be
            return fitted
        fits.append(len(antenna_m))
        if fit_as == "failed":
            return TagFit(dataclasses.replace(est, position_m=None, covariance_m2=None,
                                              quality=Quality.FAILED))
        spread_m2 = est.covariance_m2 + (np.eye(3) if fit_as == "ambiguous and wide" else 0.0)
        return dataclasses.replace(fitted, estimate=dataclasses.replace(
            est, position_m=est.position_m + 0.3, covariance_m2=spread_m2,
            quality=Quality.AMBIGUOUS))

    monkeypatch.setattr(streaming, "fit_tag", unfixable)
    box = est.position_m - 0.05, est.position_m + 0.05
    tracker.after_grasp(reads, *box, held=True, overburden=None)
    step = mine.select(np.arange(len(mine)) < 8)  # 8 reads of the tag per look
    for _ in range(60):
        tracker.observe(step, None)
    back = tracker.localization.estimates[chosen]
    assert back.quality is Quality.AMBIGUOUS and chosen in tracker.moved
    if fit_as == "ambiguous":  # the fit's
        np.testing.assert_array_equal(back.position_m, est.position_m + 0.3)
        np.testing.assert_array_equal(back.covariance_m2, est.covariance_m2)
    else:  # the widened one: where the tag was, grown by the grasp's box
        np.testing.assert_array_equal(back.position_m, est.position_m)
        np.testing.assert_allclose(back.covariance_m2, est.covariance_m2 + np.eye(3) * 0.1**2 / 12)
    assert fits[0] >= rf_tracking.MIN_RELOCALIZE_READS
    assert all(b >= streaming.FRESH_GROWTH * a for a, b in zip(fits[:-1], fits[1:], strict=True))
    assert 2 <= len(fits) <= 5  # not one fit per look


def test_tags_after_a_grasp_are_refitted_against_the_pile_as_the_view_after_it_shows(
    scanned, monkeypatch
):
    """The belief's update after a grasp: the frame over the grasp reaches the surface
    before the tracker, which is handed the pile as that frame shows it."""
    robot, _, _, scan = scanned
    belief = SearchBelief.from_scan(scan, robot.workspace, robot.tag_database(),
                                    [robot.target_description()], 0.025, LocalizerConfig(),
                                    None, uses_rf=True)
    before = belief.mapping.surface
    robot.move_camera(pose_look_down(np.array([0.05, -0.05, 0.45])))
    frame = robot.capture()
    handed = []
    monkeypatch.setattr(belief.tracker, "after_grasp",
                        lambda reads, lower, upper, held, overburden: handed.append(overburden))
    box = np.array([-0.05, -0.1, 0.0]), np.array([0.15, 0.0, 0.2])
    belief.after_grasp(frame, *box, robot.read_rfid(), held=True)
    expected = update_surface(before, frame).height_m
    assert not np.array_equal(expected, before.height_m)  # the frame changed what is known
    np.testing.assert_array_equal(handed[0].surface.height_m, expected)
    np.testing.assert_array_equal(belief.mapping.surface.height_m, expected)
