"""Building a scenario's world: plan, drop, settle, verify, retry a bounded number of times."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial

import numpy as np

from fusebot.geometry import CameraIntrinsics, D415_640x480, pose_look_down, square_scan_poses
from fusebot.sim.camera import DepthNoise, WristCamera
from fusebot.sim.layout import plan_layout
from fusebot.sim.scenario import Scenario, ScenarioError, Visibility
from fusebot.sim.tags import attach_tags
from fusebot.sim.truth import objects_above, target_view, visible_fraction, visible_target_xy
from fusebot.sim.world import SettleTolerance, World

log = logging.getLogger(__name__)

#: Attempts (each a fresh layout from the scenario seed) before giving up.
MAX_ATTEMPTS = 16
#: Height of the views from which the items on top of the piles are picked, meters.
OVERVIEW_HEIGHT_M = 0.75
#: Items this far beyond the target's largest dimension do not shield it from the side
#: views, so they may be taken to cover it, meters.
SHIELD_M = 0.08
#: Items at most laid over an occluded target that still shows once its pile is built.
MAX_EXTRA_COVERS = 6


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

    def fork(self, noise: DepthNoise | None = None) -> GeneratedWorld:
        """A copy of this world with a camera of its own (close it when done); this one is
        left as it is, so it can be forked again for the next policy."""
        world = self.world.copy()
        camera = WristCamera(world, self.camera.intrinsics, noise or self.camera.noise)
        return GeneratedWorld(world, camera, self.attempt, self.target_visible_fraction)

    def retagged(self, scenario: Scenario) -> GeneratedWorld:
        """A fork of this world with ``scenario``'s tags instead of its own: the world
        ``generate_world(scenario)`` builds when ``scenario`` differs from this world's only
        in its tags (:func:`~fusebot.sim.tags.world_key`), without building it again.

        Raises:
            ScenarioError: the world cannot hold ``scenario``'s tags."""
        fork = self.fork()
        try:
            attach_tags(fork.world, scenario)
        except ScenarioError:
            fork.camera.close()
            raise
        return fork


def generate_world(
    scenario: Scenario,
    intrinsics: CameraIntrinsics = D415_640x480,
    noise: DepthNoise | None = None,
    tol: SettleTolerance | None = None,
) -> GeneratedWorld:
    """Build the world for ``scenario``; the same scenario always gives the same world, and
    its tags (:func:`~fusebot.sim.tags.attach_tags`, chosen once the piles settled) never
    change it.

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
        settled = world.build_piles(rng, tol, partial(visible_target_xy, camera))
        fraction = visible_fraction(camera, poses) if settled else 1.0
        if settled and scenario.target_visibility is Visibility.OCCLUDED:
            fraction = _cover_more(world, camera, poses, tol, fraction)
            settled = bool(np.all(world.on_table()))
        if not settled:
            camera.close()
            unsettled += 1
            log.debug("attempt %d: piles did not settle inside the workspace", attempt)
            continue
        view = target_view(fraction)
        if view is scenario.target_visibility:
            attach_tags(world, scenario)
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


def _cover_more(
    world: World, camera: WristCamera, poses: list[np.ndarray], tol: SettleTolerance,
    fraction: float,
) -> float:
    """Lay more items over an occluded target that still shows, as a person finishing the
    burial would: each time the largest item that shows from above a pile, does not
    already lie on the target and lies too far from it to shield it from the side, taken
    from the target's own pile while it has one and from the other piles after that
    (what lies at hand: a small pile runs out of items to spare), dropped over what of it
    shows (from above or from the scan ``poses``); at most :data:`MAX_EXTRA_COVERS` items,
    each waited for until it lands, then the piles settle. Returns the target's visible
    fraction from ``poses`` after it (``fraction``, given, before it)."""
    pile = world.objects[0].pile
    reach_m = float(np.max(world.objects[0].kind.dims_m)) + SHIELD_M
    above_piles = [pose_look_down(np.array([*c, OVERVIEW_HEIGHT_M]))
                   for c in world.layout.centers_m]  # fmt: skip
    for _ in range(MAX_EXTRA_COVERS):
        if target_view(fraction) is Visibility.OCCLUDED:
            break
        aim = visible_target_xy(camera, poses=poses)
        on_top = set().union(*(np.unique(camera.segmentation(T)).tolist() for T in above_piles))
        pos = world.positions_m()
        far = np.linalg.norm(pos[:, :2] - pos[0, :2], axis=1) > reach_m
        on_table = world.on_table()
        free = [i for i in on_top - objects_above(world, 0) - {-1, 0}
                if on_table[i] and far[i]]  # fmt: skip
        if aim is None or not free:
            break
        world.drop_over(max(free, key=lambda i: (world.objects[i].pile == pile,
                                                 world.objects[i].kind.footprint_area_m2)),
                        aim)  # fmt: skip
        fraction = visible_fraction(camera, poses)
        log.debug("extra cover: target visible fraction %.3f", fraction)
    world.settle(tol)
    return visible_fraction(camera, poses)
