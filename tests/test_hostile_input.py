"""Hostile input, generated (hypothesis): scenario files, run configurations and command
line arguments are taken or refused in one line naming what is wrong; never a traceback."""

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import plain_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fusebot.bench.config import ConfigError, config_from_dict
from fusebot.cli import main
from fusebot.cli.arguments import finite_float, non_negative_int, positive_float, positive_int
from fusebot.sim.scenario import Scenario, ScenarioError, load_scenario

SCENARIO_FIELDS = list(Scenario.model_fields)
#: Values of every kind TOML has, NaN and inf included.
VALUES = st.one_of(
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.booleans(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=3),
)
#: Examples per property; FUSEBOT_EXAMPLES=1500 for a deeper search (taken before landing).
SLOW = settings(max_examples=int(os.environ.get("FUSEBOT_EXAMPLES", 60)), deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


def one_line(text: str) -> bool:
    return text.strip() != "" and "\n" not in text.strip() and "Traceback" not in text


@SLOW
@given(st.dictionaries(st.sampled_from([*SCENARIO_FIELDS, "colour", "seeds"]), VALUES,
                       max_size=5))
def test_any_scenario_file_loads_or_is_refused_in_one_line_naming_a_field(tmp_path, data):
    path = tmp_path / "s.toml"
    path.write_text("".join(f"{k} = {toml_value(v)}\n" for k, v in data.items()))
    try:
        scenario = load_scenario(path)
    except ScenarioError as err:
        message = str(err)
        assert one_line(message)
        assert any(field in message for field in data) or "TOML" in message
    else:
        assert all(math.isfinite(v) for v in scenario.workspace_size_m)


@SLOW
@given(st.dictionaries(
    st.sampled_from(["reader", "episode", "channel", "motion", "depth_noise", "perception",
                     "reader_model", "extra"]),
    st.one_of(VALUES, st.dictionaries(st.sampled_from(
        ["max_actions", "tool_speed_m_s", "occluder_index", "localizer", "grasps",
         "phase_noise_floor_rad", "random_dropout", "nope"]), VALUES, max_size=3)),
    max_size=3))
def test_any_configuration_is_taken_or_refused_in_one_line(data):
    try:
        config = config_from_dict(data, "c.toml")
    except ConfigError as err:
        assert one_line(str(err)) and str(err).startswith("c.toml: ")
    else:
        assert config.episode.max_actions >= 0


@given(st.text(max_size=20))
@pytest.mark.parametrize("parse", [finite_float, non_negative_int, positive_float,
                                   positive_int])
def test_a_number_argument_is_finite_and_in_range_or_refused(parse, text):
    try:
        value = parse(text)
    except argparse.ArgumentTypeError as err:
        assert one_line(str(err))
    else:
        assert math.isfinite(value)
        if parse in (non_negative_int, positive_int):
            assert value >= (1 if parse is positive_int else 0)
        if parse is positive_float:
            assert value > 0


@SLOW
@given(st.lists(st.one_of(st.text(max_size=8), st.sampled_from(
    ["--episodes", "--seed", "--voxel", "--policies", "--groups", "--workers", "--reader",
     "nan", "inf", "-1", "0", "fusebot,,xray", "--suite", "table9"])), max_size=6))
def test_bad_command_lines_end_in_one_line_and_code_2(capsys, argv):
    """A bench on an unknown suite and anything after it: only ever refused, each refusal
    one line on standard error (the parse error or the suite's)."""
    with pytest.raises(SystemExit) as stop:
        code = main(["bench", "--suite", "table9", *argv])
        raise SystemExit(code)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and one_line(err), err


def test_a_refusal_shows_where_it_was_raised_with_v_only(capsys):
    """A bad input is one line; with -v its traceback comes first, so an error raised deep
    in the library (a bug, not an input) can be found."""
    assert main(["bench", "--suite", "table1", "--groups", "nowhere"]) == 2
    plain = capsys.readouterr().err
    assert main(["-v", "bench", "--suite", "table1", "--groups", "nowhere"]) == 2
    verbose = capsys.readouterr().err
    assert "Traceback" not in plain and one_line(plain)
    assert "Traceback" in verbose and "parse_names" in verbose
    assert verbose.strip().splitlines()[-1] == plain.strip()


def test_an_error_that_is_no_input_error_is_a_bug_with_its_traceback(monkeypatch):
    """Only the project's input errors are one line: a NumPy shape error deep in a command
    is a bug, and leaves the command line with its traceback."""
    import fusebot.cli

    def broken(args) -> int:
        raise ValueError("operands could not be broadcast together with shapes (3,) (4,)")

    monkeypatch.setattr(fusebot.cli, "cmd_scenarios", broken)
    with pytest.raises(ValueError, match="broadcast"):
        main(["scenarios"])


def _limited_address_space(limit_bytes: int):
    """A ``preexec_fn`` capping the child's address space (``ulimit -v``)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    return limit


@pytest.mark.parametrize("argv", [
    ["map", "--voxel", "0.0005"],  # took the whole machine's memory
    ["map", "--voxel", "0.001"],  # a NumPy allocation traceback
    ["bench", "--suite", "table1", "--episodes", "1000000000"],  # grew 60 MB/s in silence
])
def test_sizes_beyond_the_limits_are_refused_at_once_within_6_gb(argv, tmp_path):
    """Under a 6 GB address space: refused in one line naming the argument and the size it
    would have taken, in seconds, before any world is built and nothing written."""
    import subprocess
    import sys
    import time

    t0 = time.monotonic()
    command = [sys.executable, "-m", "fusebot.cli", *argv, "--out", str(tmp_path / "out")]
    run = subprocess.run(command, capture_output=True, text=True, timeout=60, cwd=tmp_path,
                         preexec_fn=_limited_address_space(6 * 2**30))
    assert run.returncode == 2 and one_line(run.stderr), run.stderr
    assert "--voxel" in run.stderr or "--episodes" in run.stderr
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "out").exists()


def test_a_reader_that_closes_the_pipe_ends_the_command_quietly():
    """``fusebot validate FILE | head``: the reader leaves before the output is written;
    the command stops, no error and no traceback (it had printed "error: Broken pipe")."""
    import subprocess
    import sys

    example = Path(__file__).parents[1] / "examples" / "config.toml"
    command = [sys.executable, "-m", "fusebot.cli", "validate", str(example)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          env=plain_env()) as run:  # a user's shell: output to a pipe buffered
        run.stdout.close()  # nothing of it will be read
        stderr = run.stderr.read()
    assert run.returncode in (0, 141) and stderr == ""


DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("argv", [
    ["scenarios"],
    ["rf", "localize", "--reads", str(DATA / "reader_log_reads.csv"), "--poses",
     str(DATA / "reader_log_poses.csv"), "--out", "{tmp}/tags.json"],
])
def test_every_command_whose_reader_leaves_stops_printing_not_writing(argv, tmp_path):
    """``| head`` on a command whose table comes before its files: the output stops, the
    files are written, the command ends with 141 and nothing on standard error (Rich's
    console had ended it with 1, before ``rf localize`` wrote its --out)."""
    import subprocess
    import sys

    command = [sys.executable, "-m", "fusebot.cli", *(a.format(tmp=tmp_path) for a in argv)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          env=plain_env()) as run:  # a user's shell: output to a pipe buffered
        run.stdout.close()  # nothing of it will be read
        stderr = run.stderr.read()
    assert run.returncode == 141 and stderr == "", stderr
    if "--out" in argv:
        assert json.loads((tmp_path / "tags.json").read_text())["tags"]


def test_a_demo_whose_reader_leaves_after_its_first_line_finishes_its_episode(tmp_path):
    """``fusebot demo | head -1`` ended the episode with exit 1, nothing on standard error,
    one picture and no episode.json: Rich's console exits on a closed pipe, before the
    command's own handler (141) could run. Now the printing stops, not the episode."""
    import subprocess
    import sys

    scenario = tmp_path / "small.toml"  # the target hidden: four grasps
    scenario.write_text('workspace_size_m = [0.6, 0.6]\npiles = 1\ndistractors = 10\n'
                        'tagged_distractors = 2\ntarget = "toy_block"\nseed = 2\n')
    out = tmp_path / "demo"
    command = [sys.executable, "-m", "fusebot.cli", "demo", "--scenario", str(scenario),
               "--out", str(out)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          env=plain_env()) as run:  # a user's shell: output to a pipe buffered
        first = run.stdout.readline()
        run.stdout.close()  # as head -1 does
        stderr = run.stderr.read()
    assert first.startswith("step 1: ")
    assert run.returncode == 141 and stderr == "", stderr
    record = json.loads((out / "episode.json").read_text())
    assert record["n_actions"] >= 2  # the episode went on past the first line
    assert len(list(out.glob("step_*.png"))) == record["n_actions"]


def test_a_voxel_grid_is_sized_before_it_is_made():
    from fusebot.geometry import VoxelGrid
    from fusebot.geometry.voxels import MAX_VOXELS

    side = round(MAX_VOXELS ** (1 / 3)) - 1
    assert VoxelGrid.covering((0, 0, 0), (side, side, side), 1.0).shape == (side,) * 3
    for make in (lambda: VoxelGrid.covering((0, 0, 0), (1, 1, 0.4), 1e-4),
                 lambda: VoxelGrid((0.0, 0.0, 0.0), 0.01, (10**6, 10**6, 10**6))):
        with pytest.raises(ValueError, match=r"voxel_size_m: .* voxels \(about .* GiB"):
            make()


def _bad_weights(folder, kind: str) -> dict[str, str]:
    """Weight files a user plausibly has, of the edge or grasp-success ``kind``: cut short,
    not an archive, a directory, NaN, a zero spread, a wrong shape, missing."""
    from fusebot.perception import edge_model, grasp_success

    module = edge_model if kind == "edge" else grasp_success
    shipped = Path(module.__file__).parent / module.DEFAULT_WEIGHTS
    with np.load(shipped) as f:
        arrays = {k: f[k].astype(float) for k in f.files if k != "features"}
    files = {"cut short": shipped.read_bytes()[:300], "not an archive": b"junk\n"}
    paths = {}
    for name, data in files.items():
        paths[name] = folder / f"{kind}_{len(paths)}.npz"
        paths[name].write_bytes(data)
    paths["a directory"] = folder / f"{kind}_dir.npz"
    paths["a directory"].mkdir()
    first = next(k for k, v in arrays.items() if v.ndim == 2 or k == "weights")
    for name, change in (("NaN", {first: arrays[first] * np.nan}),
                         ("zero spread", {"std": arrays["std"] * 0}),
                         ("a wrong shape", {first: arrays[first][..., :3]})):
        paths[name] = folder / f"{kind}_{len(paths)}.npz"
        np.savez(paths[name], features=np.array(module.FEATURES), **(arrays | change))
    paths["missing"] = folder / "nowhere.npz"
    return {k: str(v) for k, v in paths.items()}


@pytest.mark.parametrize(("kind", "section", "field"), [
    ("edge", "perception.segmenter", "edge_weights"),
    ("grasp", "perception.grasps", "success_weights"),
])
def test_a_bad_weights_file_is_refused_before_any_world_is_built(tmp_path, capsys, kind,
                                                                 section, field):
    for problem, path in _bad_weights(tmp_path, kind).items():
        config = tmp_path / "config.toml"
        config.write_text(f'[{section}]\n{field} = "{path}"\n')
        out = tmp_path / "demo"
        assert main(["demo", "--config", str(config), "--out", str(out)]) == 2, problem
        err = capsys.readouterr().err
        assert one_line(err) and "weights:" in err and path in err, (problem, err)
        assert not out.exists(), problem


@pytest.mark.parametrize("argv", [
    ["map", "--rrd", "{dir}"], ["demo", "--rrd", "{file}/x.rrd"], ["map", "--octomap", "{dir}"],
    ["map", "--out", "{file}"], ["demo", "--out", "{file}/sub"], ["bench", "--out", "{file}"],
    ["scene", "--out", "{file}"], ["rfid-bench", "--out", "{file}"], ["record", "--out", "{file}"],
    ["rf", "localize", "--reads", "r.csv", "--poses", "p.csv", "--out", "{dir}"],
])
def test_an_output_path_that_cannot_be_written_is_refused_before_anything_runs(
        argv, tmp_path, capsys):
    """A folder where a file goes, a file where a folder goes or under a file: one line
    naming the argument, at once (before a 15-second world build, as it was)."""
    (tmp_path / "file").write_text("")
    argv = [a.format(dir=tmp_path, file=tmp_path / "file") for a in argv]
    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and one_line(err) and "argument --" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def _episode_record(index: int) -> dict:
    """An episode record of the shape ``fusebot bench`` writes (one grasp)."""
    action = {"index": 0, "kind": "target", "mask": -1, "score": 1.0, "grasp_quality": 0.9,
              "position_m": [0.0, 0.0, 0.05], "yaw_rad": 0.0, "opening_m": 0.085,
              "holding": True, "finger_width_m": 0.05, "target_visible_after": False,
              "planning_time_s": 0.05, "fallback": None, "lifted": ["target"]}
    result = {"policy": "fusebot", "scenario": "s", "seed": 0, "success": True,
              "failure_reason": None, "n_actions": 1, "oracle_actions": 1,
              "motion_time_s": 20.0, "planning_time_s": 0.5, "actions": [action]}
    timing = {"generate_s": 1.0, "render_s": 0.5, "physics_s": 0.5, "rf_s": 0.1,
              "searcher_s": 0.5, "other_s": 0.1, "build_s": 5.0}
    return {"key": f"s/0/g/{index}/fusebot", "suite": "s", "seed": 0, "group": "g",
            "index": index, "policy": "fusebot", "error": None, "result": result,
            "generation": {"attempts": 1}, "wall_s": 2.7, "timing": timing}


#: Where a record may be damaged: a path of keys into it.
RECORD_PLACES = [(), ("result",), ("timing",), ("generation",), ("result", "actions", 0)]


@SLOW
@given(st.lists(st.tuples(st.integers(0, 5), st.sampled_from(RECORD_PLACES),
                          st.sampled_from([*_episode_record(0), *_episode_record(0)["result"],
                                           "attempts", "build_s", "n_actions", "x"]),
                          st.one_of(st.none(), VALUES)),
                max_size=4),
       st.lists(st.sampled_from(["", "{", "[1, 2]", "null", '{"key": 1}', "\x00"]), max_size=2))
def test_a_report_over_any_records_is_written_or_refused_in_one_line(tmp_path_factory, capsys,
                                                                      damage, junk):
    """Records damaged anywhere (a field dropped or of another kind), torn lines and
    foreign ones: the report is written from the records it can use and says how many
    lines it did not read, or, with none to use, refused in one line; never a traceback;
    summary.json stays JSON (no NaN)."""
    folder = tmp_path_factory.mktemp("report")
    records = [_episode_record(k) for k in range(6)]
    for index, place, key, value in damage:
        target = records[index]
        for step in place:  # down to the place, unless an earlier damage took it away
            held = (isinstance(target, dict) and step in target) or (
                isinstance(target, list) and isinstance(step, int) and step < len(target))
            target = target[step] if held else None
        if not isinstance(target, dict):
            continue
        if value is None:
            target.pop(key, None)
        else:
            target[key] = value
    lines = [json.dumps(r) for r in records] + junk
    (folder / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    capsys.readouterr()  # what an earlier example printed is not this one's
    code = main(["report", str(folder)])
    err = capsys.readouterr().err
    if code == 2:
        assert one_line(err) and "holds no episode record" in err, err
        return
    assert code == 0 and (err == "" or one_line(err)), err
    json.loads((folder / "summary.json").read_text(), parse_constant=pytest.fail)
    assert "# FuseBot benchmark report" in (folder / "report.md").read_text()


@pytest.mark.parametrize(("config", "field"), [
    ("[episode.localizer]\ncoarse_step_m = 0.005", "[episode.localizer] coarse_step_m: "),
    ("[episode]\nmax_actions = 0", "episode: max_actions"),
    ("[episode]\nmax_actions = true", "episode.max_actions"),
    ("[episode]\nheightmap_cell_m = -0.004", "episode: heightmap_cell_m"),
    ("[motion]\ntool_speed_m_s = -17.0", "motion: tool_speed_m_s"),
    ("[motion]\nmove_overhead_s = -1.0", "motion: move_overhead_s"),
])
def test_nonsense_settings_are_refused_before_any_world_is_built(config, field, tmp_path,
                                                                 capsys):
    """Taken silently before: a negative tool speed reported "motion -17 s", max_actions = 0
    searched, a TOML true counted as 1."""
    path = tmp_path / "config.toml"
    path.write_text(config + "\n")
    assert main(["demo", "--config", str(path), "--out", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and field in err, err
    assert not (tmp_path / "demo").exists()


@pytest.mark.parametrize(("text", "field"), [
    ("piles = true", "piles"), ("distractors = 20.0", "distractors"),
    ('name = "two\\nlines"', "name"), ("seed = false", "seed"),
])
def test_nonsense_scenario_fields_are_refused(text, field, tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    path.write_text(text + "\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and f"{field}:" in err, err


def test_a_scenario_file_name_that_is_not_one_line_is_refused(tmp_path, capsys):
    path = tmp_path / "two\nlines.toml"
    path.write_text("seed = 1\n")
    assert main(["bench", "--scenarios", str(path), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and "printable on one line" in err, err


def test_episode_counts_below_one_get_one_bound_and_a_volume_reads_as_numbers(capsys):
    for count in ("-1", "0"):
        with pytest.raises(SystemExit):
            main(["bench", "--suite", "table1", "--episodes", count])
        assert f"must be >= 1, got {count}" in capsys.readouterr().err
    from fusebot.rf import SearchVolume

    with pytest.raises(ValueError) as err:
        SearchVolume((1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    assert "np.float64" not in str(err.value) and "(0.0, 0.0, 0.0)" in str(err.value)


def test_an_existing_bag_folder_is_refused_in_a_sentence_that_ends(tmp_path, capsys):
    """``record --out EXISTING``: the refusal ended "... writes a new directory: ", a colon
    before nothing (an OSError without a file name)."""
    (tmp_path / "bag").mkdir()
    with pytest.raises(SystemExit) as stop:  # refused as the arguments are read
        raise SystemExit(main(["record", "--out", str(tmp_path / "bag")]))
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert one_line(err) and "exists" in err and not err.endswith(":"), err



@pytest.mark.parametrize(("argv", "field"), [
    (["validate", "{path}"], "scenario"),
    (["demo", "--scenario", "{path}", "--out", "{out}"], "scenario"),
    (["demo", "--config", "{path}", "--out", "{out}"], "config"),
    (["bench", "--scenarios", "{path}", "--out", "{out}"], "scenario"),
    (["rf", "localize", "--reads", "{path}", "--poses", "{path}"], "reads"),
])
def test_a_folder_or_a_binary_file_given_as_an_input_file_is_named_as_such(
        argv, field, tmp_path, capsys):
    """A folder was "no such file"; a binary file gave "'utf-8' codec can't decode byte
    0x89 in position 0" without the file's name."""
    folder, binary = tmp_path / "a_folder.toml", tmp_path / "picture.toml"
    folder.mkdir()
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    for path, says in ((folder, "is a folder, not a file"), (binary, "is not a text file")):
        args = [a.format(path=path, out=tmp_path / "out") for a in argv]
        with pytest.raises(SystemExit) as stop:  # as the arguments are read, or later
            raise SystemExit(main(args))
        assert stop.value.code == 2, path
        err = capsys.readouterr().err.strip()
        assert one_line(err) and f"{field}: " in err and str(path) in err and says in err, err
    assert not (tmp_path / "out").exists()


def test_a_search_volume_too_large_to_search_is_refused_naming_its_size_and_the_limit(capsys):
    """``rf localize --volume -100 -100 -100 100 100 100`` ran into "out of memory (a
    smaller problem, or more memory)", naming nothing: its hologram would have had
    1.25e11 cells."""
    argv = ["rf", "localize", "--reads", str(DATA / "reader_log_reads.csv"), "--poses",
            str(DATA / "reader_log_poses.csv"), "--volume", "-100", "-100", "-100", "100", "100",
            "100"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert one_line(err) and err.startswith("fusebot: error: --volume: "), err
    assert "1.25e+11 cells" in err and "at most 1e+06" in err and "coarse_step_m" in err, err


def test_memory_no_check_foresaw_is_named_with_the_command_that_asked_for_it(capsys, monkeypatch):
    """What no check can foresee still names what asked for it: the command line, with
    its files and settings, not a bare "out of memory"."""
    import fusebot.cli

    def exhausted(args):
        raise MemoryError

    monkeypatch.setattr(fusebot.cli, "cmd_validate", exhausted)
    assert main(["validate", "mine.toml"]) == 2
    err = capsys.readouterr().err.strip()
    assert one_line(err) and "out of memory" in err and "`fusebot validate mine.toml`" in err


@pytest.mark.parametrize(("argv", "says"), [
    (["rfid-bench", "--tags", "100000"], "argument --tags: must be in [1, 10000]"),
    (["rf", "localize", "--reads", str(DATA / "reader_log_reads.csv"), "--poses",
      str(DATA / "reader_log_poses.csv"), "--antenna-offset", "5", "0", "0"],
     "argument --antenna-offset: must be in [-1, 1] m"),
    (["bench", "--suite", "table1", "--workers", "100000"], "--workers: at most"),
])
def test_number_arguments_beyond_their_range_are_refused_with_it(argv, says, capsys, tmp_path):
    """Taken before: 100,000 tags to localize (days), an antenna 5 m from the tool, 100,000
    worker processes (ten of them started for table1's ten worlds)."""
    with pytest.raises(SystemExit) as stop:
        raise SystemExit(main([*argv, "--out", str(tmp_path / "out")]))
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2 and one_line(err) and says in err, err


#: What a refusal must not wait for: the heaviest of the library's imports (2-4 s in all).
HEAVY = ("mujoco", "matplotlib", "numba", "scipy.stats", "scipy.optimize", "rosbags")


@pytest.mark.parametrize("argv", [
    ["demo", "--scenario", "{bad}", "--out", "{tmp}/demo"], ["validate", "{bad}"],
    ["scene", "--scenario", "{tmp}/nowhere.toml"], ["map", "--voxel", "0.0005"],
    ["bench", "--suite", "table9"], ["bench", "--scenarios", "{bad}"],
    ["record", "--out", "{tmp}"], ["demo", "--config", "{tmp}"],
    ["rf", "localize", "--reads", "{tmp}/r.csv", "--poses", "{tmp}/p.csv"],
])
def test_a_refusal_comes_before_the_heavy_imports(argv, tmp_path):
    """Every refusal cost 2-4 s of imports (MuJoCo, matplotlib, scipy's statistics) before
    it said a word: a bad scenario, file or size is refused before them."""
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text("piles = 7\n")
    args = [a.format(bad=bad, tmp=tmp_path) for a in argv]
    probe = ("import sys\nfrom fusebot.cli import main\n"
             f"try:\n    code = main({args!r})\nexcept SystemExit as stop:\n    code = stop.code\n"
             f"print(code, [m for m in {HEAVY!r} if m in sys.modules])\n")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=60, cwd=tmp_path)
    assert run.stdout.split(maxsplit=1) == ["2", "[]\n"], (run.stdout, run.stderr)
