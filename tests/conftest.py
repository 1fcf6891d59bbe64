"""Shared fixtures: worlds are expensive (seconds), so build each once per module."""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

import fusebot.sim  # noqa: F401  (selects the MuJoCo GL backend before mujoco loads)
from fusebot.geometry import D415_640x480, Workspace
from fusebot.sim.camera import DepthNoise, WristCamera
from fusebot.sim.layout import handmade_layout
from fusebot.sim.world import SettleTolerance, World

SMALL_WORKSPACE = Workspace.centered(0.6, 0.6)

#: What ``make`` exports, a desktop session or this machine's own shell sets, which a
#: user's plain headless shell has not (without ``PYTHONUNBUFFERED`` a pipe's output is
#: held in a buffer: a reader that left is found only when it is flushed).
NOT_IN_A_PLAIN_SHELL = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY",
                        "PYTHONUNBUFFERED")


#: The test modules that take most of the suite's time, marked ``slow``: they build large
#: worlds, spawn processes or run whole commands (a module outside it may build a small
#: world). ``make test-fast`` leaves them out for the inner loop; ``make test`` runs all.
SLOW_MODULES = frozenset({
    "test_bench", "test_crash_safety", "test_docs", "test_drivers", "test_faults",
    "test_grasp_success", "test_gym_env", "test_hiding", "test_hostile_input", "test_orders",
    "test_plain_shell", "test_policy_episode", "test_rf_channel", "test_rf_streaming",
    "test_rf_tracking", "test_segmentation", "test_tags", "test_world", "test_xray_network",
})


def pytest_collection_modifyitems(items) -> None:
    for item in items:
        if item.module.__name__ in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)


def skip_without(*modules: str, module: bool = False) -> None:
    """Skip this test (``module``: this test module) where an optional extra that provides
    ``modules`` is not installed. Looked up, not imported: pyrealsense2 imports only once
    our driver has loaded libusb (``fusebot.drivers.realsense``)."""
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"needs {', '.join(missing)} (an optional extra, pyproject.toml)",
                    allow_module_level=module)


def plain_env() -> dict[str, str]:
    """This process's environment as a user's plain shell would have it."""
    return {k: v for k, v in os.environ.items() if k not in NOT_IN_A_PLAIN_SHELL}


def build_handmade(
    items, tagged=(), workspace: Workspace = SMALL_WORKSPACE, soft: bool = False
) -> World:
    """A settled world with the given (kind, (x, y)) items dropped in order (``soft``: the
    articulated models of the soft items)."""
    world = World(handmade_layout(items, tagged, soft=soft), workspace, D415_640x480)
    if not world.build_piles(np.random.default_rng(0), SettleTolerance()):
        raise RuntimeError("hand-made scene did not settle")
    return world


@pytest.fixture
def perfect_camera():
    """A factory for noise-free cameras over a world, closed after the test."""
    cams = []

    def make(world: World) -> WristCamera:
        cams.append(WristCamera(world, D415_640x480, DepthNoise(enabled=False)))
        return cams[-1]

    yield make
    for c in cams:
        c.close()


def write_small_scenario(path, target: str = "toy_block", seed: int = 1):
    """A scenario file of one pile of 10 items (2 tagged) in a 60 cm workspace, the target
    in view: worlds that build and search in seconds. Returns ``path``."""
    path.write_text('workspace_size_m = [0.6, 0.6]\npiles = 1\ndistractors = 10\n'
                    f'tagged_distractors = 2\ntarget = "{target}"\n'
                    f'target_visibility = "visible"\nseed = {seed}\n')
    return path
