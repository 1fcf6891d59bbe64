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
#: Rounds of extra covers over an order's targets (covering one may uncover another).
COVER_ROUNDS = 2


@dataclass
class GeneratedWorld:
    """A settled world that satisfies its scenario, with the camera that verified it.

    Attributes:
        world: the physics.
        camera: the wrist camera (close it when done).
        attempt: which attempt succeeded (0-based); part of what the seed determines.
        visible_fractions: per target of the order, its best visible fraction over the
            scan poses.
    """

    world: World
    camera: WristCamera
    attempt: int
    visible_fractions: tuple[float, ...]

    @property
    def target_visible_fraction(self) -> float:
        """The first target's best visible fraction over the scan poses."""
        return self.visible_fractions[0]

    def fork(self, noise: DepthNoise | None = None) -> GeneratedWorld:
        """A copy of this world with a camera of its own (close it when done); this one is
        left as it is, so it can be forked again for the next policy."""
        world = self.world.copy()
        camera = WristCamera(world, self.camera.intrinsics, noise or self.camera.noise)
        return GeneratedWorld(world, camera, self.attempt, self.visible_fractions)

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
        ScenarioError: no attempt gave settled piles with every target's requested
            visibility; the message names the parameter to change.
    """
    tol = tol or SettleTolerance()
    poses = square_scan_poses(scenario.workspace)
    wanted = [t.visibility for t in scenario.order()]
    unsettled = wrong_view = 0
    seen: list[str] = []
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, attempt]))
        world = World(plan_layout(scenario, rng), scenario.workspace, intrinsics)
        camera = WristCamera(world, intrinsics, noise)
        settled = world.build_piles(rng, tol, partial(_aim_cover, camera))
        fractions = [visible_fraction(camera, poses, t) if settled else 1.0
                     for t in range(len(wanted))]  # fmt: skip
        for _ in range(COVER_ROUNDS if len(wanted) > 1 else 1):
            for t, want in enumerate(wanted):
                if settled and want is Visibility.OCCLUDED:
                    fractions[t] = _cover_more(world, camera, poses, tol, fractions[t], t)
                    settled = bool(np.all(world.on_table()))
            if settled and len(wanted) > 1:  # a later cover may have moved an earlier target
                fractions = [visible_fraction(camera, poses, t) for t in range(len(wanted))]
        if not settled:
            camera.close()
            unsettled += 1
            log.debug("attempt %d: piles did not settle inside the workspace", attempt)
            continue
        views = [target_view(f) for f in fractions]
        if views == wanted:
            attach_tags(world, scenario)
            return GeneratedWorld(world, camera, attempt, tuple(fractions))
        camera.close()
        wrong_view += 1
        seen.append("/".join(f"{f:.2f}" for f in fractions))
        log.debug("attempt %d: targets %s (fractions %s)", attempt,
                  [v.value for v in views], seen[-1])  # fmt: skip
    if wrong_view >= unsettled:
        if scenario.targets is None:
            field, asked, what = "target_visibility", wanted[0].value, "the target was"
        else:
            field, asked, what = "targets", "/".join(v.value for v in wanted), "the targets were"
        raise ScenarioError(
            f"{field}: {what} never {asked!r} in {MAX_ATTEMPTS} attempts (visible fractions "
            f"{', '.join(seen)}); change the visibility, pick a smaller target (rigid items "
            "bury small targets more easily), or add distractors per pile"
        )
    raise ScenarioError(
        f"distractors: the piles did not come to rest inside the workspace in {unsettled} of "
        f"{MAX_ATTEMPTS} attempts; lower distractors or enlarge workspace_size_m"
    )


def _aim_cover(camera: WristCamera, target: int) -> np.ndarray | None:
    """Where an item dropped to hide ``target`` should land, (2,) world xy: what of it
    still shows, or once it is hidden what shows of another target of its pile (targets
    sharing a pile share its covers); None when all of them are hidden."""
    objects = camera.world.objects
    mates = [o.index for o in objects if o.is_target and o.pile == objects[target].pile]
    for t in sorted(mates, key=lambda u: u != target):
        aim = visible_target_xy(camera, index=t)
        if aim is not None:
            return aim
    return None


def _cover_more(
    world: World, camera: WristCamera, poses: list[np.ndarray], tol: SettleTolerance,
    fraction: float, target: int = 0,
) -> float:
    """Lay more items over occluded ``target`` while it still shows, as a person finishing the
    burial would: each time the largest item that shows from above a pile, does not
    already lie on the target and lies too far from it to shield it from the side, taken
    from the target's own pile while it has one and from the other piles after that
    (what lies at hand: a small pile runs out of items to spare), dropped over what of it
    shows (from above or from the scan ``poses``); at most :data:`MAX_EXTRA_COVERS` items,
    each waited for until it lands, then the piles settle (with several targets: no item
    lying on any of them is taken). Returns the target's visible
    fraction from ``poses`` after it (``fraction``, given, before it). No target is laid
    as a cover."""
    pile = world.objects[target].pile
    reach_m = float(np.max(world.objects[target].kind.dims_m)) + SHIELD_M
    targets = {o.index for o in world.objects if o.is_target}
    above_piles = [pose_look_down(np.array([*c, OVERVIEW_HEIGHT_M]))
                   for c in world.layout.centers_m]  # fmt: skip
    for _ in range(MAX_EXTRA_COVERS):
        if target_view(fraction) is Visibility.OCCLUDED:
            break
        aim = visible_target_xy(camera, poses=poses, index=target)
        on_top = set().union(*(np.unique(camera.segmentation(T)).tolist() for T in above_piles))
        pos = world.positions_m()
        far = np.linalg.norm(pos[:, :2] - pos[target, :2], axis=1) > reach_m
        on_table = world.on_table()
        covering = set().union(*(objects_above(world, t) for t in targets))
        free = [i for i in on_top - covering - targets - {-1}
                if on_table[i] and far[i]]  # fmt: skip
        if aim is None or not free:
            break
        world.drop_over(max(free, key=lambda i: (world.objects[i].pile == pile,
                                                 world.objects[i].kind.footprint_area_m2)),
                        aim)  # fmt: skip
        fraction = visible_fraction(camera, poses, target)
        log.debug("extra cover: target %d visible fraction %.3f", target, fraction)
    world.settle(tol)
    return visible_fraction(camera, poses, target)
