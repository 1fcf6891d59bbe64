"""Pictures of one world built rigid and soft, before and after a grasp.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/picture_soft_piles.py
        [--scenario paper-3piles-25] [--seed 0] [--out out/soft-piles.png]

Builds the scenario twice, with ``soft_items`` off and on (each attempt of the
generator draws the same items, colors and drop points for both; the attempt that builds
may differ, and the titles say which), looks at the target's pile from the side (0.5 m
away, 0.4 m up) and from above, takes the grasp of highest analytic quality on that pile
and looks again. One figure: a
row per model, columns side view before, top view before, side view after the grasp.
A second figure (``*-drape.png``) shows a hand-made scene close up, rigid and soft: a
beanie dropped on a toy block, a glove on a small box, a sock across a tape roll.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import fusebot.sim  # noqa: E402, F401  (GL backend)
from fusebot.geometry import (  # noqa: E402
    D415_640x480,
    Workspace,
    pose_look_down,  # noqa: E402
)
from fusebot.perception import AnalyticGrasps  # noqa: E402
from fusebot.robot import GraspCommand  # noqa: E402
from fusebot.search.views import workspace_heightmap  # noqa: E402
from fusebot.sim.camera import WristCamera  # noqa: E402
from fusebot.sim.layout import handmade_layout  # noqa: E402
from fusebot.sim.robot import SimRobot  # noqa: E402
from fusebot.sim.scenario import load_scenario  # noqa: E402
from fusebot.sim.world import SettleTolerance, World  # noqa: E402

#: The close-up scene: (kind, drop point), dropped in this order.
DRAPE_SCENE = [("toy_block", (-0.12, 0.0)), ("beanie", (-0.12, 0.0)),
               ("small_box", (0.06, 0.06)), ("glove", (0.06, 0.06)),
               ("tape_roll", (0.08, -0.12)), ("sock", (0.08, -0.12))]


def look_at(eye_m: np.ndarray, target_m: np.ndarray) -> np.ndarray:
    """(4, 4) T_world_cam of an OpenCV camera at ``eye_m`` looking at ``target_m``."""
    z = (target_m - eye_m) / np.linalg.norm(target_m - eye_m)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = eye_m
    return T


def best_grasp_on_pile(robot: SimRobot, center_m: np.ndarray, radius_m: float) -> GraspCommand:
    """The grasp of highest analytic quality within ``radius_m`` of the pile's center, in
    the view from 0.6 m above it."""
    robot.move_camera(pose_look_down(np.array([*center_m, 0.6])))
    hm = workspace_heightmap(robot.capture(), robot.workspace, 0.004)
    grasps = AnalyticGrasps().predict(hm)
    rows, cols = np.indices(hm.height_m.shape)
    xy = hm.xy_m(rows.ravel(), cols.ravel()).reshape(*rows.shape, 2)
    near = np.linalg.norm(xy - center_m, axis=-1) < radius_m
    r, c = np.unravel_index(np.argmax(np.where(near, grasps.quality, -1.0)), near.shape)
    return grasps.command_at(hm, int(r), int(c))


def drape_figure(path: Path, rng: np.random.Generator) -> None:
    """:data:`DRAPE_SCENE` rigid and soft, seen from the side."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    eye = look_at(np.array([0.0, -0.42, 0.22]), np.array([0.0, 0.0, 0.03]))
    for ax, soft in zip(axes, (False, True), strict=True):
        world = World(handmade_layout(DRAPE_SCENE, soft=soft), Workspace.centered(0.6, 0.6),
                      D415_640x480)
        world.build_piles(rng, SettleTolerance())
        with WristCamera(world, D415_640x480) as camera:
            ax.imshow(camera.rgb(eye, rng))
        ax.set_title("soft" if soft else "rigid")
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=64)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-3piles-25")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="out/soft-piles.png")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.4))
    for row, soft in enumerate((False, True)):
        scenario = load_scenario(args.scenario, seed=args.seed)
        scenario = scenario.model_copy(update={"soft_items": soft})
        with SimRobot(scenario) as robot:
            world, camera = robot.generated.world, robot.generated.camera
            pile = world.objects[0].pile
            center = world.layout.centers_m[pile]
            side = look_at(np.array([*center, 0.0]) + [0.0, -0.5, 0.4],
                           np.array([*center, 0.03]))
            top = pose_look_down(np.array([*center, 0.6]))
            before = camera.rgb(side, rng), camera.rgb(top, rng)
            command = best_grasp_on_pile(robot, center, 1.5 * world.layout.radii_m[pile])
            robot.grasp(command)
            outcome = robot.outcomes[-1]
            after = camera.rgb(side, rng)
        taken = ", ".join(world.objects[i].kind.name for i in outcome.lifted) or "nothing"
        model = f"{'soft' if soft else 'rigid'} (attempt {robot.generated.attempt})"
        for ax, img, title in zip(axes[row], (*before, after),
                                  (f"{model}: side, before", f"{model}: top, before",
                                   f"{model}: side, after the grasp ({taken})"),
                                  strict=True):
            ax.imshow(img)
            ax.set_title(title)
            ax.axis("off")
    fig.suptitle(f"{args.scenario}, seed {args.seed}: the target is red")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=64)
    drape = Path(args.out).with_name(Path(args.out).stem + "-drape.png")
    drape_figure(drape, rng)
    print(f"wrote {args.out} and {drape}")


if __name__ == "__main__":
    main()
