"""One FuseBot search on a real rig: an LLRP reader, a RealSense camera, your arm.

    python examples/real_rig.py --rig rig.toml --reader 192.168.1.50 --arm my_arm:UR5eArm \
        --items items.toml --target-dims 0.06,0.06,0.06 [--target-epc E200...] \
        [--camera SERIAL] [--out out/real]

``--arm module:Class`` names your :class:`fusebot.drivers.parts.Arm` (FuseBot ships none:
nothing here could exercise one against a real arm), built with no arguments.
``--items`` lists the tagged items the search may meet, one table each
(:func:`fusebot.task.read_tag_database`):
``[[item]] epc = "E200..."  name = "book"  dims_m = [0.2, 0.15, 0.03]``.
``rig.toml`` is a rig file (:mod:`fusebot.drivers.rig_file`). Writes the episode's record
to ``out/episode.json``; see docs/real-rig.md for the wiring, step by step.
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

import numpy as np

from fusebot.policy import FuseBotPolicy
from fusebot.robot import Robot
from fusebot.search import EpisodeResult, run_episode
from fusebot.task import TagDatabase, TargetDescription, read_tag_database


def search(robot: Robot, target: TargetDescription, database: TagDatabase,
           seed: int = 0) -> EpisodeResult:
    """One FuseBot search for ``target`` with ``robot`` (any Robot: the rig of parts, or the
    world behind the drivers)."""
    result = EpisodeResult("fusebot", "real-rig", seed)
    return run_episode(robot, target, database, FuseBotPolicy(), result,
                       np.random.default_rng(seed))


def main() -> None:
    from fusebot.drivers.llrp import LLRPReader, ReaderSettings
    from fusebot.drivers.parts import PartsRobot
    from fusebot.drivers.realsense import RealSenseCamera
    from fusebot.drivers.rig_file import load_rig

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rig", type=Path, required=True, help="the rig file (TOML)")
    p.add_argument("--reader", required=True, help="the reader's host name or address")
    p.add_argument("--arm", required=True, help="module:Class of your Arm")
    p.add_argument("--items", type=Path, required=True,
                   help="the tagged items the search may meet (TOML, [[item]] tables)")
    p.add_argument("--target-dims", required=True, help="x,y,z in meters")
    p.add_argument("--target-epc", default=None, help="the target's EPC, if it is tagged")
    p.add_argument("--camera", default=None, help="the camera's serial (default: the first)")
    p.add_argument("--out", type=Path, default=Path("out/real"),
                   help="folder for episode.json (default: out/real)")
    args = p.parse_args()
    try:  # every file and argument checked before any hardware is touched
        workspace, calibration = load_rig(args.rig)
        database = read_tag_database(args.items)
        dims = tuple(float(v) for v in args.target_dims.split(","))
        target = TargetDescription(dims, args.target_epc)
    except ValueError as err:  # an InputError, or --target-dims not numbers
        p.error(str(err))
    module, _, name = args.arm.partition(":")
    arm = getattr(importlib.import_module(module), name)()
    with LLRPReader(ReaderSettings(args.reader)) as reader, \
            RealSenseCamera(args.camera) as camera:
        robot = PartsRobot(arm, camera, reader, workspace, calibration)
        result = search(robot, target, database)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "episode.json").write_text(json.dumps(result.to_json(), indent=2))
    done = f"believed retrieved: {result.believed_success} in {result.n_actions} grasps"
    print(f"{done}; wrote {args.out / 'episode.json'}")  # noqa: T201


if __name__ == "__main__":
    main()
