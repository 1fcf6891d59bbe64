"""Write the sample reader logs the tests read: three tagged items apart on the table,
scanned by the world's FCC reader as an Impinj reader and a 50 Hz arm pose log record it.

    MUJOCO_GL=egl .venv/bin/python tests/data/make_reader_log.py

Two scans of the same scene: ``square``, the antenna round a 0.6 m square 0.6 m above the
table, then round a 0.8 m one at 0.35 m, at 0.25 m/s, pausing 0.25 s at each corner; and
``line``, the antenna along one straight 0.8 m line 0.35 m above the table over the
middle, there and back twice at 0.1 m/s. Writes ``reader_log_reads.csv`` and
``reader_log_line_reads.csv`` (LLRP units), their pose logs ``reader_log_poses.csv`` and
``reader_log_line_poses.csv``, and ``reader_log_truth.json`` (each tag's true position, m)
beside this file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.adapters import READER_UNITS, write_pose_log, write_reader_log
from fusebot.geometry import D415_640x480, Workspace
from fusebot.robot import RFIDReads
from fusebot.sim.layout import handmade_layout
from fusebot.sim.reader import READERS, slots_along
from fusebot.sim.rf_channel import ChannelConfig, RFChannel, tag_pose_m
from fusebot.sim.world import SettleTolerance, World

HERE = Path(__file__).parent
POSE_LOG_HZ = 50.0
PAUSE_S = 0.5
LINE = np.array([[-0.4, 0.0, 0.35], [0.4, 0.0, 0.35]])
#: scan name -> (file name prefix, antenna path's waypoints (W, 3), speed m/s)
SCANS = {"square": ("reader_log", None, 0.25), "line": ("reader_log_line", LINE, 0.1)}


def corners(half: float, z: float) -> np.ndarray:
    c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * half
    return np.column_stack([c, np.full(5, z)])


def main() -> None:
    items = [("toy_block", (-0.15, -0.1)), ("sponge", (0.12, -0.12)), ("small_box", (0.0, 0.15))]
    world = World(handmade_layout(items, tagged=(0, 1, 2)), Workspace.centered(0.6, 0.6),
                  D415_640x480)
    if not world.build_piles(np.random.default_rng(0), SettleTolerance()):
        raise RuntimeError("the scene did not settle")
    for seed, (prefix, path, speed) in enumerate(SCANS.values(), start=11):
        if path is None:
            path = np.concatenate([corners(0.3, 0.6), corners(0.4, 0.35)])
        else:
            path = np.concatenate([path, path[::-1], path, path[::-1]])
        write_logs(world, path, speed, np.random.default_rng(seed), prefix)
    truth = {world.objects[i].tag.epc: tag_pose_m(world, i)[0].tolist() for i in range(3)}
    (HERE / "reader_log_truth.json").write_text(json.dumps(truth, indent=2))


def write_logs(world: World, path: np.ndarray, speed_m_s: float, rng: np.random.Generator,
               prefix: str) -> None:
    """The reads and pose logs of the antenna along (W, 3) ``path`` at ``speed_m_s``."""
    fcc = READERS["fcc"]
    channel = RFChannel(world, ChannelConfig(), rng, fcc)
    batches, track, t = [], [], 0.0
    for start, end in zip(path[:-1], path[1:], strict=True):
        travel = float(np.linalg.norm(end - start)) / speed_m_s
        slots = slots_along(fcc, start, end, t, travel, PAUSE_S)
        batches.append(channel.reads(slots, np.tile([0.0, 1.0, 0.0], (len(slots.time_s), 1))))
        track += [(t, start), (t + PAUSE_S / 2, start), (t + PAUSE_S / 2 + travel, end)]
        t += travel + PAUSE_S
    track.append((t, path[-1]))
    times, points = np.array([s for s, _ in track]), np.array([p for _, p in track])
    log_times = np.arange(0.0, t, 1 / POSE_LOG_HZ)
    poses = np.column_stack([np.interp(log_times, times, points[:, i]) for i in range(3)])
    reads = RFIDReads.concatenate(batches)
    write_reader_log(reads.select(np.arange(len(reads)) % 4 == 0), HERE / f"{prefix}_reads.csv",
                     READER_UNITS["impinj"])
    write_pose_log(log_times, poses, HERE / f"{prefix}_poses.csv")


if __name__ == "__main__":
    main()
