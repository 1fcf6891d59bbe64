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
                              text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def _version(package: str) -> str | None:
    try:
        return version(package)
    except PackageNotFoundError:
        return None


def configs(config=None) -> dict[str, dict]:
    """Every setting an episode runs with, by the class that holds it: ``config``'s (a
    :class:`~fusebot.bench.config.RunConfig`; default the benchmark's)."""
    from fusebot.bench.config import RunConfig
    from fusebot.sim.world import SettleTolerance

    cfg = config or RunConfig()
    return {"EpisodeConfig": dataclasses.asdict(cfg.episode),
            "LocalizerConfig": dataclasses.asdict(cfg.episode.localizer),
            "ChannelConfig": dataclasses.asdict(cfg.channel),
            "DepthNoise": dataclasses.asdict(cfg.depth_noise),
            "MotionModel": dataclasses.asdict(cfg.motion),
            "Faults": dataclasses.asdict(cfg.faults),
            "SettleTolerance": dataclasses.asdict(SettleTolerance()),
            "ReaderModel": dataclasses.asdict(cfg.reader_preset()),
            "perception": {name: dataclasses.asdict(getattr(cfg, name))
                           for name in ("segmenter", "grasps", "detector")}}


def provenance(config=None) -> dict:
    """A fresh run id, the commit (None outside a git checkout), ``dirty`` (tracked files
    changed since that commit; None when unknown), Python and package versions, and
    :func:`configs` of ``config``."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "run_id": uuid.uuid4().hex[:12],
        "commit": commit or None,
        "dirty": None if status is None or not commit else bool(status),
        "python": platform.python_version(),
        "versions": {p: _version(p) for p in PACKAGES},
        "configs": configs(config),
    }
