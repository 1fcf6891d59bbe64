"""Building a scenario's world: plan, drop, settle, verify, retry a bounded number of times."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from functools import partial

import numpy as np

from fusebot.geometry import CameraIntrinsics, D415_640x480, pose_look_down, square_scan_poses
from fusebot.sim.camera import DepthNoise, WristCamera
from fusebot.sim.layout import plan_layout
from fusebot.sim.scenario import Scenario, ScenarioError, Visibility
from fusebot.sim.tags import attach_tags
from fusebot.sim.truth import (
    alone_pixels,
    objects_above,
    shown_xy,
    target_view,
    visible_fractions,
    visible_target_xy,
)
from fusebot.sim.world import SettleTolerance, World

log = logging.getLogger(__name__)

#: Attempts (each a fresh layout from the scenario seed) before giving up.
MAX_ATTEMPTS = 16
#: Height of the views from which the items on top of the piles are picked, meters.
OVERVIEW_HEIGHT_M = 0.75
#: Items this far beyond the target's largest dimension do not shield it from the side
#: views, so they may be taken to cover it, meters.
SHIELD_M = 0.08
#: Items at most laid over a hidden item that still shows once its pile is built.
MAX_EXTRA_COVERS = 6
#: Rounds of extra covers over the hidden items (covering one may uncover another).
COVER_ROUNDS = 3
#: Simulated time an extra cover is given to come to rest, s.
COVER_SETTLE_S = 2.0


@dataclass
class GeneratedWorld:
    """A settled world that satisfies its scenario, with the camera that verified it.

    Attributes:
        world: the physics.
        camera: the wrist camera (close it when done).
        attempt: which attempt succeeded (0-based); part of what the seed determines.
        visible_fractions: per target of the order, its best visible fraction over the
            scan poses.
        hidden_fractions: every item the piles were built to hide (its index: its best
            visible fraction over the scan poses); the occluded targets are among them.
    """

    world: World
    camera: WristCamera
    attempt: int
    visible_fractions: tuple[float, ...]
    hidden_fractions: dict[int, float]

    @property
    def target_visible_fraction(self) -> float:
        """The first target's best visible fraction over the scan poses."""
        return self.visible_fractions[0]

    def fork(self, noise: DepthNoise | None = None) -> GeneratedWorld:
        """A copy of this world with a camera of its own (close it when done); this one is
        left as it is, so it can be forked again for the next policy."""
        world = self.world.copy()
        camera = WristCamera(world, self.camera.intrinsics, noise or self.camera.noise)
        return GeneratedWorld(world, camera, self.attempt, self.visible_fractions,
                              self.hidden_fractions)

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
        hidden = [o.index for o in world.objects if o.hidden]
        settled = world.build_piles(rng, tol, partial(_aim_cover, camera))
        settled = settled and _hide_more(world, camera, poses, tol, hidden, rng)
        if not settled:
            camera.close()
            unsettled += 1
            log.debug("attempt %d: piles did not settle inside the workspace", attempt)
            continue
        fractions = visible_fractions(camera, poses, range(len(wanted)))
        views = [target_view(f) for f in fractions]
        if views == wanted:
            attach_tags(world, scenario)
            hidden_fractions = visible_fractions(camera, poses, hidden)
            return GeneratedWorld(world, camera, attempt, tuple(float(f) for f in fractions),
                                  dict(zip(hidden, hidden_fractions.tolist(), strict=True)))
        camera.close()
        wrong_view += 1
        seen.append("/".join(f"{f:.2f}" for f in fractions))
        log.debug("attempt %d: targets %s (fractions %s)", attempt,
                  [v.value for v in views], seen[-1])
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


def _aim_cover(camera: WristCamera, item: int) -> np.ndarray | None:
    """Where an item dropped to hide the hidden item ``item`` should land, (2,) world xy:
    what of it still shows, or once it is hidden what shows of another hidden item of its
    pile (the hidden items of a pile share its covers); None when all of them are hidden."""
    objects = camera.world.objects
    mates = [o.index for o in objects if o.hidden and o.pile == objects[item].pile]
    for other in sorted(mates, key=lambda u: u != item):
        aim = visible_target_xy(camera, index=other)
        if aim is not None:
            return aim
    return None


def _hide_more(
    world: World, camera: WristCamera, poses: list[np.ndarray], tol: SettleTolerance,
    hidden: list[int], rng: np.random.Generator,
) -> bool:
    """Finish hiding: for up to :data:`COVER_ROUNDS` rounds, lay more items over each of
    the ``hidden`` items that still shows from the scan ``poses`` (:func:`_cover_more`,
    in random order; covering one may uncover another), then let the piles settle
    (:meth:`World.settle_inside`). Returns whether every item lies inside the workspace."""
    inside = True
    for _ in range(COVER_ROUNDS):
        fractions = visible_fractions(camera, poses, hidden)
        showing = [h for h, f in zip(hidden, fractions, strict=True)
                   if target_view(f) is not Visibility.OCCLUDED]
        if not showing:
            break
        for item in rng.permutation(showing):
            _cover_more(world, camera, poses, int(item), hidden, tol)
        inside = world.settle_inside(rng, tol)
    return inside


def _cover_more(world: World, camera: WristCamera, poses: list[np.ndarray], item: int,
                hidden: list[int], tol: SettleTolerance) -> None:
    """Lay more items over the hidden ``item`` while it still shows, as a person finishing
    the burial would: each time the largest item that shows from above a pile, lies on
    no hidden item, is no hidden item itself and lies too far from ``item`` to shield it
    from the side, taken from its own pile while it has one and from the other piles
    after that (what lies at hand: a small pile runs out of items to spare), dropped over
    what of it shows (from above or from the scan ``poses``); at most
    :data:`MAX_EXTRA_COVERS` items, each waited for until it is at rest (for at most
    :data:`COVER_SETTLE_S`) before what still shows is looked at again: a cover that
    slides off on its way to rest has not hidden anything."""
    pile = world.objects[item].pile
    reach_m = float(np.max(world.objects[item].kind.dims_m)) + SHIELD_M
    above_piles = [pose_look_down(np.array([*c, OVERVIEW_HEIGHT_M]))
                   for c in world.layout.centers_m]
    alone = alone_pixels(camera, poses, item)  # its pose barely moves as covers land
    above = pose_look_down(np.array([*world.positions_m()[item, :2], OVERVIEW_HEIGHT_M]))
    for _ in range(MAX_EXTRA_COVERS):
        views = [(T, camera.segmentation(T)) for T in [*poses, above]]
        seen = max(np.count_nonzero(seg == item) for _, seg in views[:-1])
        if not alone or target_view(seen / alone) is Visibility.OCCLUDED:
            break
        aim = shown_xy(camera, views, item)
        on_top = set().union(*(np.unique(camera.segmentation(T)).tolist() for T in above_piles))
        pos = world.positions_m()
        far = np.linalg.norm(pos[:, :2] - pos[item, :2], axis=1) > reach_m
        on_table = world.on_table()
        covering = set().union(*(objects_above(world, h) for h in hidden))
        free = [i for i in on_top - covering - set(hidden) - {-1}
                if on_table[i] and far[i]]
        if aim is None or not free:
            break
        cover = max(free, key=lambda i: (world.objects[i].pile == pile,
                                         world.objects[i].kind.footprint_area_m2))
        world.drop_over(cover, aim)
        world.wait_at_rest(cover, dataclasses.replace(tol, max_time_s=COVER_SETTLE_S))
        log.debug("extra cover over hidden item %d", item)
