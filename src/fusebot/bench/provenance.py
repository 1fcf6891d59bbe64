"""Where a benchmark run came from: the code's commit and whether the tree was dirty, the
versions of what computes, and every configuration an episode runs with."""

from __future__ import annotations

import dataclasses
import platform
import subprocess
import uuid
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

#: Distributions whose versions change what an episode computes.
PACKAGES = ("fusebot", "mujoco", "numpy", "scipy", "numba")


def _git(*args: str) -> str | None:
    """Output of ``git args`` in the package's source tree, or None outside a checkout."""
    try:
        done = subprocess.run(["git", *args], cwd=Path(__file__).parent, capture_output=True,
                              text=True, timeout=10, check=True)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def _version(package: str) -> str | None:
    try:
        return version(package)
    except PackageNotFoundError:
        return None


def configs() -> dict[str, dict]:
    """Every setting an episode runs with, at its default, by the class that holds it."""
    from fusebot.rf import LocalizerConfig
    from fusebot.search.episode import EpisodeConfig
    from fusebot.sim.camera import DepthNoise
    from fusebot.sim.motion import MotionModel
    from fusebot.sim.reader import READERS
    from fusebot.sim.rf_channel import ChannelConfig
    from fusebot.sim.world import SettleTolerance

    classes = (EpisodeConfig, LocalizerConfig, ChannelConfig, DepthNoise, MotionModel,
               SettleTolerance)  # fmt: skip
    return {c.__name__: dataclasses.asdict(c()) for c in classes} | {
        "ReaderModel": dataclasses.asdict(READERS["fcc"])}


def provenance() -> dict:
    """A fresh run id, the commit (None outside a git checkout), ``dirty`` (tracked files
    changed since that commit; None when unknown), Python and package versions, and
    :func:`configs`."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "run_id": uuid.uuid4().hex[:12],
        "commit": commit or None,
        "dirty": None if status is None or not commit else bool(status),
        "python": platform.python_version(),
        "versions": {p: _version(p) for p in PACKAGES},
        "configs": configs(),
    }
