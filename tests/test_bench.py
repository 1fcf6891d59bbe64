"""The benchmark: statistics against known values, suites, resume, local vs Ray."""

import json
import os

import pytest

from fusebot.bench.records import read_episodes, read_records
from fusebot.bench.report import write_report
from fusebot.bench.rfid import accuracy
from fusebot.bench.runner import TIMING_FIELDS, Job, run_jobs
from fusebot.bench.suites import SUITES, get_suite
from fusebot.bench.summary import (
    by_pile_size,
    mcnemar_exact_p,
    oracle_counts,
    paired_ratio,
    percentiles,
    summarize,
    wilson_interval,
)
from fusebot.cli import main
from fusebot.sim.scenario import Scenario


def test_wilson_interval_matches_known_values():
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(95, 100) == pytest.approx((0.8882, 0.9785), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_percentiles_interpolate_linearly():
    assert percentiles(list(range(1, 11))) == pytest.approx([1.9, 5.5, 9.1])
    assert percentiles([3]) == [3.0, 3.0, 3.0]
    assert percentiles([]) == [None, None, None]


def test_suites_are_deterministic_and_valid():
    for suite in SUITES.values():
        first, again = suite.scenarios(3, seed=5), suite.scenarios(3, seed=5)
        assert first == again
        assert len(first) == 3 * len(suite.groups)
        assert first != suite.scenarios(3, seed=6)
    tags = get_suite("num-tags").scenarios(4, 0)
    assert {s.tagged_distractors for g, _, s in tags if g == "6-9"} <= set(range(6, 10))
    with pytest.raises(ValueError, match="suite: unknown"):
        get_suite("table9")


def _jobs(n: int, policies=("fusebot",)) -> list[Job]:
    """Small, fast scenarios (one pile of 10 in a 60 cm workspace)."""
    return [Job("tiny", 0, "g", k, Scenario(name=f"tiny/{k}", seed=k, workspace_size_m=(0.6, 0.6),
                piles=1, distractors=10, tagged_distractors=3, target="toy_block"),
                policies) for k in range(n)]


def _without_timing(record: dict) -> dict:
    r = {k: v for k, v in record.items() if k not in TIMING_FIELDS}
    if "result" in r:
        r["result"] = {k: v for k, v in r["result"].items() if k not in TIMING_FIELDS}
        r["result"]["actions"] = [{k: v for k, v in a.items() if k != "planning_time_s"}
                                  for a in r["result"]["actions"]]
    return r


def _summary_without_timing(records):
    s = summarize(records)
    for by_group in s.values():
        for by_policy in by_group.values():
            for st in by_policy.values():
                for q in (10, 50, 90):
                    st.pop(f"time_p{q}_s"), st.pop(f"planning_p{q}_s")
                st.pop("wall_s_mean"), st.pop("build_s_median"), st.pop("step_p50_s")
                st.pop("time_per_action_p50_s")  # planning is this machine's time
    return s


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "episodes.jsonl"
    return run_jobs(_jobs(2), out)


def test_a_resumed_run_gives_the_summary_of_an_uninterrupted_one(uninterrupted, tmp_path):
    out = tmp_path / "episodes.jsonl"
    run_jobs(_jobs(2)[:1], out)  # killed after one episode ...
    with out.open("a") as fh:
        fh.write('{"key": "tiny/seed0/g/1/fusebot", "sui')  # ... while writing the next
    ran = []
    records = run_jobs(_jobs(2), out, on_done=ran.extend)
    assert [r["index"] for r in ran] == [1]  # the finished episode was not rerun
    assert len(read_records(out)) == 2
    assert [_without_timing(r) for r in records] == [_without_timing(r) for r in uninterrupted]
    assert _summary_without_timing(records) == _summary_without_timing(uninterrupted)
    assert summarize(records)["tiny"]["g"]["fusebot"]["n"] == 2


def test_local_pool_and_ray_give_identical_records(uninterrupted, tmp_path):
    pytest.importorskip("ray")
    pooled = run_jobs(_jobs(2), tmp_path / "pool.jsonl", workers=2)
    on_ray = run_jobs(_jobs(2), tmp_path / "ray.jsonl", workers=2, backend="ray")
    expected = [_without_timing(r) for r in uninterrupted]
    assert [_without_timing(r) for r in pooled] == expected
    assert [_without_timing(r) for r in on_ray] == expected


def test_bench_cli_rejects_bad_arguments(capsys):
    assert main(["bench", "--suite", "table9"]) == 2
    assert "suite: unknown 'table9'" in capsys.readouterr().err
    for policies, message in [("fusebot,alphago", "--policies: unknown 'alphago'"),
                              ("fusebot,,xray", "--policies: an empty name"),
                              ("xray,xray", "'xray' given twice")]:
        with pytest.raises(SystemExit) as stop:  # refused while parsing, in 0.1 s
            main(["bench", "--suite", "table1", "--policies", policies])
        assert stop.value.code == 2 and message in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main(["demo", "--policy", "fusbot"])
    assert stop.value.code == 2 and "--policy: unknown 'fusbot'" in capsys.readouterr().err
    assert main(["bench", "--suite", "faults", "--groups", "none,meteor"]) == 2
    assert "groups: unknown 'meteor'; choose from none, rf-drop-30" in capsys.readouterr().err
    assert main(["report", "/nonexistent/bench"]) == 2
    assert "folder: no episodes.jsonl in /nonexistent/bench" in capsys.readouterr().err
    assert main(["report", __file__]) == 2  # a file, as every other command says it
    assert f"folder: {__file__} is a file, not a folder" in capsys.readouterr().err


def test_bench_cli_writes_summary_and_report(tmp_path, monkeypatch, capsys):
    from fusebot.bench import suites

    tiny = suites.Suite("tiny", 1, ("g",), ("fusebot", "xray"),
                        lambda group, rng, name: _jobs(1)[0].scenario)
    monkeypatch.setitem(suites.SUITES, "tiny", tiny)
    assert main(["bench", "--suite", "tiny", "--episodes", "1", "--out", str(tmp_path)]) == 0
    printed = [line.split()[:2] for line in capsys.readouterr().out.splitlines()
               if "success" in line]
    assert sorted(printed) == [["g", "fusebot"], ["g", "xray"]]  # one group, not again as "all"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["tiny"]["g"]) == {"fusebot", "xray"}
    report = (tmp_path / "report.md").read_text()
    assert "# FuseBot benchmark report" in report
    start, end = read_records(tmp_path / "runs.jsonl")  # written before and after the episodes
    assert start["run_id"] == end["run_id"] and end["finished"] and end["episodes_run"] == 2
    assert len(start["commit"]) == 40 and isinstance(start["dirty"], bool)
    assert set(start["versions"]) == {"fusebot", "mujoco", "numpy", "scipy", "numba"}
    assert start["configs"]["EpisodeConfig"]["max_actions"] == 15
    assert start["commit"][:10] in report
    episodes = read_records(tmp_path / "episodes.jsonl")
    assert {r["run_id"] for r in episodes} == {start["run_id"]}
    (tmp_path / "report.md").unlink()
    (tmp_path / "summary.json").write_text("{}")
    assert main(["report", str(tmp_path)]) == 0  # from the records alone, nothing run
    assert (tmp_path / "report.md").read_text() == report
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert read_records(tmp_path / "episodes.jsonl") == episodes


def test_the_rfid_bench_times_each_scan_and_measures_the_one_without_the_rf_loop(capsys):
    from fusebot.bench.rfid import LOCALIZERS, localization_rows, setting
    from fusebot.sim.robot import SimRobot

    channel, reader = setting("fcc")
    overburden = {"overburden": LOCALIZERS["overburden"]}
    with SimRobot(_jobs(1)[0].scenario) as robot:
        rows = {loop: localization_rows(robot, channel, 3, {}, overburden, reader, rf_loop=loop)
                for loop in (True, False)}
    assert [len(r) for r in rows.values()] == [3, 3]  # a row per tag placed
    with_loop, without = (rows[k][0]["scan_motion_s"] for k in (True, False))
    assert 5 < without < with_loop - 5  # the loop around the edges is seconds of motion
    errors = [r["error_m"] for r in rows[False] if r["error_m"] is not None]
    assert errors and max(errors) < 0.1  # measured 3.5 and 5.4 cm (a third tag never read)
    with pytest.raises(SystemExit) as stop:  # refused while parsing
        main(["rfid-bench", "--settings", "fcc,nowhere", "--out", "/tmp/x"])
    assert stop.value.code == 2 and "--settings: unknown 'nowhere'" in capsys.readouterr().err


def test_rf_stats_count_the_errors_within_the_reported_std():
    def row(error, std, reads=50, unseen=0):
        return {"localizer": "overburden", "error_m": error, "std_max_m": std,
                "axis_error_over_std": None if error is None else error / std / 2,
                "n_unobservable": None if error is None else unseen,
                "occluded": False, "n_reads": reads, "quality": "ok"}

    rows = [row(e, 0.02) for e in (0.01, 0.03, 0.05, 0.07)] + [row(None, None, reads=0)]
    rows[0]["n_unobservable"] = 1
    stats = accuracy(rows)
    assert stats["within_k_std"] == {"1": 0.25, "2": 0.5, "3": 0.75}
    assert stats["within_3_std_every_axis"] == 1.0 and stats["n_unobservable"] == 1
    assert stats["n_localized"] == 4 and stats["read_fraction"] == 0.8


def test_mcnemar_exact_p_is_the_two_sided_binomial_tail_of_the_discordant_pairs():
    assert mcnemar_exact_p(0, 6) == pytest.approx(2 * 0.5**6)
    assert mcnemar_exact_p(9, 1) == pytest.approx(2 * 11 / 1024)
    assert mcnemar_exact_p(0, 0) == 1.0 and mcnemar_exact_p(3, 3) == 1.0


def test_paired_ratio_is_total_over_total_with_an_interval_around_it():
    ratio, ci = paired_ratio([(2, 4), (3, 6), (5, 10)])
    assert ratio == pytest.approx(0.5) and ci == pytest.approx([0.5, 0.5])  # no spread
    ratio, (lo, hi) = paired_ratio([(k % 5 + 1, 4) for k in range(40)])
    assert ratio == pytest.approx(0.75)
    assert lo < ratio < hi and hi - lo < 0.4
    assert paired_ratio([]) == (None, None)


def _record(policy, index, success, actions, fallbacks=0):
    steps = [{"fallback": "rule" if k < fallbacks else None} for k in range(actions)]
    return {"suite": "s", "seed": 0, "group": "g", "index": index, "policy": policy,
            "error": None, "wall_s": 1.0,
            "result": {"success": success, "n_actions": actions, "oracle_actions": 2,
                       "motion_time_s": 10.0, "planning_time_s": 1.0, "actions": steps}}


def test_summary_pairs_policies_and_penalizes_failures():
    records = [_record("a", 0, True, 2), _record("b", 0, True, 4, fallbacks=2),
               _record("a", 1, True, 3), _record("b", 1, False, 15),
               _record("a", 2, False, 15), _record("b", 2, False, 15)]
    records[1]["result"]["motion_time_s"] = 21.0  # b's search of world 0 took 22 s, a's 11
    a = summarize(records)["s"]["all"]["a"]
    assert a["actions_penalized_mean"] == pytest.approx((2 + 3 + 15) / 3)
    assert a["actions_p50"] == pytest.approx(2.5)  # over successes only
    vs_b = a["paired"]["b"]
    assert (vs_b["n"], vs_b["only_this"], vs_b["only_other"], vs_b["both_solved"]) == (3, 1, 0, 1)
    assert vs_b["actions_ratio"] == pytest.approx(0.5) and vs_b["mcnemar_p"] == 1.0
    assert vs_b["time_ratio"] == pytest.approx(0.5)  # on the world both solved
    b = summarize(records)["s"]["all"]["b"]
    assert b["fallback_share"] == pytest.approx(2 / 34)
    assert b["paired"]["a"]["actions_ratio"] == pytest.approx(2.0)


def test_a_scenario_that_could_not_be_built_is_counted_as_skipped(tmp_path):
    from fusebot.bench.runner import _failed
    from fusebot.sim.scenario import ScenarioError

    job = _jobs(1, ("fusebot", "oracle"))[0]
    path = tmp_path / "episodes.jsonl"
    lines = [json.dumps(r) for r in _failed(job, ScenarioError("never hidden"), 3.0, "run")]
    old = json.loads(lines[0])  # a record of the runner before it wrote result: null
    del old["result"]
    path.write_text("\n".join([*lines, json.dumps(old | {"policy": "xray"})]) + "\n")
    records, rejected = read_episodes(path)
    assert (len(records), rejected) == (3, [])
    ran = _record("fusebot", 1, True, 3) | {"suite": "tiny"}
    summary = summarize([*records, ran])
    assert summary["tiny"]["all"]["fusebot"]["skipped"] == 1
    assert "| `tiny` | all | 1 | 1 |" in write_report(summary, tmp_path, []).read_text()


def test_the_bench_progress_says_how_long_is_left_from_its_first_episode():
    """Rich's time left needs two updates within 30 s, so at a minute an episode the bar
    never said how long was left."""
    import io

    from rich.console import Console

    from fusebot.cli.bench import episode_progress

    now = [0.0]
    console = Console(file=io.StringIO(), get_time=lambda: now[0])
    progress = episode_progress(console)
    task = progress.add_task("table1 episodes", total=4)
    left = progress.columns[-1]
    assert str(left.render(progress.tasks[0])) == "-:--:--"  # nothing to go by yet
    now[0] = 60.0
    progress.advance(task, 1)
    now[0] = 90.0  # one episode done in 90 s: three left at that pace
    assert str(left.render(progress.tasks[0])) == "0:04:30"


def test_an_interrupted_run_says_how_many_episodes_it_finished(tmp_path):
    """A run stopped before its end (Ctrl-C, a kill) writes no closing line; its row said
    "unfinished | -" though three of its episodes were in the records."""
    start = {"run_id": "cut", "command": "fusebot bench --suite s", "commit": "c" * 40,
             "machine": "m", "started": "2026-12-22T10:00:00+00:00", "episodes_to_run": 8}
    whole = start | {"run_id": "whole", "episodes_to_run": 2}
    runs = [whole, {"run_id": "whole", "finished": True, "wall_s": 120.0, "episodes_run": 2},
            start]
    records = [_record("a", k, True, 2) | {"run_id": "cut" if k < 3 else "whole"}
               for k in range(5)]
    report = write_report(summarize(records), tmp_path, runs, records=records).read_text()
    assert "| 2026-12-22T10:00:00+00:00 | 2.0 min | 2 |" in report
    assert "| 2026-12-22T10:00:00+00:00 | unfinished | 3 of 8 |" in report


def test_a_paired_suite_compares_each_group_with_its_first_world_for_world(tmp_path):
    def tagged(group, index, success, actions):
        return _record("fusebot", index, success, actions) | {"suite": "num-tags",
                                                               "group": group}
    records = [tagged("0", 0, True, 6), tagged("0", 1, True, 4), tagged("0", 2, False, 15),
               tagged("6-9", 0, True, 3), tagged("6-9", 1, True, 5), tagged("6-9", 2, True, 9),
               _record("fusebot", 0, True, 2)]  # another suite: not paired
    summary = summarize(records)
    pair = summary["num-tags"]["6-9"]["fusebot"]["vs_first_group"]
    assert (pair["n"], pair["both_solved"], pair["only_this"]) == (3, 2, 1)
    assert pair["actions_ratio"] == pytest.approx((3 + 5) / (6 + 4))
    assert "vs_first_group" not in summary["num-tags"]["0"]["fusebot"]
    assert "vs_first_group" not in summary["s"]["g"]["fusebot"]
    report = write_report(summary, tmp_path, []).read_text()
    assert "| `num-tags` | 6-9 | fusebot ÷ itself at 0 | 100% | 5.67 | 0.80" in report
    assert (tmp_path / "num-tags_paired.png").is_file()
    lines = report.splitlines()
    for k, line in enumerate(lines[:-1]):  # every table runs unbroken from head to blank line
        if line.startswith("|"):
            assert lines[k + 1].startswith("|") or not lines[k + 1], (line, lines[k + 1])


def test_table1_is_reported_by_pile_size_over_the_papers_whole_range(tmp_path):
    drawn = [s.distractors for _, _, s in get_suite("table1").scenarios(60, seed=3)]
    assert min(drawn) < 14 and max(drawn) > 36 and all(10 <= d <= 40 for d in drawn)

    def world(policy, index, distractors, success, actions, oracle):
        r = _record(policy, index, success, actions) | {"suite": "table1",
                                                         "scenario": {"distractors": distractors}}
        r["result"]["oracle_actions"] = oracle
        return r
    records = [world(p, k, d, True, n, o) for p, n in (("fusebot", 3), ("oracle", 2))
               for k, d, o in ((0, 12, 2), (1, 25, 3), (2, 40, 3))]
    records.append(world("fusebot", 3, 19, False, 15, 4) | {"error": None})
    records.append(_record("fusebot", 4, True, 2) | {"suite": "table1"})  # says no size
    records[-1]["result"]["oracle_actions"] = None  # nor a count
    sizes = by_pile_size(records)
    assert list(sizes) == ["10-19", "20-29", "30-40"]
    assert (sizes["10-19"]["fusebot"]["n"], sizes["10-19"]["fusebot"]["successes"]) == (2, 1)
    assert sizes["30-40"]["fusebot"]["paired"]["oracle"]["actions_ratio"] == pytest.approx(1.5)
    assert oracle_counts(records) == {2: 1, 3: 2, 4: 1}
    report = write_report(summarize(records), tmp_path, [], (), sizes,
                          oracle_counts(records)).read_text()
    assert "| FuseBot (Untagged) — 20-29 distractors | 3 | 3 | 3 | 100%" in report
    assert "2: 1, 3: 2, 4: 1; 10th / median / 90th percentile 2.3 / 3 / 3.7" in report


def test_every_policy_searches_an_untouched_copy_of_the_one_build():
    from fusebot.bench.episode import run_sim_episode
    from fusebot.sim.generate import generate_world

    scenario = _jobs(1)[0].scenario
    built = generate_world(scenario)
    try:
        run_sim_episode(scenario, "xray", built=built)  # steps and empties its own copy
        forked = run_sim_episode(scenario, "fusebot", built=built)
    finally:
        built.camera.close()
    fresh = run_sim_episode(scenario, "fusebot")  # builds the world itself
    assert forked.n_actions > 0

    def same(result):
        return _without_timing({"result": result.to_json()})

    assert same(forked) == same(fresh)


def test_a_local_ray_cluster_takes_the_loopback_address():
    """In a fresh interpreter (Ray reads the setting on import): the node address Ray's
    services bind to is loopback, as on macOS, whatever network this machine has."""
    import subprocess
    import sys

    code = ("from fusebot.bench.runner import loopback_ray; loopback_ray(); "
            "from ray._private import ray_constants, services; "
            "print(ray_constants.ENABLE_RAY_CLUSTER, services.get_node_ip_address())")
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True).stdout.split()
    assert out == ["False", "127.0.0.1"]


def test_a_policy_that_solves_every_world_is_drawn(tmp_path):
    """Wilson's upper bound of 10 in 10 is 1 less a rounding: Table I's figure had failed
    on the negative error bar that made."""
    records = [_record("fusebot", k, True, 3) | {"suite": "table1"} for k in range(10)]
    write_report(summarize(records), tmp_path, [])
    assert (tmp_path / "table1.png").stat().st_size > 10_000


def test_the_command_line_lists_every_suite_and_policy_and_shows_defaults(capsys, monkeypatch):
    from fusebot.bench.policies import FACTORIES
    from fusebot.bench.rfid import SETTINGS
    from fusebot.cli import POLICY_NAMES, RFID_SETTING_NAMES, SUITE_NAMES

    monkeypatch.setenv("COLUMNS", "400")  # no line breaks inside hyphenated names
    assert tuple(SUITES) == SUITE_NAMES and set(POLICY_NAMES) == set(FACTORIES)
    assert tuple(SETTINGS) == RFID_SETTING_NAMES
    with pytest.raises(SystemExit):
        main(["rfid-bench", "--help"])
    text = capsys.readouterr().out
    assert all(name in text for name in RFID_SETTING_NAMES)
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = capsys.readouterr().out
    assert all(name in text for name in SUITE_NAMES)
    assert "(default: 10)" in text and "(default: 0)" in text and "(default: local)" in text
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    text = capsys.readouterr().out
    assert "(default: paper-2piles-20)" in text and "(default: the scenario's own)" in text
    assert all(name in text for name in POLICY_NAMES)


def test_a_labelled_row_is_its_own_row_in_table_one_paired_with_its_own_label(tmp_path):
    """Rows of another setting (``bench --label mine``) stand apart in Table I, their ratios
    to the oracle taken against the oracle of their own label."""
    records = []
    for index in range(4):
        for policy, label, actions in (("fusebot", None, 4), ("oracle", None, 2),
                                       ("fusebot", "mine", 3), ("oracle", "mine", 3)):
            record = _record(policy, index, True, actions) | {"suite": "table1"}
            records.append(record | ({"label": label} if label else {}))
    summary = summarize(records)["table1"]["all"]
    assert set(summary) == {"fusebot", "oracle", "fusebot#mine", "oracle#mine"}
    assert all(stats["n"] == 4 for stats in summary.values())
    report = write_report(summarize(records), tmp_path, []).read_text()
    mine = next(line for line in report.splitlines()
                if line.startswith("| FuseBot (Untagged) [mine] |"))
    assert "| 1.00 [1.00, 1.00] (4);" in mine  # 3 actions over its own oracle's 3, not 2
    assert any(line.startswith("| FuseBot (Untagged) | ") and "| 2.00 [2.00, 2.00] (4);" in line
               for line in report.splitlines())
    assert "| Oracle (executed) [mine] |" in report


def test_a_row_that_pools_several_settings_is_named_in_the_report(tmp_path):
    """A folder whose rows pool episodes of several settings (resumed with another
    --config before a folder refused that, or merged from machines) was reported as one
    row without a word: the report names each such row and the first setting that
    differs."""
    records = [_record("oracle", k, True, 2) | {"config": {"episode": {"max_actions": m}}}
               for k, m in ((0, 15), (1, 15), (2, 12))]
    records += [_record("fusebot", k, True, 3) | {"config": {"episode": {"max_actions": 15}}}
                for k in range(3)]
    report = write_report(summarize(records), tmp_path, [], records=records).read_text()
    assert "## Rows of several settings" in report
    assert "`s` g oracle: episode.max_actions 15 and 12" in report
    assert "g fusebot" not in report.split("## Rows of several settings")[1].split("##")[0]
