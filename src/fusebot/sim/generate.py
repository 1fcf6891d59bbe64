"""Building a scenario's world: plan, drop, settle, verify, retry a bounded number of times."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial

import numpy as np

from fusebot.geometry import CameraIntrinsics, D415_640x480, square_scan_poses
from fusebot.sim.camera import DepthNoise, WristCamera
from fusebot.sim.layout import plan_layout
from fusebot.sim.scenario import Scenario, ScenarioError
from fusebot.sim.truth import target_view, visible_fraction, visible_target_xy
from fusebot.sim.world import SettleTolerance, World

log = logging.getLogger(__name__)

#: Attempts (each a fresh layout from the scenario seed) before giving up.
MAX_ATTEMPTS = 16


@dataclass
class GeneratedWorld:
    """A settled world that satisfies its scenario, with the camera that verified it.

    Attributes:
        world: the physics.
        camera: the wrist camera (close it when done).
        attempt: which attempt succeeded (0-based); part of what the seed determines.
        target_visible_fraction: best visible fraction of the target over the scan poses.
    """

    world: World
    camera: WristCamera
    attempt: int
    target_visible_fraction: float


def generate_world(
    scenario: Scenario,
    intrinsics: CameraIntrinsics = D415_640x480,
    noise: DepthNoise | None = None,
    tol: SettleTolerance | None = None,
) -> GeneratedWorld:
    """Build the world for ``scenario``; the same scenario always gives the same world.

    Raises:
        ScenarioError: no attempt gave settled piles with the requested target visibility;
            the message names the parameter to change.
    """
    tol = tol or SettleTolerance()
    poses = square_scan_poses(scenario.workspace)
    unsettled = wrong_view = 0
    seen: list[str] = []
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, attempt]))
        world = World(plan_layout(scenario, rng), scenario.workspace, intrinsics)
        camera = WristCamera(world, intrinsics, noise)
        if not world.build_piles(rng, tol, partial(visible_target_xy, camera)):
            camera.close()
            unsettled += 1
            log.debug("attempt %d: piles did not settle inside the workspace", attempt)
            continue
        fraction = visible_fraction(camera, poses)
        view = target_view(fraction)
        if view is scenario.target_visibility:
            return GeneratedWorld(world, camera, attempt, fraction)
        camera.close()
        wrong_view += 1
        seen.append(f"{fraction:.2f}")
        log.debug("attempt %d: target %s (fraction %.2f)", attempt, view.value, fraction)
    if wrong_view >= unsettled:
        raise ScenarioError(
            f"target_visibility: the target was never {scenario.target_visibility.value!r} in "
            f"{MAX_ATTEMPTS} attempts (visible fractions {', '.join(seen)}); change "
            "target_visibility, pick a smaller target (rigid items bury small targets more "
            "easily), or add distractors per pile"
        )
    raise ScenarioError(
        f"distractors: the piles did not come to rest inside the workspace in {unsettled} of "
        f"{MAX_ATTEMPTS} attempts; lower distractors or enlarge workspace_size_m"
    )
