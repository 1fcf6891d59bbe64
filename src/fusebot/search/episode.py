"""One mechanical-search episode (paper Alg. 1), talking only to the Robot protocol.

scan -> localize tags -> map -> loop: move over the policy's first look point (over the
target first, if a scan frame showed it), perceive;
if the target shows, grasp it (if it is pinned, clear what lies on or against it); else let
the policy choose a grasp, trying its next look points if nothing in view is graspable;
grasp; look again over the grasp point and update the map where the grasp changed the
scene (the grasped mask's footprint); if that frame shows the target, grasp it next. Every
frame the robot takes goes into the map. The reader keeps reading on every move: tags that
fall silent after a grasp leave the map and tags the grasp may have moved are localized
again (:mod:`fusebot.search.rf_tracking`). A policy that does not use RF gets a map built
without a single RF read; a policy with a ``tag_bodies`` model
(:class:`~fusebot.mapping.TagBodyModel`) gets its tagged items' bodies from it, any other
the default :class:`~fusebot.mapping.TagBodyKernels`. Ends when a grasp of the target
holds something and the target no longer shows (the gripper may have lifted an item lying
on it), after ``max_actions`` grasps, or after ``max_consecutive_failures`` empty grasps.

An order of several targets (each told apart by its color) is searched at once: one map,
whose distribution is the mean of the remaining targets' (an item that covers two is worth
both), the first target that shows is grasped, a target grasp that holds and leaves that
target out of view strikes it off the list, and the search ends when the list is empty,
after ``max_actions`` grasps per target, or after ``max_consecutive_failures`` empty grasps.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import ndimage

from fusebot.geometry import SCAN_HEIGHT_M, Workspace, pose_look_down
from fusebot.perception import (
    AnalyticGrasps,
    ColorDetector,
    DepthSegmenter,
    GraspPredictor,
    HeightMap,
    Segmenter,
    heightmap_from_frame,
)
from fusebot.policy import Choice, FuseBotPolicy, Policy, SearchMaps, WorkAreaView, best_grasp_in
from fusebot.rf import LocalizerConfig, Overburden, TagDatabase
from fusebot.robot import (
    GraspCommand,
    GraspFeedback,
    RFIDReads,
    RGBDFrame,
    Robot,
    RobotError,
    RobotWrapper,
)
from fusebot.search.rf_tracking import TagTracker
from fusebot.search.scan import RFVisualMapping, Scan, grid_volume, map_scan, remap, run_scan
from fusebot.task import TargetDescription, as_order


@dataclass(frozen=True)
class EpisodeConfig:
    """Limits (paper Sec. VII-C), perception and localization settings.

    ``local_update_half_m`` is the paper's cube around the grasp point (half its edge); the
    update also covers the grasped mask's footprint. A mask within ``touch_m`` of a pinned
    target touches it and may be removed to clear it. ``localizer``: the tags' localization,
    in the scan and when moved tags are localized again.
    """

    max_actions: int = 15
    max_consecutive_failures: int = 5
    voxel_size_m: float = 0.025
    view_height_m: float = SCAN_HEIGHT_M
    heightmap_cell_m: float = 0.004
    local_update_half_m: float = 0.05
    touch_m: float = 0.01
    min_target_grasp_quality: float = 0.3
    max_looks: int = 3
    failed_grasp_radius_m: float = 0.02
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)

    def __post_init__(self) -> None:
        for low, names in ((1, ("max_actions", "max_consecutive_failures")),
                           (0, ("touch_m", "max_looks", "failed_grasp_radius_m"))):
            for name in names:
                if getattr(self, name) < low:
                    raise ValueError(f"{name}: must be >= {low}, got {getattr(self, name)}")
        for name in ("voxel_size_m", "view_height_m", "heightmap_cell_m", "local_update_half_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if not 0 <= self.min_target_grasp_quality <= 1:
            raise ValueError(f"min_target_grasp_quality: a chance in [0, 1], got "
                             f"{self.min_target_grasp_quality}")  # fmt: skip


@dataclass
class ActionRecord:
    """One grasp; ``target``, for a target grasp, which target of the order it aimed at
    (0 for a single target). The ground truth is filled in by the benchmark runner: ``lifted``, the
    items the grasp carried off; ``empty_cause``, why it carried none; ``truth``, how the
    grasp went (the simulator's trace of it, items by name). ``planning_time_s`` is the
    searcher's whole step in this machine's seconds: the choice (each look's perception and
    map update, RF tracking, the policy) and the update after the grasp (the changed box,
    the RF map, the next view's perception), not the robot's calls nor ``on_step``."""

    index: int
    kind: str  # "target" or "extract"
    mask: int
    score: float
    grasp_quality: float
    position_m: list[float]
    yaw_rad: float
    opening_m: float
    holding: bool
    finger_width_m: float
    target_visible_after: bool
    planning_time_s: float
    fallback: str | None = None
    target: int | None = None
    lifted: list[str] = field(default_factory=list)
    empty_cause: str | None = None
    truth: dict = field(default_factory=dict)


@dataclass
class EpisodeResult:
    """Serializable record of an episode (``asdict`` gives plain JSON types).

    ``motion_time_s`` is the robot's motion (its clock); ``planning_time_s`` this machine's
    wall time in the searcher's own compute (perception, mapping, localization, policy);
    ``robot_time_s`` the wall time spent waiting inside the robot's calls (on the simulated
    robot: rendering, physics and the RF channel), which planning excludes;
    ``robot_errors`` the calls the robot could not complete (each tried once more);
    ``motion_parts_s`` the motion split by what it was for (:data:`MOTION_PARTS`: the
    scan, the looks over the work areas, the grasps with their trips to the bin, the
    views from over each grasp), summing to ``motion_time_s``. Per target of the order:
    ``believed_retrieved``, whether the searcher struck it off (a grasp of it held and it
    left the view), and ``retrieved``, the truth the benchmark fills in (it is in the bin);
    ``success`` is every target retrieved.
    """

    policy: str
    scenario: str
    seed: int
    success: bool = False
    believed_success: bool = False
    failure_reason: str | None = None
    n_actions: int = 0
    motion_time_s: float = 0.0
    planning_time_s: float = 0.0
    robot_time_s: float = 0.0
    robot_errors: int = 0
    motion_parts_s: dict[str, float] = field(default_factory=dict)
    oracle_actions: int | None = None
    segmentation: str = "depth"
    believed_retrieved: list[bool] = field(default_factory=list)
    retrieved: list[bool] = field(default_factory=list)
    actions: list[ActionRecord] = field(default_factory=list)

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Perception:
    """The work-area perception stack; each part is replaceable. The detector is turned
    to each target of an order in turn (``detector.for_target(target)``)."""

    segmenter: Segmenter = field(default_factory=DepthSegmenter)
    grasps: GraspPredictor = field(default_factory=AnalyticGrasps)
    detector: ColorDetector = field(default_factory=ColorDetector)


class EpisodeAborted(Exception):
    """The robot failed the same call twice: the episode ends with this reason."""


#: What a search's motion is for, in :attr:`EpisodeResult.motion_parts_s`.
MOTION_PARTS = ("scan", "looks", "grasps", "views_after_grasps")


class TimedRobot(RobotWrapper):
    """A :class:`~fusebot.robot.Robot` that counts the wall time spent inside its calls
    (``robot_time_s``), so the searcher's own compute is the rest, and tries a call the
    robot could not complete (:class:`~fusebot.robot.RobotError`) once more before it
    gives up (:class:`EpisodeAborted`); ``robot_errors`` counts them."""

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot)
        self.robot_time_s = 0.0
        self.robot_errors = 0
        self.part = MOTION_PARTS[0]  # what the motion of the next calls is for
        self.motion_parts_s = dict.fromkeys(MOTION_PARTS, 0.0)

    def _timed(self, call, *args):
        t0, moved_s = time.perf_counter(), self.motion_time_s
        try:
            return self._tried_twice(call, *args)
        finally:
            self.robot_time_s += time.perf_counter() - t0
            self.motion_parts_s[self.part] += self.motion_time_s - moved_s

    def _tried_twice(self, call, *args):
        """``call(*args)``, once more after a :class:`~fusebot.robot.RobotError`; a second
        one in a row ends the episode."""
        try:
            return call(*args)
        except RobotError:
            self.robot_errors += 1
        try:
            return call(*args)
        except RobotError as again:
            self.robot_errors += 1
            raise EpisodeAborted(f"robot error, twice in a row: {again}") from again

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        self._timed(super().move_camera, T_world_cam)

    def capture(self) -> RGBDFrame:
        return self._timed(super().capture)

    def read_rfid(self) -> RFIDReads:
        return self._timed(super().read_rfid)

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        return self._timed(super().grasp, command)


#: How any policy clears items off a target that shows but cannot be grasped.
CLEAR_TARGET = FuseBotPolicy()

StepHook = Callable[[int, WorkAreaView, object, RFVisualMapping], None]


#: The order's targets still to find: their detectors, by place in the order.
Detectors = dict[int, ColorDetector]
#: A target in view: (its place in the order, its (H, W) bool mask on the height map).
Sighting = tuple[int, np.ndarray]


def sightings(hm: HeightMap, detectors: Detectors) -> dict[int, np.ndarray]:
    """{place in the order: (H, W) bool mask} of every target still to find that shows on
    ``hm``."""
    return {k: m for k, d in detectors.items() if (m := d.detect(hm)) is not None}


def spot(hm: HeightMap, detectors: Detectors) -> Sighting | None:
    """The target that shows most on ``hm`` (the largest blob), or None."""
    return largest(sightings(hm, detectors))


def largest(seen: dict[int, np.ndarray]) -> Sighting | None:
    """The sighting of the largest mask in ``seen`` (:func:`sightings`), or None."""
    return max(seen.items(), key=lambda f: int(f[1].sum()), default=None)


def perceive(hm: HeightMap, mapping: RFVisualMapping, perception: Perception,
             sighting: Sighting | None) -> WorkAreaView:  # fmt: skip
    """Masks, grasps and the target in view (``sighting``, from :func:`spot`) on a
    work-area height map."""
    return WorkAreaView(hm, perception.segmenter.segment(hm), perception.grasps.predict(hm),
                        None if sighting is None else sighting[1], mapping.occupancy)  # fmt: skip


def run_episode(
    robot: Robot,
    target: TargetDescription | Sequence[TargetDescription],
    database: TagDatabase,
    policy: Policy,
    result: EpisodeResult,
    rng: np.random.Generator,
    config: EpisodeConfig | None = None,
    perception: Perception | None = None,
    on_step: StepHook | None = None,
) -> EpisodeResult:
    """Search for ``target`` (or every target of an order) and fill ``result``; a failed
    search is a result, not an error.

    ``on_step(index, view, choice, mapping)`` is called before every grasp (for pictures).
    """
    cfg = config or EpisodeConfig()
    perception = perception or Perception()
    order = as_order(target)
    detectors = {k: perception.detector.for_target(t) for k, t in enumerate(order)}
    max_actions = cfg.max_actions * len(order)
    result.believed_retrieved = [False] * len(order)
    robot = TimedRobot(robot)

    def left() -> list[TargetDescription]:
        """The targets still to find."""
        return [order[k] for k in detectors]

    t0 = time.perf_counter()

    def searcher_s(since_s: float, robot_since_s: float) -> float:
        """Wall time since ``since_s`` less what the robot's calls took since then."""
        return time.perf_counter() - since_s - (robot.robot_time_s - robot_since_s)

    try:
        robot.part = "scan"
        scan = run_scan(robot, rf_loop=policy.uses_rf)
        if not policy.uses_rf:
            scan = Scan(scan.frames, RFIDReads.empty())
        mapping = map_scan(scan, robot.workspace, database, order, cfg.voxel_size_m,
                           cfg.localizer, getattr(policy, "tag_bodies", None))  # fmt: skip
        tracker = TagTracker(mapping.localization, grid_volume(mapping.occupancy.grid),
                             cfg.localizer)  # fmt: skip
        spotted = target_in_frames(scan.frames, robot.workspace, cfg, detectors)
        failures = 0
        failed: list[np.ndarray] = []  # xy of grasps that took nothing
        showing: tuple[WorkAreaView, int] | None = None  # a look-again view showing a target
        while result.n_actions < max_actions:
            t_plan, robot_plan = time.perf_counter(), robot.robot_time_s
            robot.part = "looks"
            choice = view = in_view = None
            if showing is not None:  # grasp the target the moment a frame shows it
                view, in_view = showing
                view = avoid_failed(view, failed, cfg.failed_grasp_radius_m)
                choice = _decide(view, policy, rng, cfg)
            if choice is None:
                maps = SearchMaps(mapping.occupancy, mapping.visual, mapping.surface)
                looks = policy.looks(maps, rng)
                if spotted is not None:  # the scan saw the target: look at it first, once
                    looks, spotted = [spotted, *looks], None
                for look_xy in [*looks[: cfg.max_looks], robot.workspace.center_m[:2]]:
                    robot.move_camera(pose_look_down(np.array([*look_xy, cfg.view_height_m])))
                    frame = robot.capture()
                    mapping.visual.integrate([frame])  # every frame the robot takes is mapped
                    mapping = remap(mapping, database, left(), frame)
                    hm = workspace_heightmap(frame, robot.workspace, cfg.heightmap_cell_m)
                    sighting = spot(hm, detectors)
                    in_view = None if sighting is None else sighting[0]
                    view = avoid_failed(perceive(hm, mapping, perception, sighting), failed,
                                        cfg.failed_grasp_radius_m)  # fmt: skip
                    choice = _decide(view, policy, rng, cfg)
                    if choice is not None:
                        break
            looks_reads = robot.read_rfid()  # the scene has not changed since the last grasp
            if policy.uses_rf and tracker.observe(looks_reads, Overburden(mapping.surface)):
                mapping = remap(mapping, database, left(), localization=tracker.localization)
                view = dataclasses.replace(view, occupancy=mapping.occupancy)
                choice = _decide(view, policy, rng, cfg)
            step_plan = searcher_s(t_plan, robot_plan)
            if choice is None:
                result.failure_reason = "nothing graspable at any look point"
                break
            if on_step is not None:
                on_step(result.n_actions, view, choice, mapping)
            robot.part = "grasps"
            feedback = robot.grasp(choice.command)
            robot.part = "views_after_grasps"
            t_after, robot_after = time.perf_counter(), robot.robot_time_s
            result.n_actions += 1
            grasp_xy = np.asarray(choice.command.position_m[:2])
            robot.move_camera(pose_look_down(np.array([*grasp_xy, cfg.view_height_m])))
            after = robot.capture()
            changed = changed_box(view, choice, cfg)
            mapping.visual.local_update([after], *changed)
            after_reads = robot.read_rfid()  # heard since the grasp
            if policy.uses_rf:
                tracker.after_grasp(after_reads, *changed, feedback.holding,
                                    Overburden(mapping.surface))  # fmt: skip
            after_hm = workspace_heightmap(after, robot.workspace, cfg.heightmap_cell_m)
            seen = sightings(after_hm, detectors)
            aimed = in_view if choice.mask == -1 else None
            if aimed is not None and feedback.holding and aimed not in seen:
                result.believed_retrieved[aimed] = True  # holding it, its color gone from view
                del detectors[aimed]
            shown = largest({k: m for k, m in seen.items() if k in detectors})
            if detectors:
                mapping = remap(mapping, database, left(), after,
                                tracker.localization if policy.uses_rf else None)  # fmt: skip
                showing = None if shown is None else (
                    perceive(after_hm, mapping, perception, shown), shown[0])
            step_plan += searcher_s(t_after, robot_after)
            c = choice.command
            result.actions.append(ActionRecord(
                result.n_actions - 1, "target" if choice.mask == -1 else "extract", choice.mask,
                choice.score, choice.grasp_quality, list(c.position_m), c.yaw_rad, c.opening_m,
                feedback.holding, feedback.finger_width_m, bool(seen), step_plan,
                choice.fallback, aimed))  # fmt: skip
            failures = 0 if feedback.holding else failures + 1
            if not feedback.holding:
                failed.append(np.asarray(choice.command.position_m[:2]))
            if not detectors:
                result.believed_success = True  # every target held and gone from view
                break
            if failures >= cfg.max_consecutive_failures:
                result.failure_reason = f"{failures} consecutive grasps took nothing"
                break
        else:
            what = "the target" if len(order) == 1 else "every target"
            result.failure_reason = f"{max_actions} grasp actions without {what}"
    except EpisodeAborted as abort:  # the robot failed a call twice: the episode ends
        result.failure_reason = str(abort)
    result.motion_time_s = robot.motion_time_s
    result.motion_parts_s = dict(robot.motion_parts_s)
    result.robot_time_s = robot.robot_time_s
    result.robot_errors = robot.robot_errors
    result.planning_time_s = searcher_s(t0, 0.0)
    return result


#: :attr:`Choice.fallback` when a pinned target has no graspable mask touching it.
PINNED_UNTOUCHED = "pinned target, no graspable mask touches it: grasp it anyway"


def _decide(view: WorkAreaView, policy: Policy, rng, cfg: EpisodeConfig) -> Choice | None:
    """Grasp the target when it shows and can be grasped; if it shows but is pinned, clear
    what lies on or against it by the same rule for every policy (RF-Visual extraction on
    the distribution collapsed onto it, among the masks within ``cfg.touch_m`` of it); with
    no such mask to grasp, the target's best grasp however poor (recorded as a fallback),
    or the policy's choice if it has none; a target that does not show: the policy's."""
    if view.target_mask is None:
        return policy.choose(view, rng)
    found = best_grasp_in(view, view.target_mask)
    if found is not None and found[1] >= cfg.min_target_grasp_quality:
        return Choice(found[0], -1, 0.0, found[1])
    clearing = CLEAR_TARGET.choose(focus_on_target(view, cfg.touch_m), rng)
    if clearing is not None:
        return clearing
    if found is not None:
        return Choice(found[0], -1, 0.0, found[1], fallback=PINNED_UNTOUCHED)
    return policy.choose(view, rng)


def changed_box(view: WorkAreaView, choice: Choice, cfg: EpisodeConfig,
                ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(3,) lower and upper world corners of what a grasp may have changed, meters: the
    paper's cube around the grasp point, grown to the footprint of the grasped mask (the
    target's, for a target grasp) plus one voxel, from the table to a voxel above its top."""
    c = np.asarray(choice.command.position_m, dtype=float)
    lower, upper = c - cfg.local_update_half_m, c + cfg.local_update_half_m
    cells = view.target_mask if choice.mask == -1 else view.labels == choice.mask
    if choice.mask != 0 and cells is not None and cells.any():
        rows, cols = np.nonzero(cells)
        xy = view.heightmap.xy_m(rows, cols)
        top = float(np.nanmax(view.heightmap.height_m[rows, cols]))
        pad = cfg.voxel_size_m
        lower = np.minimum(lower, [*(xy.min(axis=0) - pad), 0.0])
        upper = np.maximum(upper, [*(xy.max(axis=0) + pad), top + pad])
    return lower, upper


def avoid_failed(view: WorkAreaView, failed: list[np.ndarray], radius_m: float) -> WorkAreaView:
    """The view with zero grasp quality within ``radius_m`` of earlier grasps that took
    nothing, so the same failed grasp is not repeated on an unchanged scene (an addition
    to Alg. 1, which is silent on it)."""
    if not failed:
        return view
    hm = view.heightmap
    xy = hm.cell_xy_m()
    near = np.zeros(hm.height_m.shape, dtype=bool)
    for p in failed:
        near |= np.linalg.norm(xy - p, axis=-1) < radius_m
    quality = np.where(near, 0.0, view.grasps.quality).astype(np.float32)
    return dataclasses.replace(view, grasps=dataclasses.replace(view.grasps, quality=quality))


def focus_on_target(view: WorkAreaView, touch_m: float) -> WorkAreaView:
    """The view with the distribution collapsed onto the voxel columns under the visible
    target (uniform below its top), and only the masks within ``touch_m`` of the target
    left (its own segments removed): the masks that score are the ones lying on or against
    it, and no other can be chosen."""
    hm, occ = view.heightmap, view.occupancy
    rows, cols = np.nonzero(view.target_mask)
    idx, inside = occ.grid.indices_from_points(
        np.column_stack([hm.xy_m(rows, cols), np.zeros(len(rows))])
    )
    P = np.zeros_like(occ.probability)
    top = float(np.nanmax(hm.height_m[rows, cols]))
    n_z = max(1, int(np.ceil(top / occ.grid.voxel_size_m)))
    cols_xy = np.unique(idx[inside, :2], axis=0)
    P[cols_xy[:, 0], cols_xy[:, 1], :n_z] = 1.0
    P /= max(P.sum(), 1.0)
    labels = view.labels.copy()
    near = ndimage.binary_dilation(view.target_mask,
                                   iterations=max(1, round(touch_m / hm.cell_m)))  # fmt: skip
    for label in np.unique(labels):
        own = np.mean(view.target_mask[labels == label]) > 0.5
        if label and (own or not near[labels == label].any()):
            labels[labels == label] = 0
    focused = dataclasses.replace(occ, probability=P, unexplained=None)
    return dataclasses.replace(view, labels=labels, occupancy=focused, target_mask=None)


def target_in_frames(frames: Sequence[RGBDFrame], workspace: Workspace, cfg: EpisodeConfig,
                     detectors: Detectors) -> np.ndarray | None:  # fmt: skip
    """(2,) world xy of the largest blob of any target that any of ``frames`` shows, or
    None."""
    best: tuple[int, np.ndarray] | None = None
    for frame in frames:
        hm = workspace_heightmap(frame, workspace, cfg.heightmap_cell_m)
        sighting = spot(hm, detectors)
        mask = None if sighting is None else sighting[1]
        if mask is not None and (best is None or mask.sum() > best[0]):
            rows, cols = np.nonzero(mask)
            best = (int(mask.sum()), hm.xy_m(rows, cols).mean(axis=0))
    return None if best is None else best[1]


#: How far a view's height map reaches beyond where its image corners meet the table, m.
VIEW_MARGIN_M = 0.02


def workspace_heightmap(frame: RGBDFrame, workspace: Workspace, cell_m: float) -> HeightMap:
    """The frame's height map over the part of the workspace footprint it can see: the
    footprint's cell grid (so the cells of every view line up), cut to the box around the
    camera and where its image corners meet the table (every point it sees lies between
    the two, give or take :data:`VIEW_MARGIN_M` of depth noise below the table); the whole
    footprint if a corner's ray never meets the table."""
    lower, upper = (np.asarray(v, float) for v in workspace.footprint_xy_m)
    K, T = frame.intrinsics, frame.T_world_cam
    corners = np.array([[0, 0], [K.width, 0], [0, K.height], [K.width, K.height]], float)
    rays = T[:3, :3] @ np.column_stack([(corners[:, 0] - K.cx) / K.fx,
                                        (corners[:, 1] - K.cy) / K.fy, np.ones(4)]).T
    if np.all(rays[2] < 0):
        hits = T[:2, 3, None] - rays[:2] * T[2, 3] / rays[2]
        seen = np.column_stack([hits, T[:2, 3]])
        low = np.clip(seen.min(axis=1) - VIEW_MARGIN_M, lower, upper)
        lo = lower + np.floor((low - lower) / cell_m) * cell_m
        hi = np.clip(seen.max(axis=1) + VIEW_MARGIN_M, lower, upper)
        if np.all(hi - lo >= cell_m):
            lower, upper = lo, hi
    return heightmap_from_frame(frame, lower, upper, cell_m)
