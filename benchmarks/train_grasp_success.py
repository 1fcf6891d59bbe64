"""Fit the grasp-success model (``fusebot.perception.grasp_success``) to grasps executed in
the simulated world.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/train_grasp_success.py \
        [--worlds 30] [--seed 5] [--steps 4] [--per-step 12] [--workers 2] \
        [--samples FILE.npz] [--out src/fusebot/perception/weights/grasp_success.npz]

Draws ``worlds`` table1 worlds of a development seed (never a reported one). In each, for
``steps`` rounds: a view from 0.6 m over the target, the geometric grasp map and the
segments; the candidates are every segment's best geometric grasp (what a policy would
take) and as many more drawn at random among the segment's graspable cells, ``per-step``
of them at most; each runs on its own copy of the world, and the grasp lifted something
or not (ground truth). The round ends with one candidate that lifted something carried
out on the world itself, so later rounds see piles part-way through a search. The
grasps of the worlds with an odd index are held out: the script fits an L2-regularized
logistic regression on the rest and prints the reliability table on both (per 0.1-wide
bin of predicted chance: grasps, mean prediction, measured rate). ``--samples`` keeps
the executed grasps (and reuses them when the file exists).

The best of a view's candidates looks better than it is, so the chance of the grasps
policies actually choose is calibrated on their own outcomes:

    .venv/bin/python benchmarks/train_grasp_success.py --calibrate EPISODES.jsonl [...]

reads every grasp of those ``fusebot bench`` runs (development seeds only, made with the
model at ``--out`` while it had no calibration), fits the lifted share to the recorded
chance by isotonic regression, reads it at 12 blocks of equal grasps (and at 0 and 1) and
writes those knots into the model at ``--out``, with its reliability table before and
after on those grasps.
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from calibrate_grasps import grasps as executed_grasps
from calibrate_grasps import reliability
from scipy.optimize import isotonic_regression, minimize
from scipy.special import expit, log_expit

import fusebot.sim  # noqa: F401  (GL backend)
from fusebot.bench.suites import SUITES
from fusebot.geometry import pose_look_down
from fusebot.perception import AnalyticGrasps, DepthSegmenter
from fusebot.perception.grasp_success import (
    FEATURES,
    GraspSuccess,
    GraspSuccessModel,
    grasp_features,
)
from fusebot.search.views import workspace_heightmap
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.robot import SimRobot
from fusebot.sim.world import SettleTolerance

GEOMETRY = AnalyticGrasps(learned_success=False)


def world_grasps(seed: int, index: int, steps: int, per_step: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, F) features and (N,) lifted of the grasps executed in one world."""
    rng = np.random.default_rng([seed, index, 7])
    scenario = SUITES["table1"].scenario("untagged", index, seed)
    features, lifted = [], []
    tol = SettleTolerance()
    with SimRobot(scenario) as robot:
        world, ws = robot.generated.world, robot.workspace
        for _ in range(steps):
            robot.move_camera(pose_look_down(np.array([*world.positions_m()[0, :2], 0.6])))
            hm = workspace_heightmap(robot.capture(), ws, 0.004)
            g = GEOMETRY.predict(hm)
            f = grasp_features(hm, g, max(GEOMETRY.openings_m), GEOMETRY.finger_radius_m)
            labels = DepthSegmenter().segment(hm)
            cells = []
            for m in np.unique(labels[labels > 0]):
                rows, cols = np.nonzero((labels == m) & (g.quality > 0))
                if len(rows) == 0:
                    continue
                best = int(np.argmax(g.quality[rows, cols]))
                cells += [(rows[k], cols[k]) for k in {best, int(rng.integers(len(rows)))}]
            rng.shuffle(cells)
            took = []
            for r, c in cells[:per_step]:
                command = g.command_at(hm, r, c)
                outcome = execute_grasp(world.copy(), command, tol)
                features.append(f[r, c])
                lifted.append(bool(outcome.lifted))
                if outcome.lifted:
                    took.append(command)
            if not took or world.removed[0]:
                break
            execute_grasp(world, took[0], tol)
            if world.removed[0]:
                break
    return np.asarray(features, float).reshape(-1, len(FEATURES)), np.asarray(lifted, bool)


def fit(x: np.ndarray, y: np.ndarray, l2: float = 1e-2) -> GraspSuccessModel:
    """L2-regularized logistic regression on standardized features."""
    mean, std = x.mean(axis=0), x.std(axis=0) + 1e-9
    z = (x - mean) / std

    def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
        w, b = theta[:-1], theta[-1]
        s = z @ w + b
        nll = -np.mean(y * log_expit(s) + (1 - y) * log_expit(-s)) + l2 * w @ w
        err = (expit(s) - y) / len(y)
        return nll, np.append(z.T @ err + 2 * l2 * w, err.sum())

    theta = minimize(loss, np.zeros(z.shape[1] + 1), jac=True, method="L-BFGS-B").x
    return GraspSuccessModel(mean, std, theta[:-1], float(theta[-1]))


def calibration(chance: np.ndarray, lifted: np.ndarray, blocks: int = 12) -> GraspSuccess:
    """The isotonic fit of ``lifted`` (N,) on the recorded ``chance`` (N,), read at
    ``blocks`` runs of equally many grasps (their mean chance and mean fit), held flat
    beyond them (knots at 0 with the first block's rate, at 1 with the last's), as an
    isotonic fit extrapolates: below the chosen grasps' range there is nothing to say
    the rate falls further. (A knot at 0 -> 0 had pulled the few low chances down: on a
    fresh run, recorded 0.56 held 0.75 over 44 grasps.)"""
    order = np.argsort(chance, kind="stable")
    q, fit = chance[order], isotonic_regression(lifted[order].astype(float)).x
    runs = [r for r in np.array_split(np.arange(len(q)), blocks) if len(r)]
    knots_q, knots_s = [0.0], [float(fit[runs[0]].mean())]
    for r in runs:
        if q[r].mean() > knots_q[-1] + 1e-6:
            knots_q.append(float(q[r].mean()))
            knots_s.append(float(fit[r].mean()))
    if knots_q[-1] < 1.0:
        knots_q.append(1.0)
        knots_s.append(knots_s[-1])
    return GraspSuccess(tuple(knots_q), tuple(np.maximum.accumulate(knots_s)))


def calibrate(model_path: Path, episodes: list[str]) -> None:
    """Write into the model at ``model_path`` the calibration of the grasps in
    ``episodes``, printing the reliability table before and after."""
    model = GraspSuccessModel.load(model_path)
    if model.calibration != GraspSuccess():
        raise SystemExit(f"--out: {model_path} is calibrated already; calibrate runs of "
                         "the uncalibrated model")
    chance, lifted = executed_grasps(episodes)
    if chance.size == 0:
        raise SystemExit("--calibrate: no grasps in the given files")
    fitted = calibration(chance, lifted)
    print(f"{chance.size} grasps policies chose, {lifted.mean():.2f} lifted")
    for label, p in (("recorded", chance), ("calibrated", fitted(chance))):
        print(f"{label}:")
        print("\n".join(reliability(p, lifted)))
    print("knots:", ", ".join(f"{a:.3f} -> {b:.3f}" for a, b in
                              zip(fitted.quality, fitted.success, strict=True)))
    dataclasses.replace(model, calibration=fitted).save(model_path)
    print(f"wrote {model_path}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", type=int, default=30)
    p.add_argument("--seed", type=int, default=5, help="a development seed of table1")
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--per-step", type=int, default=12)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--samples", type=Path, help="where to keep (or read) the executed grasps")
    p.add_argument("--out", type=Path,
                   default=Path("src/fusebot/perception/weights/grasp_success.npz"))
    p.add_argument("--calibrate", nargs="+", metavar="EPISODES",
                   help="calibrate the model at --out on these runs' grasps instead of fitting")
    args = p.parse_args()
    if args.calibrate:
        calibrate(args.out, args.calibrate)
        return
    if args.samples and args.samples.exists():
        with np.load(args.samples) as f:
            x, y, world = f["x"], f["y"], f["world"]
    else:
        runs = []
        with ProcessPoolExecutor(args.workers) as pool:
            for k, run in enumerate(pool.map(world_grasps, [args.seed] * args.worlds,
                                             range(args.worlds), [args.steps] * args.worlds,
                                             [args.per_step] * args.worlds)):
                runs.append(run)
                print(f"world {k + 1}/{args.worlds}: {len(run[1])} grasps", flush=True)
        x = np.concatenate([r[0] for r in runs])
        y = np.concatenate([r[1] for r in runs])
        world = np.concatenate([np.full(len(r[1]), k) for k, r in enumerate(runs)])
        if args.samples:
            np.savez(args.samples, x=x, y=y, world=world)
    train = world % 2 == 0
    model = fit(x[train], y[train].astype(float))
    print(f"{len(y)} grasps in {args.worlds} worlds (seed {args.seed}), {y.mean():.2f} lifted")
    for name, w in zip(FEATURES, model.weights, strict=True):
        print(f"  {name:14s} {w:+.3f}")
    for label, sel in (("fitted (even worlds)", train), ("held out (odd worlds)", ~train)):
        print(f"{label}: {sel.sum()} grasps")
        print("\n".join(reliability(model.probability(x[sel]), y[sel])))
    model.save(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
