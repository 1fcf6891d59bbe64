"""The installed commands from a plain shell on a headless machine: no ``MUJOCO_GL``, no
display, none of what ``make`` exports, whatever module imports MuJoCo first."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import plain_env, write_small_scenario

FUSEBOT = Path(sys.executable).with_name("fusebot")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(FUSEBOT), *args], env=plain_env(), cwd=cwd, capture_output=True,
                          text=True, check=False, timeout=600)


#: Modules that import MuJoCo, or the first of ours a user or a command may import.
FIRST_IMPORTS = ("fusebot.bench.ceiling", "fusebot.bench.runner", "fusebot.bench.episode",
                 "fusebot.sim.world", "fusebot.sim.camera", "fusebot.sim.truth",
                 "fusebot.envs", "fusebot.cli.world")


@pytest.mark.parametrize("module", FIRST_IMPORTS)
def test_the_gl_backend_is_chosen_before_mujoco_loads_whatever_is_imported_first(module):
    probe = (
        "import os, sys\n"
        "class Seen:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'mujoco' and not hasattr(Seen, 'gl'):\n"
        "            Seen.gl = os.environ.get('MUJOCO_GL')\n"
        "sys.meta_path.insert(0, Seen())\n"
        f"import {module}\n"
        "print(getattr(Seen, 'gl', 'never'))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], env=plain_env(), capture_output=True,
                         text=True, check=True).stdout.split()[-1]
    assert out in ("egl", "osmesa", "never"), f"{module} loaded mujoco with MUJOCO_GL={out}"


def test_every_command_renders_from_a_plain_headless_shell(tmp_path):
    scenario = str(write_small_scenario(tmp_path / "small.toml"))
    runs = {
        "demo": run("demo", "--scenario", scenario, "--out", "demo", cwd=tmp_path),
        "bench": run("bench", "--scenarios", scenario, "--episodes", "1", "--policies",
                     "fusebot", "--workers", "1", "--out", "bench", cwd=tmp_path),
        "map": run("map", "--scenario", scenario, "--out", "map", cwd=tmp_path),
    }
    bags = importlib.util.find_spec("rosbags") is not None  # the ros extra
    if bags:
        runs["record"] = run("record", "--scenario", scenario, "--out", "bag", cwd=tmp_path)
    for name, proc in runs.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2000:]}"
        assert "Traceback" not in proc.stderr, name
    assert (tmp_path / "demo" / "episode.json").is_file()
    assert (tmp_path / "bench" / "report.md").is_file()
    assert any((tmp_path / "map").glob("*.png"))
    assert not bags or (tmp_path / "bag" / "metadata.yaml").is_file()


def test_our_pictures_leave_the_callers_matplotlib_backend_as_it_was(tmp_path):
    """A notebook's backend stays its own: drawing a contact sheet, a report's picture and
    the RF bench's does not switch it (fusebot.viz once chose Agg as it was imported)."""
    probe = (
        "import matplotlib, numpy as np\n"
        "matplotlib.use('svg')\n"
        "from pathlib import Path\n"
        "from fusebot.viz import save_contact_sheet\n"
        "from fusebot.bench.report_figures import plot_table1\n"
        f"out = Path({str(tmp_path)!r})\n"
        "images = [np.zeros((4, 4)), np.ones((4, 4))]\n"
        "save_contact_sheet(images, out / 'sheet.png', cmap='viridis')\n"
        "row = {'n': 2, 'success_rate': 0.5, 'success_ci95': [0.1, 0.9], 'actions_p10': 1.0,\n"
        "       'actions_p50': 2.0, 'actions_p90': 3.0, 'actions_penalized_mean': 2.5}\n"
        "plot_table1({'fusebot': row}, out / 'table1.png')\n"
        "print(matplotlib.get_backend())\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], env=plain_env(), capture_output=True,
                          text=True, check=False, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "svg"
    assert (tmp_path / "sheet.png").stat().st_size > 0 and (tmp_path / "table1.png").exists()
