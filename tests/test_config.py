"""Run settings from a TOML file: validated in one line, carried to the world and to the
searcher, written into every record; a user's own scenario files as a suite."""

import dataclasses
import json
from pathlib import Path

import pytest
from conftest import write_small_scenario

from fusebot.bench.config import ConfigError, RunConfig, config_from_dict, load_config
from fusebot.bench.records import read_records
from fusebot.bench.runner import Job, run_job
from fusebot.cli import main
from fusebot.sim.scenario import Scenario

EXAMPLE = Path(__file__).parents[1] / "examples" / "config.toml"
SMALL = Scenario(name="small", workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                 tagged_distractors=2, target="toy_block", seed=1)  # fmt: skip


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
     "model_error_std_m: need"),
])  # fmt: skip
def test_a_bad_setting_is_one_line_naming_it(data, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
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
              ("fusebot",), config)  # fmt: skip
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
                 "--out", str(out)]) == 0  # fmt: skip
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
