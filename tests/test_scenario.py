import subprocess
import sys

import pytest

from fusebot.cli import main
from fusebot.sim.scenario import (
    Scenario,
    ScenarioError,
    bundled_scenario_names,
    load_scenario,
    scenario_from_dict,
)


def test_bundled_scenarios_cover_the_paper_settings():
    names = bundled_scenario_names()
    settings = {(s.piles, s.distractors) for s in map(load_scenario, names)}
    assert {(2, 20), (3, 25), (3, 42)} <= settings
    assert any(p == 1 for p, _ in settings)


def test_seed_override():
    assert load_scenario("paper-1pile", seed=7).seed == 7


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("piles = 2\ncolour = 'red'\n", "colour: unknown field"),
        ("piles = 'two'\n", "piles:"),
        ("piles = [\n", "not valid TOML"),
        ("workspace_size_m = [0.3, 0.3]\npiles = 1\ndistractors = 45\n", "workspace_size_m:"),
        ("workspace_size_m = [-1.0, 0.8]\n", "workspace_size_m.0:"),
        ("workspace_size_m = [inf, 0.8]\n", "workspace_size_m.0: Input should be a finite"),
        ("workspace_size_m = [0.8, nan]\n", "workspace_size_m.1: Input should be a finite"),
        ("distractors = 50\n", "distractors:"),
        ("target = 'soda_can'\n", "target:"),
        ("piles = 1\ntag_placement = 'other_piles'\n", "tag_placement:"),
        ("tagged_distractors = 0\ntag_placement = 'touching'\n", "tag_placement:"),
    ],
)
def test_bad_scenario_file_names_the_field(tmp_path, text, field):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    message = str(err.value)
    assert field in message
    assert "\n" not in message
    assert message.startswith(str(path))


def test_unknown_name_lists_the_bundled_ones():
    with pytest.raises(ScenarioError, match="paper-2piles-20"):
        load_scenario("no-such-scenario")


def test_scenario_object_equals_file(tmp_path):
    path = _write(tmp_path, "piles = 3\ndistractors = 25\nseed = 4\n")
    assert load_scenario(path) == Scenario(piles=3, distractors=25, seed=4)
    assert scenario_from_dict({"piles": 3, "distractors": 25, "seed": 4}) == load_scenario(path)


def test_cli_reports_bad_file_in_one_line_without_traceback(tmp_path, capsys):
    path = _write(tmp_path, "piles = 2\ncolour = 'red'\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "colour: unknown field" in err


def test_cli_process_exits_non_zero(tmp_path):
    path = _write(tmp_path, "distractors = -3\n")
    proc = subprocess.run(
        [sys.executable, "-m", "fusebot.cli", "validate", str(path)],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "distractors:" in proc.stderr


@pytest.mark.parametrize("size", [(100.0, 100.0), (3.0, 3.0), (1.6, 0.8), (1.0, 1.3)])
def test_a_workspace_the_scan_cannot_see_is_refused_by_validate_as_by_the_commands(
        size, tmp_path, capsys):
    """[100, 100] validated, then demo refused it on 1.92e8 voxels; [3, 3] validated, then
    the episode failed "nothing graspable" after 117 s: the scan's views saw a ring of the
    table and not the piles in its middle."""
    path = _write(tmp_path, f"workspace_size_m = [{size[0]}, {size[1]}]\n")
    for argv in (["validate", str(path)],
                 ["demo", "--scenario", str(path), "--out", str(tmp_path / "demo")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "workspace_size_m: " in err, err
        assert "the scan covers at most 1.55 x 1.24 m" in err, err
    assert not (tmp_path / "demo").exists()


def test_the_largest_workspace_a_scenario_takes_is_the_largest_its_scan_sees_whole():
    """The limit is the scan's own: every cell of a table that size shows in one of the
    scan's views (the overview and the square's), and a few cm more in either direction
    leave cells no view shows."""
    import numpy as np

    from fusebot.geometry import D415_640x480, Workspace, scan_view_poses
    from fusebot.sim.scenario import SCANNED_SIZE_M

    def unseen(size) -> int:
        ws = Workspace.centered(*size)
        (x0, y0), (x1, y1) = ws.footprint_xy_m
        x, y = np.meshgrid(np.arange(x0, x1 + 1e-9, 0.005), np.arange(y0, y1 + 1e-9, 0.005))
        table = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size), np.ones(x.size)])
        seen = np.zeros(len(table), bool)
        for T in scan_view_poses(ws):
            cam = (np.linalg.inv(T) @ table.T).T
            K = D415_640x480
            u, v = K.fx * cam[:, 0] / cam[:, 2] + K.cx, K.fy * cam[:, 1] / cam[:, 2] + K.cy
            seen |= (u >= -0.5) & (u <= K.width - 0.5) & (v >= -0.5) & (v <= K.height - 0.5)
        return int((~seen).sum())

    sx, sy = SCANNED_SIZE_M
    assert unseen((sx, sy)) == 0
    assert unseen((sx + 0.03, sy)) > 0 and unseen((sx, sy + 0.03)) > 0
    assert Scenario(workspace_size_m=(sx, sy)).workspace_size_m == (sx, sy)
