"""Built worlds kept on disk: a world is built once per scenario and version of the world.

An entry's name is a hash of what the build depends on: the scenario (its seed included),
the camera and the settling tolerance, and the version of the world, itself a hash of the
world's source (:data:`WORLD_SOURCES`) and the versions of MuJoCo and NumPy. Change any of
them and the name changes, so no entry is read by another version of the world; nothing is
ever updated in place. A scenario that cannot be built is kept too, as its error (its
attempts can take minutes). A restored world steps bit for bit as the built one does
(:meth:`World.__setstate__`), so a search cannot tell a kept world from a new one.

The folder is safe to delete, whole or in part: a missing or unreadable entry is built
again. Entries are pickles of this package's own classes: keep the folder your own.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import pickle
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np

from fusebot.geometry import CameraIntrinsics, D415_640x480
from fusebot.sim.camera import DepthNoise, WristCamera
from fusebot.sim.generate import GeneratedWorld, generate_world
from fusebot.sim.scenario import Scenario, ScenarioError
from fusebot.sim.world import SettleTolerance

log = logging.getLogger(__name__)

#: The source a world's build runs, relative to the ``fusebot`` package (folders whole).
WORLD_SOURCES = ("sim", "geometry", "validation.py", "robot.py")
#: The environment variable that names a cache folder for every world a run builds.
WORLD_CACHE_ENV = "FUSEBOT_WORLD_CACHE"


@cache
def world_version() -> str:
    """A hash of :data:`WORLD_SOURCES`' bytes and the versions of MuJoCo and NumPy."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(f"mujoco {mujoco.__version__} numpy {np.__version__}".encode())
    for source in WORLD_SOURCES:
        path = root / source
        files = sorted(path.rglob("*")) if path.is_dir() else [path]
        for file in files:
            if file.is_file() and file.suffix in (".py", ".toml", ".xml"):
                digest.update(str(file.relative_to(root)).encode() + file.read_bytes())
    return digest.hexdigest()


@dataclass(frozen=True)
class WorldCache:
    """Worlds built in ``folder``, one file per scenario and version of the world."""

    folder: Path

    @classmethod
    def from_environment(cls) -> WorldCache | None:
        """The cache :data:`WORLD_CACHE_ENV` names, or None when it is unset or empty."""
        folder = os.environ.get(WORLD_CACHE_ENV, "")
        return cls(Path(folder)) if folder else None

    def path(self, scenario: Scenario, intrinsics: CameraIntrinsics,
             tol: SettleTolerance) -> Path:
        """The entry of ``scenario``'s world built with ``intrinsics`` and ``tol``."""
        what = f"{world_version()} {scenario.model_dump_json()} {intrinsics!r} {tol!r}"
        return self.folder / f"{hashlib.sha256(what.encode()).hexdigest()[:32]}.pickle"

    def generate(
        self,
        scenario: Scenario,
        intrinsics: CameraIntrinsics = D415_640x480,
        noise: DepthNoise | None = None,
        tol: SettleTolerance | None = None,
    ) -> GeneratedWorld:
        """:func:`~fusebot.sim.generate.generate_world`'s world, kept from an earlier build
        when there is one (the camera's ``noise`` does not change a build).

        Raises:
            ScenarioError: the scenario cannot be built (now or when it was first tried).
        """
        tol = tol or SettleTolerance()
        path = self.path(scenario, intrinsics, tol)
        kept = self._read(path)
        if kept is None:
            try:
                built = generate_world(scenario, intrinsics, noise, tol)
            except ScenarioError as err:
                self._write(path, {"error": str(err)})
                raise
            self._write(path, {"world": built.world, "attempt": built.attempt,
                               "visible_fractions": built.visible_fractions,
                               "hidden_fractions": built.hidden_fractions})
            return built
        if "error" in kept:
            raise ScenarioError(kept["error"])
        world = kept.pop("world")
        return GeneratedWorld(world, WristCamera(world, intrinsics, noise), **kept)

    def _read(self, path: Path) -> dict | None:
        """The entry at ``path``, or None when there is none or it cannot be read."""
        try:
            with path.open("rb") as file:
                return pickle.load(file)
        except FileNotFoundError:
            return None
        except Exception as err:  # a torn or foreign file: build again, and replace it
            log.warning("world cache: %s unreadable (%s), building it again", path, err)
            return None

    def _write(self, path: Path, entry: dict) -> None:
        """Keep ``entry`` at ``path``, whole or not at all (written aside, then renamed); a
        folder that cannot take it costs the next run a build, not this one its world."""
        part = path.with_suffix(f".{os.getpid()}.part")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            part.write_bytes(pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL))
            os.replace(part, path)
        except OSError as err:
            log.warning("world cache: cannot keep %s (%s); the world is not kept", path, err)
            with contextlib.suppress(OSError):  # nothing half-written left behind
                part.unlink()


def build_world(
    scenario: Scenario,
    intrinsics: CameraIntrinsics = D415_640x480,
    noise: DepthNoise | None = None,
    tol: SettleTolerance | None = None,
) -> GeneratedWorld:
    """:func:`~fusebot.sim.generate.generate_world`'s world, through the cache that
    :data:`WORLD_CACHE_ENV` names when it names one.

    Raises:
        ScenarioError: the scenario cannot be built."""
    kept = WorldCache.from_environment()
    if kept is None:
        return generate_world(scenario, intrinsics, noise, tol)
    return kept.generate(scenario, intrinsics, noise, tol)
