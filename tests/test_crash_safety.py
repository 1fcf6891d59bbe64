"""The benchmark killed with SIGKILL at several points and resumed loses and repeats no
episode, and its summary is an uninterrupted run's; Ctrl-C and SIGTERM end it in one line
with 130 and 143, leaving no worker behind; an --out it cannot write is one line."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import write_small_scenario

from fusebot.bench.records import read_records
from fusebot.bench.summary import summarize
from fusebot.cli import main

#: Episodes the run holds: 2 scenario files x 2 seeds x 1 policy.
EPISODES = 4


@pytest.fixture(scope="module")
def scenario_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scenarios")
    return [str(write_small_scenario(folder / f"{name}.toml", target, seed=3))
            for name, target in (("block", "toy_block"), ("box", "small_box"))]


def _bench(files, out) -> subprocess.Popen:
    """``fusebot bench`` on ``files`` into ``out``, started; its errors go to
    ``out``/../stderr.txt."""
    cmd = [sys.executable, "-m", "fusebot.cli", "bench", "--scenarios", *files,
           "--policies", "fusebot", "--episodes", "2", "--out", str(out)]
    env = os.environ | {"OPENBLAS_NUM_THREADS": "1"}
    with open(out.parent / "stderr.txt", "a") as err:
        return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err)


def _comparable(records) -> dict:
    """Each episode's outcome by key (what a rerun must reproduce), without timing."""
    return {r["key"]: (r["result"]["success"], r["result"]["n_actions"],
                       [a["position_m"] for a in r["result"]["actions"]]) for r in records}


def _lines(path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


@pytest.fixture(scope="module")
def uninterrupted(scenario_files, tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "bench"
    code = _bench(scenario_files, out).wait(timeout=600)
    assert code == 0, (out.parent / "stderr.txt").read_text()
    return read_records(out / "episodes.jsonl")


@pytest.mark.parametrize("kill_after", [0, 1, 3])  # episodes written before the kill
def test_a_killed_bench_resumes_without_losing_or_repeating_an_episode(
        scenario_files, uninterrupted, tmp_path, kill_after):
    out = tmp_path / "bench"
    episodes = out / "episodes.jsonl"
    run = _bench(scenario_files, out)
    deadline = time.monotonic() + 600
    while _lines(episodes) < kill_after and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # into the next episode, or its last write
    run.send_signal(signal.SIGKILL)
    run.wait()
    before = {r["key"] for r in read_records(episodes)}
    assert len(before) >= kill_after
    assert _bench(scenario_files, out).wait(timeout=600) == 0
    records = read_records(episodes)
    keys = [r["key"] for r in records]
    assert len(keys) == len(set(keys)) == EPISODES  # none lost, none repeated
    assert before <= set(keys)
    assert _comparable(records) == _comparable(uninterrupted)
    runs = read_records(out / "runs.jsonl")
    assert runs[-1]["finished"] and runs[-1]["episodes_run"] == EPISODES - len(before)
    summary = json.loads((out / "summary.json").read_text())
    for group in ("block", "box"):
        assert summary["scenarios"][group]["fusebot"]["successes"] == \
            summarize(uninterrupted)["scenarios"][group]["fusebot"]["successes"]


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_bench_ends_in_one_line_and_leaves_no_worker(
        scenario_files, tmp_path, signum, code):
    """Ctrl-C goes to the terminal's whole process group (workers included), SIGTERM to the
    command alone; either way: its own exit code, one line, no worker left, and the
    records written so far whole."""
    out = tmp_path / "bench"
    cmd = [sys.executable, "-m", "fusebot.cli", "bench", "--scenarios", *scenario_files,
           "--policies", "fusebot", "--episodes", "2", "--workers", "2", "--out", str(out)]
    run = subprocess.Popen(cmd, env=os.environ | {"OPENBLAS_NUM_THREADS": "1"},
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                           start_new_session=True,  # its own process group, as in a terminal
                           preexec_fn=_ctrl_c_at_its_default)
    deadline = time.monotonic() + 120  # till both workers and multiprocessing's resource
    while _group_size(run.pid) < 4 and time.monotonic() < deadline:  # tracker are up: the
        time.sleep(0.05)  # parent is then past the 10-20 ms in which it spawns them deaf to
    time.sleep(1.0)  # Ctrl-C, when a Ctrl-C is lost; the workers are importing
    if signum == signal.SIGINT:
        os.killpg(run.pid, signum)
    else:
        run.send_signal(signum)
    err = run.communicate(timeout=60)[1].strip()
    assert run.returncode == code, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith("fusebot: ")
    assert _group_gone(run.pid, within_s=10.0)  # no worker left (orphans are reaped by init)
    episodes = out / "episodes.jsonl"
    lines = episodes.read_text().splitlines() if episodes.exists() else []
    assert all(json.loads(line)["key"] for line in lines)


def _ctrl_c_at_its_default() -> None:
    """In the child before it runs the command: SIGINT handled by default, as a terminal
    starts a command. pytest's own process was found ignoring SIGINT at this test in
    full-suite runs (an ignored signal stays ignored across exec, so the bench ran on to
    the end and exited 0: 3 of 3 full runs, 0 of 10 runs of this module alone); what in
    the suite leaves it ignored is not yet found."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _group_size(pgid: int) -> int:
    """How many processes are in process group ``pgid`` (``/proc/PID/stat``'s 5th field)."""
    size = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, IndexError, ValueError):  # one that just ended
            size += int(stat.read_text().rsplit(")", 1)[1].split()[2]) == pgid
    return size


def _group_gone(pgid: int, within_s: float) -> bool:
    """Whether process group ``pgid`` is empty within ``within_s`` seconds."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_an_out_folder_it_cannot_write_is_one_line(scenario_files, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as stop:  # refused as the arguments are read
        main(["bench", "--scenarios", *scenario_files, "--policies", "fusebot",
              "--out", str(blocker / "bench")])
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2
    assert err.startswith("fusebot bench: error: argument --out:") and "\n" not in err


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_full_disk_is_one_line(scenario_files, tmp_path, capsys):
    """Writes to /dev/full fail as on a full disk (ENOSPC, from the kernel): here the run's
    provenance, the bench's first write; every later one goes through the same append.
    (Reading /dev/full never ends, so the episodes file cannot stand in for it.)"""
    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.jsonl").symlink_to("/dev/full")
    assert main(["bench", "--scenarios", *scenario_files, "--policies", "fusebot",
                 "--episodes", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fusebot: error: No space left on device") and "\n" not in err, err
    assert not (out / "episodes.jsonl").exists()  # nothing ran without its provenance
