"""Run settings from a TOML file: validated in one line, carried to the world and to the
searcher, written into every record; a user's own scenario files as a suite."""

import dataclasses
import json
import os
import re
from pathlib import Path

import pytest
from conftest import write_small_scenario

from fusebot.bench.config import (
    ConfigError,
    RunConfig,
    config_from_dict,
    load_config,
    section_settings,
)
from fusebot.bench.records import read_records
from fusebot.bench.runner import Job, run_job
from fusebot.cli import main
from fusebot.sim import world_cache
from fusebot.sim.generate import generate_world
from fusebot.sim.scenario import Scenario

EXAMPLE = Path(__file__).parents[1] / "examples" / "config.toml"
SMALL = Scenario(name="small", workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                 tagged_distractors=2, target="toy_block", seed=1)


def test_the_example_config_sets_the_world_and_the_searcher_apart():
    config = load_config(EXAMPLE)
    assert config.reader == "etsi" and config.reader_preset().phase_noise_floor_rad == 0.02
    assert config.reader_preset().dwell_s == RunConfig(reader="etsi").reader_preset().dwell_s
    assert config.channel.occluder_index == 1.3 and config.motion.tool_speed_m_s == 0.3
    assert config.episode.max_actions == 12 and config.grasps.n_angles == 16
    assert config.episode.localizer.model_error_std_m == (0.008, 0.01)
    assert config.episode.localizer.excess_scale_std == 0.75  # left out: its default
    assert config.label().startswith("etsi-") and RunConfig().label() == ""


@pytest.mark.parametrize(("data", "message"), [
    ({"episod": {}}, "episod: unknown section"),
    ({"episode": {"max_action": 3}}, "episode.max_action: unknown field"),
    ({"episode": {"localizer": {"coarse_step_m": float("nan")}}},
     "episode.localizer.coarse_step_m: Input should be a finite number"),
    ({"channel": {"occluder_index": "glass"}}, "channel.occluder_index"),
    ({"reader": "rfid9000"}, "reader: one of"),
    ({"perception": {"grasp": {}}}, "perception.grasp: unknown section"),
    ({"episode": {"localizer": {"phase_period_rad": 1.0}}}, "phase_period_rad: pi or 2 pi"),
    ({"motion": 3}, "motion: expected a table"),
    ({"episode": {"localizer": {"model_error_std_m": [0.01, -0.01]}}},
     "model_error_std_m: each must be in [0, 0.1] m"),
])
def test_a_bad_setting_is_one_line_naming_it(data, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        config_from_dict(data, "my.toml")


def test_the_command_line_refuses_a_bad_config_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[episode]\nmax_actions = inf\n")
    assert main(["demo", "--config", str(bad), "--out", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "episode.max_actions" in err


def test_validate_checks_a_config_as_it_checks_a_scenario(tmp_path, capsys):
    assert main(["validate", str(EXAMPLE)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["reader"] == "etsi" and printed["episode"]["max_actions"] == 12
    assert printed["episode"]["touch_m"] == RunConfig().episode.touch_m  # with its defaults
    bad = tmp_path / "bad.toml"
    bad.write_text("[episode]\nmax_actions = inf\n")
    assert main(["validate", str(bad)]) == 2
    assert "episode.max_actions" in capsys.readouterr().err
    assert main(["validate", "paper-1pile"]) == 0
    assert json.loads(capsys.readouterr().out)["name"] == "paper-1pile"


def test_a_config_reaches_the_episode_and_is_in_its_record():
    """One grasp allowed: the episode stops after it; the record carries the settings and
    its key their label, so it never resumes a default run's episode."""
    config = dataclasses.replace(RunConfig(reader="idealized"),
                                 episode=dataclasses.replace(RunConfig().episode, max_actions=1))
    job = Job("mine", 0, "g", 0, SMALL,
              ("fusebot",), config)
    (record,) = run_job(job)
    assert record["result"]["n_actions"] <= 1
    assert record["config"]["episode"]["max_actions"] == 1 and record["reader"] == "idealized"
    assert record["key"].endswith(f"/fusebot@{config.label()}") and config.label() != "idealized"


def test_bench_runs_a_users_scenario_files_paired_across_policies(tmp_path):
    files = []
    for name, target in (("block", "toy_block"), ("box", "small_box")):
        files.append(str(write_small_scenario(tmp_path / f"{name}.toml", target, seed=4)))
    with open(files[0], "a") as fh:  # a name that would climb out of --out as a path
        fh.write('name = "../../escaped"\n')
    before = set(tmp_path.parent.iterdir())
    out = tmp_path / "bench"
    assert main(["bench", "--scenarios", *files, "--policies", "fusebot,xray", "--episodes", "1",
                 "--out", str(out)]) == 0
    records = read_records(out / "episodes.jsonl")
    assert {(r["group"], r["policy"]) for r in records} == {
        (g, p) for g in ("block", "box") for p in ("fusebot", "xray")}
    for group in ("block", "box"):  # the same world for both policies
        seeds = {r["scenario"]["seed"] for r in records if r["group"] == group}
        assert seeds == {4}
    summary = json.loads((out / "summary.json").read_text())
    assert {"block", "box"} <= set(summary["scenarios"])  # and "all"
    assert (out / "report.md").is_file()
    assert set(tmp_path.parent.iterdir()) == before  # nothing written beside tmp_path
    assert main(["bench", "--scenarios", *files, "--suite", "table1"]) == 2  # one of them


#: Every section of a run configuration, and the dataclass its fields fill.
SECTION_CLASSES = {"reader_model": "ReaderModel", "channel": "ChannelConfig",
                   "depth_noise": "DepthNoise", "motion": "MotionModel", "faults": "Faults",
                   "episode": "EpisodeConfig", "episode.localizer": "LocalizerConfig",
                   "perception.segmenter": "DepthSegmenter", "perception.grasps": "AnalyticGrasps",
                   "perception.detector": "ColorDetector"}


def test_every_section_is_listed_with_its_settings():
    assert {k: type(v).__name__ for k, v in section_settings().items()} == SECTION_CLASSES


def _numeric_fields(cls) -> list[str]:
    """The fields of ``cls`` that hold numbers (a number, a tuple of them, or None)."""
    import typing

    hints = typing.get_type_hints(cls)
    numeric = []
    for f in dataclasses.fields(cls):
        kinds = {a for t in (hints[f.name], *typing.get_args(hints[f.name]))
                 for a in (t, *typing.get_args(t))}
        if kinds & {int, float} and hints[f.name] is not bool:
            numeric.append(f.name)
    return numeric


@pytest.mark.parametrize("section", SECTION_CLASSES)
def test_every_numeric_setting_has_a_range(section):
    """A number a user may set has a range, with its unit, checked where it is read: a
    setting added without one fails here."""
    from fusebot.validation import RANGE

    cls = type(section_settings()[section])
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unbounded = [name for name in _numeric_fields(cls) if RANGE not in fields[name].metadata
                 and name != "phase_period_rad"]  # pi or 2 pi, checked on its own
    assert unbounded == []


def _outside(bound, default, integer: bool) -> list:
    """Values just outside ``bound`` (a Range) either side it has, as the field's type."""
    values = []
    if bound.low is not None:
        values.append(bound.low if bound.low_open else bound.low - max(1.0, abs(bound.low)))
    if bound.high is not None:
        values.append(bound.high if bound.high_open else bound.high + max(1.0, abs(bound.high)))
    values = [int(v) for v in values] if integer else values
    if isinstance(default, tuple):
        return [(v, *default[1:]) for v in values]
    return values


@pytest.mark.parametrize("section", SECTION_CLASSES)
def test_a_setting_outside_its_range_is_refused_naming_it_its_unit_and_limit(section):
    from fusebot.validation import RANGE

    settings = section_settings()[section]
    for f in dataclasses.fields(settings):
        if RANGE not in f.metadata:
            continue
        bound, default = f.metadata[RANGE], getattr(settings, f.name)
        integer = isinstance(default, int) and not isinstance(default, bool)
        for value in _outside(bound, default, integer):
            data: dict = {}
            inner = data
            for part in section.split("."):
                inner = inner.setdefault(part, {})
            inner[f.name] = list(value) if isinstance(value, tuple) else value
            with pytest.raises(ConfigError) as refused:
                config_from_dict(data, "c.toml")
            message = str(refused.value)
            assert f"c.toml: {section}: {f.name}: " in message and bound.text() in message, (
                message)


@pytest.mark.parametrize(("setting", "says"), [
    ("[depth_noise]\nrandom_dropout = 2.0", "depth_noise: random_dropout: must be in [0, 1]"),
    ("[perception.grasps]\nn_angles = 0", "perception.grasps: n_angles: must be in [1, 180]"),
    ("[motion]\ntool_speed_m_s = 1e-9", "motion: tool_speed_m_s: must be in [0.01, 2] m/s"),
])
def test_the_settings_that_validated_and_then_gave_nonsense_are_refused(setting, says, tmp_path,
                                                                         capsys):
    """A dropout of 2.0 validated, then searched nothing ("nothing graspable at any look
    point in 0 actions"); 0 grasp angles gave 11 grasps of quality 0; a tool speed of 1e-9
    m/s ran 9 s into "out of memory". Refused where they are read, validate included."""
    path = tmp_path / "c.toml"
    path.write_text(setting + "\n")
    for argv in (["validate", str(path)],
                 ["demo", "--config", str(path), "--out", str(tmp_path / "demo")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and says in err, err
    assert not (tmp_path / "demo").exists()


def test_validate_checks_a_configs_search_sizes_as_demo_does(tmp_path, capsys):
    """2 mm voxels are in their range but make 3e7 voxels over the default workspace:
    validate took the file, then demo --config refused it."""
    path = tmp_path / "fine.toml"
    path.write_text("[episode]\nvoxel_size_m = 0.002\n")
    for argv in (["validate", str(path)],
                 ["demo", "--config", str(path), "--out", str(tmp_path / "demo")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "[episode] voxel_size_m: " in err and "voxels" in err


def test_a_bench_folder_holds_one_setting_per_row(tmp_path, capsys, monkeypatch):
    """A folder resumed with another --config gave its records new keys and the report
    pooled them into one row (5 episodes over 3 worlds, no warning): it is refused in one
    line naming the difference, unless --label asks for a row of its own, which every
    table then shows apart. The world is built once: the labelled row takes it from the
    world cache."""
    scenario = str(write_small_scenario(tmp_path / "block.toml", seed=4))
    other = tmp_path / "other.toml"
    other.write_text("[episode]\nmax_actions = 12\n")
    out = tmp_path / "bench"
    bench = ["bench", "--scenarios", scenario, "--policies", "fusebot", "--episodes", "1",
             "--out", str(out), "--world-cache", str(tmp_path / "worlds")]
    builds = []
    monkeypatch.delenv(world_cache.WORLD_CACHE_ENV, raising=False)
    monkeypatch.setattr(world_cache, "generate_world",
                        lambda *a, **k: builds.append(1) or generate_world(*a, **k))
    assert main(bench) == 0
    runs = (out / "runs.jsonl").read_text()
    capsys.readouterr()
    assert main([*bench, "--config", str(other)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "episode.max_actions: 12 here, 15 in " in err, err
    assert "--label" in err and (out / "runs.jsonl").read_text() == runs  # nothing ran
    assert main([*bench, "--reader", "etsi"]) == 2  # any setting, the reader's too
    assert "reader: etsi here, fcc in " in capsys.readouterr().err
    assert main([*bench, "--config", str(other), "--label", "twelve"]) == 0
    records = read_records(out / "episodes.jsonl")
    assert [(r["policy"], r.get("label")) for r in records] == [("fusebot", None),
                                                                ("fusebot", "twelve")]
    summary = json.loads((out / "summary.json").read_text())["scenarios"]["block"]
    assert {row: stats["n"] for row, stats in summary.items()} == {"fusebot": 1,
                                                                   "fusebot#twelve": 1}
    report = (out / "report.md").read_text()
    assert "| FuseBot [twelve] — all |" in report and "| FuseBot — all |" in report
    assert main([*bench, "--label", "twelve"]) == 2  # the row keeps its own settings
    assert "episode.max_actions: 15 here, 12 in " in capsys.readouterr().err
    assert len(builds) == 1 and len(list((tmp_path / "worlds").iterdir())) == 1  # kept
    assert world_cache.WORLD_CACHE_ENV not in os.environ  # as it was


def test_the_command_line_tells_a_configuration_by_the_configurations_own_sections():
    """validate tells a configuration from a scenario before it imports the library, by
    a copy of the sections' names: it is the configuration's."""
    import fusebot.bench.config
    import fusebot.cli.arguments

    assert fusebot.cli.arguments.CONFIG_KEYS == fusebot.bench.config.CONFIG_KEYS
