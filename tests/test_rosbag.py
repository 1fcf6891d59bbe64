"""ROS 2 bags without ROS: a simulated scan recorded as rosbag2 (MCAP) and replayed through
the searcher's scan, localization and map gives the live run's map."""

import numpy as np
import pytest
from conftest import write_small_scenario

pytest.importorskip("rosbags")

from rosbags.rosbag2 import Reader  # noqa: E402

from fusebot.adapters.rosbag import TOPICS, BagRecordingRobot, BagRobot, BagWriter  # noqa: E402
from fusebot.search import map_scan, run_scan  # noqa: E402


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A live scan and its map, and the bag it was recorded to."""
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=3, target="toy_block", seed=2)
    path = tmp_path_factory.mktemp("bag") / "scan"
    with SimRobot(scenario) as robot, BagWriter(path) as writer:
        target, database = robot.target_description(), robot.tag_database()
        scan = run_scan(BagRecordingRobot(robot, writer, target, database))
        live = map_scan(scan, robot.workspace, database, target)
    return path, scan, live


def test_the_bag_holds_the_documented_topics_in_ros_encodings(recorded):
    path, scan, _ = recorded
    with Reader(path) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert reader.connections[0].msgtype  # typed connections
        types = {c.topic: c.msgtype for c in reader.connections}
    for topic, msgtype in TOPICS.values():
        assert types[topic] == msgtype
    frames = len(scan.frames)
    for key in ("rgb", "depth", "info", "tf"):
        assert counts[TOPICS[key][0]] == frames
    assert counts["/rfid/reads"] == 2  # the scan's discarded start and its reads
    assert counts["/fusebot/episode"] == 1


def test_replaying_the_bag_through_the_searcher_gives_the_live_map(recorded):
    path, scan, live = recorded
    robot = BagRobot(path)
    replayed_scan = run_scan(robot)
    assert len(replayed_scan.frames) == len(scan.frames)
    for a, b in zip(replayed_scan.frames, scan.frames, strict=True):
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.depth_m, b.depth_m)  # 1 mm depth: lossless in mm
        np.testing.assert_allclose(a.T_world_cam, b.T_world_cam, atol=1e-12)
    np.testing.assert_array_equal(replayed_scan.reads.phase_rad, scan.reads.phase_rad)
    replay = map_scan(replayed_scan, robot.workspace, robot.database, robot.target)
    np.testing.assert_array_equal(replay.visual.state, live.visual.state)
    np.testing.assert_allclose(replay.occupancy.probability, live.occupancy.probability,
                               atol=1e-9)
    assert replay.localization.estimates.keys() == live.localization.estimates.keys()
    for epc, est in live.localization.estimates.items():
        if est.position_m is not None:
            np.testing.assert_allclose(replay.localization.estimates[epc].position_m,
                                       est.position_m, atol=1e-9)


def test_a_folder_that_is_not_a_bag_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="bag: no rosbag2 directory"):
        BagRobot(tmp_path / "missing")
    (tmp_path / "scene.png").write_bytes(b"")  # another command's folder, say fusebot scene's
    with pytest.raises(ValueError, match=r"holds no metadata.yaml: not a rosbag2 folder"):
        BagRobot(tmp_path)  # it said: Expected metadata file '...' does not exist.


def test_record_then_map_from_the_bag_on_the_command_line(tmp_path):
    from fusebot.cli import main

    scenario = write_small_scenario(tmp_path / "small.toml")
    bag = tmp_path / "episode"
    assert main(["record", "--scenario", str(scenario), "--out", str(bag)]) == 0
    assert main(["map", "--bag", str(bag), "--out", str(tmp_path / "map")]) == 0
    assert (tmp_path / "map" / "rf_visual_map.png").stat().st_size > 10_000
    with pytest.raises(SystemExit) as stop:  # an existing bag: refused as the arguments are read
        main(["record", "--scenario", str(scenario), "--out", str(bag)])
    assert stop.value.code == 2


@pytest.mark.parametrize("keep", [0.5, 0.05])  # the share of the recording left
def test_a_bag_cut_short_is_refused_in_one_line(recorded, tmp_path, capsys, keep):
    import shutil

    from fusebot.cli import main

    bag = tmp_path / "cut"
    shutil.copytree(recorded[0], bag)
    (data,) = bag.glob("*.mcap")
    data.write_bytes(data.read_bytes()[: int(data.stat().st_size * keep)])
    with pytest.raises(ValueError, match="bag: .* cannot be read"):
        BagRobot(bag)
    assert main(["map", "--bag", str(bag), "--out", str(tmp_path / "map")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fusebot: error: bag:") and "\n" not in err
    assert not (tmp_path / "map").exists()
