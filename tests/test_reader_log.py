"""Real reader logs in: the sample log the world wrote (tests/data/make_reader_log.py),
unit conversions, and bad files refused in one line."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fusebot.adapters import READER_UNITS, load_reads, read_reader_log, write_reader_log
from fusebot.cli import READER_NAMES, READER_UNIT_NAMES, main
from fusebot.robot import RFIDReads

DATA = Path(__file__).parent / "data"
READS, POSES = DATA / "reader_log_reads.csv", DATA / "reader_log_poses.csv"


@pytest.mark.parametrize("free_space", [False, True])
def test_the_localize_command_finds_the_tags_of_the_sample_log(tmp_path, free_space):
    out = tmp_path / "estimates.json"
    args = ["rf", "localize", "--reads", str(READS), "--poses", str(POSES), "--out", str(out)]
    assert main(args + (["--free-space"] if free_space else [])) == 0
    result = json.loads(out.read_text())
    truth = json.loads((DATA / "reader_log_truth.json").read_text())
    assert result["dropped_reads"] == 0 and result["free_space"] is free_space
    found = {t["epc"]: t for t in result["tags"]}
    assert set(found) == set(truth)
    for epc, where in truth.items():  # a tag under its own item reads a little high
        error = np.linalg.norm(np.subtract(found[epc]["position_m"], where))
        assert found[epc]["quality"] in ("ok", "ambiguous") and error < 0.03
        assert error < 3 * found[epc]["std_m"][-1]
        assert found[epc]["unobservable"] == [] and found[epc]["line"] is None
    assert sum(t["quality"] == "ok" for t in result["tags"]) >= 2


def test_the_localize_table_keeps_whole_epcs_when_piped_and_the_plot_is_drawn(tmp_path,
                                                                              capsys):
    out, plot = tmp_path / "estimates.json", tmp_path / "tags.png"
    assert main(["rf", "localize", "--reads", str(READS), "--poses", str(POSES),
                 "--out", str(out), "--plot", str(plot)]) == 0
    printed = capsys.readouterr().out  # captured: not a terminal, as in a pipe
    assert all(t["epc"] in printed for t in json.loads(out.read_text())["tags"])
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_line_scans_log_gives_the_ring_around_the_line_with_honest_stds(tmp_path):
    """Along one straight line (free space, no table to break the symmetry) each tag comes
    back with the angle around the line unobservable, and its along-line position and
    distance from the line within 3 reported std of the truth's."""
    out = tmp_path / "estimates.json"
    assert main(["rf", "localize", "--reads", str(DATA / "reader_log_line_reads.csv"),
                 "--poses", str(DATA / "reader_log_line_poses.csv"), "--free-space",
                 "--out", str(out)]) == 0
    truth = json.loads((DATA / "reader_log_truth.json").read_text())
    for tag in json.loads(out.read_text())["tags"]:
        assert tag["quality"] == "ambiguous" and len(tag["unobservable"]) == 1
        assert tag["std_m"][-1] is None  # JSON has no inf: the unobservable direction's
        ring = tag["line"]
        offset = np.subtract(truth[tag["epc"]], ring["origin_m"])
        along = offset @ ring["direction"]
        radius = np.linalg.norm(offset - along * np.asarray(ring["direction"]))
        error = np.abs([along - ring["along_m"], radius - ring["radius_m"]])
        assert np.all(error < 3 * np.asarray(ring["std_m"])) and np.all(error < 0.03)


def test_the_pose_log_gives_each_read_its_antenna_position_and_the_clock_offset_shifts_it():
    reads, dropped = load_reads(READS, POSES, READER_UNITS["impinj"])
    assert dropped == 0 and np.all(np.isfinite(reads.antenna_m))
    assert np.all(reads.antenna_port == 0) and len(np.unique(reads.frequency_hz)) == 50
    assert np.all((reads.phase_rad >= 0) & (reads.phase_rad < 2 * np.pi))
    late, dropped_late = load_reads(READS, POSES, READER_UNITS["impinj"], clock_offset_s=5.0)
    assert dropped_late > 0 and len(late) == len(reads) - dropped_late


@pytest.mark.parametrize("units", sorted(READER_UNITS))
def test_a_log_written_in_a_readers_units_reads_back(tmp_path, units):
    unit = READER_UNITS[units]
    table = unit.channels_hz or (902.75e6, 915.25e6)
    rng = np.random.default_rng(0)
    n = 40
    reads = RFIDReads(np.array(["E2AA", "E2BB"] * (n // 2)), np.full((n, 3), np.nan),
                      rng.choice(table, n), rng.uniform(0, unit.phase_period_rad, n),
                      rng.uniform(-70, -40, n), np.sort(rng.uniform(0, 10, n)),
                      rng.integers(0, 2, n))
    path = tmp_path / "reads.csv"
    write_reader_log(reads, path, unit)
    back = read_reader_log(path, unit)
    np.testing.assert_array_equal(back.epc, reads.epc)
    np.testing.assert_array_equal(back.antenna_port, reads.antenna_port)
    np.testing.assert_allclose(back.frequency_hz, reads.frequency_hz, atol=1.0)
    np.testing.assert_allclose(back.timestamp_s, reads.timestamp_s, atol=1e-6)
    step = np.angle(np.exp(1j * (back.phase_rad - reads.phase_rad)))
    assert np.abs(step).max() < 1e-5 and np.abs(back.rssi_dbm - reads.rssi_dbm).max() < 1e-3


def test_the_command_line_knows_every_reader_unit_convention_and_reader_model():
    from fusebot.sim.reader import DEFAULT_READER, READERS

    assert set(READER_UNIT_NAMES) == set(READER_UNITS)
    assert set(READER_NAMES) == set(READERS) and READER_NAMES[0] == DEFAULT_READER


def _bad(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("reads_text, poses_text, message", [
    ("timestamp,epc,antenna,channel,phase,rssi\n0,E2,1,3,nan,-4000\n",
     None, "line 2: phase: not finite"),
    ("timestamp,epc,antenna,phase,rssi\n0,E2,1,100,-4000\n", None, "'channel' or a 'frequency'"),
    ("timestamp,epc,antenna,channel,phase,rssi\n0,E2,1,51,100,-4000\n", None,
     "channel: not an index"),
    ("timestamp,epc,antenna,channel,phase,rssi\n0,E2,0,3,100,-4000\n", None, "antenna: not a port"),
    ("timestamp,epc,antenna,channel,phase,rssi\n99e9,E2,1,3,100,-4000\n", None, "time span"),
    (None, "timestamp_s,x_m,y_m,z_m\n0,0,0,0.5\n0,0,0,0.6\n", "line 3: timestamp_s: not after"),
    (None, "timestamp_s,x_m,y_m\n0,0,0\n1,0,0\n", "missing column(s) z_m"),
    ("timestamp,epc,antenna,channel,phase,rssi\n0,E2,1,3,100\n", None,
     "line 2: 5 cells where the header has 6"),  # it said 6 cells whatever the row held
    ("timestamp,epc,antenna,channel,phase,rssi\n0,E2,1,3,100,-4000,7,8\n", None,
     "line 2: 8 cells where the header has 6"),
])
def test_a_bad_log_is_one_line_naming_the_place(tmp_path, capsys, reads_text, poses_text,
                                                message):
    reads = str(READS) if reads_text is None else _bad(tmp_path, "reads.csv", reads_text)
    poses = str(POSES) if poses_text is None else _bad(tmp_path, "poses.csv", poses_text)
    assert main(["rf", "localize", "--reads", reads, "--poses", poses]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err and "Traceback" not in err


def _damaged(path: Path, lines: int, damage, cut: int | None) -> str:
    """The first ``lines`` lines of ``path`` with cells replaced (``damage``: (line, column,
    text)) and, when ``cut`` is given, the text cut short after ``cut`` characters."""
    rows = [line.split(",") for line in path.read_text().splitlines()[:lines]]
    for line, column, text in damage:
        row = rows[line % len(rows)]
        row[column % len(row)] = text
    text = "\n".join(",".join(row) for row in rows) + "\n"
    return text[:cut] if cut is not None else text


CELLS = st.one_of(st.text(max_size=6), st.sampled_from(
    ["nan", "inf", "-inf", "", "1e999", "-1", "0", "51", "9" * 30, '"', "E2"]))


@settings(max_examples=int(os.environ.get("FUSEBOT_EXAMPLES", 60)), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 40), st.integers(0, 5), CELLS), max_size=4),
       st.lists(st.tuples(st.integers(0, 40), st.integers(0, 3), CELLS), max_size=4),
       st.one_of(st.none(), st.integers(0, 600)), st.booleans())
def test_any_damaged_log_is_read_or_refused_in_one_line(tmp_path, reads_damage, poses_damage,
                                                        cut, cut_reads):
    """The two files a user hands to ``rf localize``, damaged anywhere (cells of every kind,
    a file cut short): read, or refused by a ValueError of one line naming the file."""
    reads, poses = tmp_path / "reads.csv", tmp_path / "poses.csv"
    reads.write_text(_damaged(READS, 40, reads_damage, cut if cut_reads else None))
    poses.write_text(_damaged(POSES, 40, poses_damage, None if cut_reads else cut))
    try:
        load_reads(reads, poses, READER_UNITS["impinj"])
    except ValueError as err:
        assert "\n" not in str(err) and ("reads.csv" in str(err) or "poses.csv" in str(err)
                                         or "pose log" in str(err)), str(err)
