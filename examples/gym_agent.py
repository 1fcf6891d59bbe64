"""A greedy visual agent on fusebot/MechanicalSearch-v0: grasp a target still on the
table when one shows (each told by its color), else the best grasp in view (no RF, no
map). A starting point for your own policy: swap ``choose`` for your segmentation or grasp
network.

    MUJOCO_GL=egl .venv/bin/python examples/gym_agent.py [--scenario paper-1pile]
        [--episodes 3] [--seed 0]

Prints each episode's return, grasps and success.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import fusebot.envs  # noqa: F401  (registers fusebot/MechanicalSearch-v0)
from fusebot.geometry import CameraIntrinsics
from fusebot.perception import AnalyticGrasps, ColorDetector, heightmap_from_frame
from fusebot.robot import RGBDFrame


def choose(obs: dict, info: dict, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The action (x, y, z, yaw, opening) for observation ``obs``: the best analytic grasp
    on a remaining target that shows (``obs["targets_left"]``, colors in
    ``info["targets"]``), else the best one in view."""
    rgb, depth = obs["rgb"], obs["depth_m"]
    fx, fy, cx, cy = info["intrinsics"]
    intrinsics = CameraIntrinsics(rgb.shape[1], rgb.shape[0], fx, fy, cx, cy)
    frame = RGBDFrame(rgb, np.where(depth > 0, depth, np.nan).astype(np.float32),
                      obs["camera_pose"], intrinsics)
    hm = heightmap_from_frame(frame, low[:2], high[:2])
    grasps = AnalyticGrasps().predict(hm)
    shown = [ColorDetector().for_color(t["color"]).detect(hm)
             for t, left in zip(info["targets"], obs["targets_left"], strict=True) if left]
    target = next((mask for mask in shown if mask is not None), None)
    quality = grasps.quality if target is None else np.where(target, grasps.quality, -1.0)
    row, col = np.unravel_index(int(np.argmax(quality)), quality.shape)
    x, y = hm.xy_m(np.array([row]), np.array([col]))[0]
    z = grasps.grasp_height_m(hm, row, col) if np.isfinite(hm.height_m[row, col]) else 0.0
    yaw, opening = grasps.angle_rad[row, col], grasps.width_m[row, col]
    return np.clip([x, y, z, yaw, opening], low, high).astype(np.float32)


def run(env: gym.Env, episodes: int, seed: int) -> list[dict]:
    """Run ``episodes`` episodes from seeds ``seed``, ``seed + 1``, ...; one summary each."""
    space = env.action_space
    summaries = []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(
                choose(obs, info, space.low, space.high))
            total += reward
            done = terminated or truncated
        summaries.append({"seed": seed + k, "return": total, "grasps": info["n_actions"],
                          "success": info["success"]})
    return summaries


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--scenario", default="paper-1pile", help="bundled name or TOML file")
    parser.add_argument("--episodes", type=int, default=3, help="episodes to run")
    parser.add_argument("--seed", type=int, default=0, help="the first episode's seed")
    args = parser.parse_args()
    env = gym.make("fusebot/MechanicalSearch-v0", scenario=args.scenario)
    for summary in run(env, args.episodes, args.seed):
        print(summary)  # noqa: T201
    env.close()


if __name__ == "__main__":
    main()
