"""The drivers against the real SDKs: sllurp's LLRP client talking to a reader emulator
whose every message goes through pyllrp's codec, over TCP on loopback."""

from __future__ import annotations

import contextlib
import logging
import time

import numpy as np
import pytest
from conftest import skip_without

skip_without("sllurp", "pyllrp", module=True)

from fusebot.drivers.llrp import LLRPReader, ReaderSettings  # noqa: E402
from fusebot.drivers.llrp_emulator import LLRPEmulator, TagReport, reports_of  # noqa: E402
from fusebot.robot import RFIDReads  # noqa: E402

EPCS = ("E200" + "A1" * 10, "E200" + "B2" * 10)


def _reports(n: int, start_us: int = 1_000_000) -> list[TagReport]:
    """``n`` reads of two tags, 10 ms apart, over the FCC channels."""
    return [TagReport(EPCS[i % 2], 1, 1 + i % 50, (37 * i) % 4096, -5000 - i, start_us + 10_000 * i)
            for i in range(n)]


def _wait_for(reader: LLRPReader, n: int, timeout_s: float = 10.0) -> RFIDReads:
    """The reads until ``n`` have arrived (or the time is up)."""
    batches, end = [], time.monotonic() + timeout_s
    while sum(map(len, batches)) < n and time.monotonic() < end:
        reader.wait_quiet(0.05, 1.0)
        batches.append(reader.reads())
    return RFIDReads.concatenate(batches)


@pytest.fixture
def rig():
    with LLRPEmulator() as emulator:
        host, port = emulator.address
        with LLRPReader(ReaderSettings(host, port, timeout_s=5.0)) as reader:
            yield emulator, reader


def test_the_reader_turns_each_report_into_a_read_in_si_units(rig):
    """What the emulator reports (pyllrp-encoded) arrives through sllurp as reads in SI
    units: EPC, port, the hop table's frequency, phase over 2 pi, dBm, seconds."""
    emulator, reader = rig
    emulator.emit(_reports(40))
    reads = _wait_for(reader, 40)
    assert len(reads) == 40 and reader.counts.malformed == 0
    assert set(reads.epc) == set(EPCS)
    i = np.arange(40)
    np.testing.assert_allclose(reads.frequency_hz, 902.75e6 + 0.5e6 * (i % 50))
    np.testing.assert_allclose(reads.phase_rad, (37 * i % 4096) * 2 * np.pi / 4096)
    np.testing.assert_allclose(reads.rssi_dbm, (-5000 - i) / 100)
    np.testing.assert_allclose(reads.timestamp_s, 1.0 + 0.01 * i)
    assert np.all(reads.antenna_port == 0) and np.all(np.isnan(reads.antenna_m))


def test_a_dropped_connection_is_reconnected_and_no_read_is_lost(rig):
    """The reader's connection is cut mid-stream; what it reports while cut is held and
    arrives once the client has reconnected and started the inventory again."""
    emulator, reader = rig
    reports = _reports(60)
    emulator.emit(reports[:20])
    before = _wait_for(reader, 20)
    emulator.drop_connection()
    emulator.emit(reports[20:])
    after = _wait_for(reader, 40)
    assert emulator.connections == 2 and reader.counts.connections == 2
    got = RFIDReads.concatenate([before, after])
    np.testing.assert_allclose(np.sort(got.timestamp_s), 1.0 + 0.01 * np.arange(60))


def test_a_malformed_report_is_one_line_and_the_others_are_kept(rig, caplog):
    """Reports the reader cannot mean (a channel outside the hop table, no phase): each
    kind is logged in one line naming the field, counted, and the reads around them kept."""
    from pyllrp import pyllrp as llrp

    emulator, reader = rig
    good = _reports(10)
    bad_channel = [TagReport(EPCS[0], 1, 77, 0, -5000, 2_000_000 + k) for k in range(3)]
    no_phase = llrp.RO_ACCESS_REPORT_Message(Parameters=[llrp.TagReportData_Parameter(Parameters=[
        llrp.EPC_96_Parameter(EPC=int(EPCS[1], 16)), llrp.AntennaID_Parameter(AntennaID=1),
        llrp.ChannelIndex_Parameter(ChannelIndex=3),
        llrp.FirstSeenTimestampUTC_Parameter(Microseconds=3_000_000)])])
    with caplog.at_level(logging.WARNING, logger="fusebot.drivers.llrp"):
        emulator.emit(good[:5] + bad_channel)
        emulator.send_raw(llrp.PackMessage(no_phase).tobytes())
        emulator.emit(good[5:])
        reads = _wait_for(reader, 10)
        time.sleep(0.2)
    assert len(reads) == 10 and reader.counts.malformed == 4
    lines = [r.getMessage() for r in caplog.records if r.name == "fusebot.drivers.llrp"]
    assert len(lines) == 2, lines
    assert "ChannelIndex" in lines[0] and "ImpinjRFPhaseAngle" in lines[1], lines


def test_reports_of_the_world_round_trip_to_its_reads():
    """The world's reads, through the reader's units and back: equal to the reader's
    steps (phase 2 pi / 4096, RSSI 0.01 dB, time 1 us); a frequency off the table refused."""
    n = 50
    rng = np.random.default_rng(0)
    reads = RFIDReads(np.array([EPCS[0]] * n), np.zeros((n, 3)), 902.75e6 + 0.5e6 * np.arange(n),
                      rng.uniform(0, 2 * np.pi, n), rng.uniform(-70, -30, n),
                      np.sort(rng.uniform(0, 10, n)))
    reports = reports_of(reads)
    phase = np.array([r.phase for r in reports]) * 2 * np.pi / 4096
    assert np.max(np.abs(np.angle(np.exp(1j * (phase - reads.phase_rad))))) <= np.pi / 4096
    assert [r.channel_index for r in reports] == list(range(1, n + 1))
    off = RFIDReads(reads.epc[:1], reads.antenna_m[:1], np.array([903.1e6]), reads.phase_rad[:1],
                    reads.rssi_dbm[:1])
    with pytest.raises(ValueError, match="frequency_hz"):
        reports_of(off)


def test_an_episode_over_the_drivers_begins_as_the_episode_in_process(tmp_path):
    """The world's arm; its camera's renders through the RealSense SDK (a software device,
    recorded); its RF channel reported by the emulated reader over TCP to the LLRP driver.
    The first grasps are the episode's that calls the world directly, to 0.1 mm, and both
    retrieve the target; later grasps may part. The sensors round (depth to 1 mm, phase to
    4096 steps) and the reads' antenna positions come from the arm's timed poses, so the
    grasp scores differ a little (seed 5: 0.1266 against 0.1262 at the second grasp) and a
    choice can go the other way (its third grasp took the tissue pack directly,
    the beanie over the drivers: 6 actions against 4; seed 3 matched to the end)."""
    skip_without("pyrealsense2")
    from fusebot.bench.episode import run_sim_episode
    from fusebot.bench.loopback import loopback_robot
    from fusebot.sim.generate import generate_world
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=3, target="toy_block",
                        target_visibility="occluded", seed=5)
    built = generate_world(scenario)
    direct = run_sim_episode(scenario, "fusebot", built=built)
    rigs = []
    with contextlib.ExitStack() as stack:
        def parts(robot):
            rigs.append(stack.enter_context(loopback_robot(robot, tmp_path / "camera.db3")))
            return rigs[-1]

        driven = run_sim_episode(scenario, "fusebot", built=built, wrap_robot=parts)
    assert direct.success and driven.success
    first = 2  # the grasps before the two parted at seed 5
    same, was = driven.actions[:first], direct.actions[:first]
    assert [(a.kind, a.lifted) for a in same] == [(a.kind, a.lifted) for a in was]
    np.testing.assert_allclose([a.position_m for a in same], [a.position_m for a in was],
                               atol=1e-4)
    reader = rigs[0].reader
    assert reader.counts.reads > 1000 and reader.counts.malformed == 0
    assert rigs[0].dropped_reads == 0
    assert (tmp_path / "camera.db3").stat().st_size > 100_000


def test_world_frames_through_the_sdk_and_its_recording_come_back_in_meters(tmp_path):
    """A world render streamed through the SDK's software device, recorded to a .db3 and
    played back: the colour exactly, the depth to its 1 mm unit, no return (NaN) kept,
    the intrinsics unchanged."""
    skip_without("pyrealsense2")
    from fusebot.drivers.realsense import RealSenseCamera, SoftwareRealSense
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10, seed=2)
    with SimRobot(scenario) as robot:
        frames = [robot.capture() for _ in range(3)]
    frames[0].depth_m[:10, :10] = np.nan
    device = SoftwareRealSense(frames[0].intrinsics)
    live = []
    with RealSenseCamera(software=device, record_to=tmp_path / "scan.db3", timeout_s=0.5) as cam:
        assert cam.intrinsics == frames[0].intrinsics
        for frame in frames:
            taken = None
            while taken is None:
                device.push(frame.rgb, frame.depth_m)
                taken = cam.frames(0.5)
            live.append(taken)
    played = []
    with RealSenseCamera(playback=tmp_path / "scan.db3", timeout_s=1.0) as cam:
        assert cam.intrinsics == frames[0].intrinsics
        while (taken := cam.frames(1.0)) is not None:
            played.append(taken)
    assert len(played) >= len(frames)
    for frame, taken, again in zip(frames, live, played[-3:], strict=True):
        for got in (taken, again):
            np.testing.assert_array_equal(got.rgb, frame.rgb)
            assert np.array_equal(np.isnan(got.depth_m), np.isnan(frame.depth_m))
            assert np.nanmax(np.abs(got.depth_m - frame.depth_m)) <= 0.0005 + 1e-6


RIG = """
[workspace]
x_m = [-0.4, 0.4]
y_m = [-0.3, 0.3]

[camera_in_tool]
position_m = [0.0, 0.0, 0.08]
quaternion_xyzw = [0.0, 0.0, 0.7071068, 0.7071068]

[antenna]
position_in_tool_m = [0.06, 0.0, 0.08]

[clocks]
reader_to_arm_s = -1.5
"""


def test_a_rig_file_gives_the_hand_eye_transform_and_bad_fields_are_named(tmp_path):
    from fusebot.drivers.rig_file import load_rig

    path = tmp_path / "rig.toml"
    path.write_text(RIG)
    workspace, cal = load_rig(path)
    assert workspace.size_m == pytest.approx((0.8, 0.6))
    np.testing.assert_allclose(cal.T_tool_cam[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(cal.T_tool_cam[:3, 3], [0, 0, 0.08])
    assert cal.clock_offset_s == -1.5 and cal.quiet_s == 0.1
    for old, new, field in [("0.7071068, 0.7071068]", "0.5, 0.5]", "quaternion_xyzw"),
                            ("x_m = [-0.4, 0.4]", "x_m = [0.4, -0.4]", "workspace.x_m"),
                            ("reader_to_arm_s = -1.5", "reader_to_arm_s = nan", "reader_to_arm"),
                            ("[antenna]", "[antena]", "antenna")]:
        path.write_text(RIG.replace(old, new))
        with pytest.raises(ValueError, match=field) as err:
            load_rig(path)
        assert "\n" not in str(err.value)


def test_record_and_rerun_work_on_the_robot_of_drivers(tmp_path):
    """``--rig loopback``: the bag recorder and the Rerun recorder wrap the robot made of
    drivers as they wrap the simulated one; the bag's scan replays into a map."""
    skip_without("pyrealsense2", "rosbags", "rerun")
    from conftest import write_small_scenario

    from fusebot.cli import main

    scenario = write_small_scenario(tmp_path / "small.toml")
    bag = tmp_path / "episode"
    assert main(["record", "--scenario", str(scenario), "--rig", "loopback",
                 "--out", str(bag)]) == 0
    assert main(["map", "--bag", str(bag), "--out", str(tmp_path / "map")]) == 0
    assert (tmp_path / "map" / "rf_visual_map.png").stat().st_size > 10_000
    rrd = tmp_path / "episode.rrd"
    assert main(["demo", "--scenario", str(scenario), "--rig", "loopback", "--rrd", str(rrd),
                 "--out", str(tmp_path / "demo")]) == 0
    assert rrd.stat().st_size > 100_000 and (tmp_path / "demo" / "step_01.png").exists()


def test_the_real_rig_example_searches_the_robot_of_drivers(tmp_path):
    """``examples/real_rig.py``'s search and items file, on the world behind the drivers
    (what it would get from a real rig): the target is taken."""
    import runpy
    from pathlib import Path

    from fusebot.bench.loopback import loopback_robot
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario
    from fusebot.task import read_tag_database

    example = runpy.run_path(str(Path(__file__).parents[1] / "examples" / "real_rig.py"))
    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=3, target="toy_block",
                        target_visibility="visible", seed=1)
    with SimRobot(scenario) as world:
        items = tmp_path / "items.toml"
        items.write_text("".join(f'[[item]]\nepc = "{i.epc}"\nname = "{i.name}"\n'
                                 f"dims_m = {list(i.dims_m)}\n"
                                 for i in world.tag_database()))
        database = read_tag_database(items)
        assert {i.epc for i in database} == {i.epc for i in world.tag_database()}
        with loopback_robot(world) as robot:
            result = example["search"](robot, world.target_description(), database)
        assert result.believed_success and world.generated.world.removed[0]


def test_a_reader_that_is_not_there_or_bad_settings_are_one_clear_error():
    import socket

    from fusebot.robot import RobotError

    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(RobotError, match=f"reader 127.0.0.1:{port}: cannot connect"):
        LLRPReader(ReaderSettings("127.0.0.1", port, timeout_s=1.0)).start()
    for field, bad in (("antennas", {"antennas": (0,)}), ("tx_power_dbm", {"tx_power_dbm": np.nan}),
                       ("timeout_s", {"timeout_s": -1.0})):
        with pytest.raises(ValueError, match=field):
            ReaderSettings("127.0.0.1", **bad)


def test_live_reads_are_kept_as_a_reader_log_that_reads_back_the_same(rig, tmp_path):
    """What the live reader streamed, written as a reader log (what ``fusebot rf localize``
    takes) in the reader's own units, reads back as the same reads."""
    from fusebot.adapters import READER_UNITS, read_reader_log, write_reader_log

    emulator, reader = rig
    emulator.emit(_reports(30))
    live = _wait_for(reader, 30)
    write_reader_log(live, tmp_path / "reads.csv", READER_UNITS["impinj"])
    back = read_reader_log(tmp_path / "reads.csv", READER_UNITS["impinj"])
    assert list(back.epc) == list(live.epc)
    for field in ("frequency_hz", "phase_rad", "rssi_dbm", "timestamp_s", "antenna_port"):
        np.testing.assert_allclose(getattr(back, field), getattr(live, field), err_msg=field)


def test_an_interrupt_does_not_wait_for_the_readers_goodbye(caplog):
    """Ctrl-C in a loopback demo once took 11 s: an interrupt cut a report short on the
    wire (it lands inside ``emulator.emit``'s send, the main thread's), the reader's
    polite stop then never heard its answer and waited its whole timeout. Stopping because
    of an exception, the reader closes at once, and sllurp logs no traceback for it."""
    with caplog.at_level(logging.WARNING), LLRPEmulator() as emulator:
        host, port = emulator.address
        reader = LLRPReader(ReaderSettings(host, port, timeout_s=4.0))
        with pytest.raises(KeyboardInterrupt), reader:
            emulator.send_raw(b"\x04\x3d\x00\x00\x01\x00")  # a report's header, cut short
            t0 = time.monotonic()
            raise KeyboardInterrupt
    assert time.monotonic() - t0 < 1.0
    assert not reader.inventorying
    assert [r.getMessage() for r in caplog.records if r.name.startswith("sllurp")] == []
