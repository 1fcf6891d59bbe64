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
on it), after ``max_actions`` grasps, after ``max_consecutive_failures`` empty grasps, or
when the map leaves no room for any target still on the list (:data:`NO_ROOM_LEFT`). A
target grasp that reads empty and leaves the target out of view sent it somewhere: the
wrist looks over the whole workspace, and a target seen there is looked at first.

An order of several targets (each told apart by its color) is searched at once: one map,
whose distribution is the mean of the remaining targets' (an item that covers two is worth
both), the first target that shows is grasped, a target grasp that holds and leaves that
target out of view strikes it off the list, and the search ends when the list is empty,
after ``max_actions`` grasps per target, or after ``max_consecutive_failures`` empty grasps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fusebot.geometry import SCAN_HEIGHT_M, overview_pose, pose_look_down
from fusebot.policy import (
    TARGET_MASK,
    Choice,
    FuseBotPolicy,
    Policy,
    WorkAreaView,
    best_grasp_in,
)
from fusebot.rf import LocalizerConfig
from fusebot.robot import GraspFeedback, Robot
from fusebot.search.belief import SearchBelief
from fusebot.search.records import ActionRecord, EpisodeResult
from fusebot.search.scan import RFVisualMapping, run_scan
from fusebot.search.timed_robot import EpisodeAborted, TimedRobot
from fusebot.search.views import (
    Detectors,
    Perception,
    avoid_failed,
    focus_on_target,
    largest,
    perceive,
    sightings,
    spot,
    target_in_frames,
    workspace_heightmap,
)
from fusebot.task import TagDatabase, TargetDescription, as_order
from fusebot.validation import check_ranges, ranged


@dataclass(frozen=True)
class EpisodeConfig:
    """Limits (paper Sec. VII-C), perception and localization settings.

    ``local_update_half_m`` is the paper's cube around the grasp point (half its edge); the
    update also covers the grasped mask's footprint. A mask within ``touch_m`` of a pinned
    target touches it and may be removed to clear it. ``localizer``: the tags' localization,
    in the scan and when moved tags are localized again.
    """

    max_actions: int = ranged(15, 1, 1000, why="grasps per target")
    max_consecutive_failures: int = ranged(5, 1, 1000, why="grasps")
    voxel_size_m: float = ranged(0.025, 0.002, 0.1, unit="m")
    view_height_m: float = ranged(SCAN_HEIGHT_M, 0.3, 3.0, unit="m", why="a D415's depth range")
    heightmap_cell_m: float = ranged(0.004, 0.001, 0.05, unit="m", why="a view's pixels are "
                                     "about 1 mm on the table")
    local_update_half_m: float = ranged(0.05, 0.005, 0.5, unit="m")
    touch_m: float = ranged(0.01, 0.0, 0.1, unit="m")
    min_target_grasp_quality: float = ranged(0.3, 0.0, 1.0, why="a chance")
    max_looks: int = ranged(3, 0, 100, why="views per grasp")
    failed_grasp_radius_m: float = ranged(0.02, 0.0, 0.5, unit="m")
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)

    def __post_init__(self) -> None:
        check_ranges(self)


#: How any policy clears items off a target that shows but cannot be grasped.
CLEAR_TARGET = FuseBotPolicy()

StepHook = Callable[[int, WorkAreaView, object, RFVisualMapping], None]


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
    cfg, perception, order = config or EpisodeConfig(), perception or Perception(), as_order(target)
    result.believed_retrieved = [False] * len(order)
    robot = TimedRobot(robot)
    searcher_s = robot.searcher_clock()
    try:
        with robot.moving_for("scan"):
            scan = run_scan(robot, rf_loop=policy.uses_rf and getattr(policy, "rf_loop", False))
        belief = SearchBelief.from_scan(scan, robot.workspace, database, order, cfg.voxel_size_m,
                                        cfg.localizer, getattr(policy, "tag_bodies", None),
                                        policy.uses_rf)
        state = _Search(order, {k: perception.detector.for_target(t) for k, t in enumerate(order)})
        state.spotted = target_in_frames(scan.frames, robot.workspace, cfg.heightmap_cell_m,
                                         state.detectors)
        result.failure_reason = _search(robot, belief, state, policy, result, rng, cfg,
                                        perception, on_step)
    except EpisodeAborted as abort:  # the robot failed a call twice: the episode ends
        result.failure_reason = str(abort)
    result.motion_time_s = robot.motion_time_s
    result.motion_parts_s = dict(robot.motion_parts_s)
    result.robot_time_s = robot.robot_time_s
    result.robot_errors = robot.robot_errors
    result.planning_time_s = searcher_s()
    return result


@dataclass
class _Search:
    """What the loop keeps besides its belief.

    Attributes:
        order: the targets, in order.
        detectors: the targets still to find (order index -> its color's detector).
        spotted: (2,) world xy where a frame showed a target, to look at first; or None.
        showing: the view after the last grasp and the target it shows; or None.
        failed: (2,) world xy of the grasps that took nothing.
        failures: empty grasps in a row.
    """

    order: list[TargetDescription]
    detectors: Detectors
    spotted: np.ndarray | None = None
    showing: tuple[WorkAreaView, int] | None = None
    failed: list[np.ndarray] = field(default_factory=list)
    failures: int = 0

    def left(self) -> list[TargetDescription]:
        """The targets still to find."""
        return [self.order[k] for k in self.detectors]


def _search(robot: TimedRobot, belief: SearchBelief, state: _Search, policy: Policy,
            result: EpisodeResult, rng: np.random.Generator, cfg: EpisodeConfig,
            perception: Perception, on_step: StepHook | None) -> str | None:
    """Alg. 1's loop after the scan, filling ``result``: choose, grasp, look again. Returns
    why it stopped short of every target, or None when every one was struck off."""
    max_actions = cfg.max_actions * len(state.order)
    while result.n_actions < max_actions:
        if belief.no_room and state.showing is None and state.spotted is None:
            return NO_ROOM_LEFT  # nowhere left to dig for what is left
        plan_s = robot.searcher_clock()
        with robot.moving_for("looks"):
            view, choice, in_view = _choose(robot, belief, state, policy, rng, cfg, perception)
        step_s = plan_s()
        if choice is None:
            return "nothing graspable at any look point"
        if on_step is not None:
            on_step(result.n_actions, view, choice, belief.mapping)
        with robot.moving_for("grasps"):
            feedback = robot.grasp(choice.command)
        after_s = robot.searcher_clock()
        result.n_actions += 1
        aimed = in_view if choice.kind == "target" else None
        with robot.moving_for("views_after_grasps"):
            seen = _look_after(robot, belief, state, view, choice, aimed, feedback.holding,
                               cfg, perception, result)
        result.actions.append(_action(result.n_actions - 1, choice, feedback, bool(seen),
                                      step_s + after_s(), aimed))
        state.failures = 0 if feedback.holding else state.failures + 1
        if not feedback.holding:
            state.failed.append(np.asarray(choice.command.position_m[:2]))
        if not state.detectors:
            result.believed_success = True  # every target held and gone from view
            return None
        if state.failures >= cfg.max_consecutive_failures:
            return f"{state.failures} consecutive grasps took nothing"
    return f"{max_actions} grasp actions without " + (
        "the target" if len(state.order) == 1 else "every target")


def _choose(robot: TimedRobot, belief: SearchBelief, state: _Search, policy: Policy,
            rng: np.random.Generator, cfg: EpisodeConfig, perception: Perception,
            ) -> tuple[WorkAreaView, Choice | None, int | None]:
    """The next grasp: on the target the view after the last grasp showed, else the
    choice in the first of the policy's look points (the spotted target's first, then the
    workspace's center last) whose view has one; chosen again if the reads heard along
    the looks changed the map. Returns (the view it was chosen in, the choice or None,
    the order index of the target that view shows or None)."""
    choice = view = in_view = None
    if state.showing is not None:  # grasp the target the moment a frame shows it
        view, in_view = state.showing
        view = avoid_failed(view, state.failed, cfg.failed_grasp_radius_m)
        choice = _decide(view, policy, rng, cfg)
    if choice is None:
        looks = policy.looks(belief.maps, rng)
        if state.spotted is not None:  # the scan saw the target: look at it first, once
            looks, state.spotted = [state.spotted, *looks], None
        for look_xy in [*looks[: cfg.max_looks], robot.workspace.center_m[:2]]:
            robot.move_camera(pose_look_down(np.array([*look_xy, cfg.view_height_m])))
            frame = robot.capture()
            belief.add_frame(frame)  # every frame the robot takes is mapped
            hm = workspace_heightmap(frame, robot.workspace, cfg.heightmap_cell_m)
            sighting = spot(hm, state.detectors)
            in_view = None if sighting is None else sighting[0]
            view = avoid_failed(perceive(hm, belief.mapping, perception, sighting), state.failed,
                                cfg.failed_grasp_radius_m)
            choice = _decide(view, policy, rng, cfg)
            if choice is not None:
                break
    if belief.hear(robot.read_rfid()):  # the scene has not changed since the last grasp
        view = dataclasses.replace(view, occupancy=belief.mapping.occupancy)
        choice = _decide(view, policy, rng, cfg)
    return view, choice, in_view


def _look_after(robot: TimedRobot, belief: SearchBelief, state: _Search, view: WorkAreaView,
                choice: Choice, aimed: int | None, held: bool, cfg: EpisodeConfig,
                perception: Perception, result: EpisodeResult) -> dict:
    """Over the grasp point again: the frame and the reads since the grasp update the
    belief where the grasp changed the scene. A grasp of target ``aimed`` that ``held``
    and left it out of view strikes it off; one that left it out of view holding nothing
    sent it somewhere, and the wrist looks over the whole workspace for it. Returns the
    targets the frame shows (order index -> mask)."""
    grasp_xy = np.asarray(choice.command.position_m[:2])
    robot.move_camera(pose_look_down(np.array([*grasp_xy, cfg.view_height_m])))
    after = robot.capture()
    belief.after_grasp(after, *changed_box(view, choice, cfg), robot.read_rfid(), held)
    after_hm = workspace_heightmap(after, robot.workspace, cfg.heightmap_cell_m)
    seen = sightings(after_hm, state.detectors)
    if aimed is not None and held and aimed not in seen:
        result.believed_retrieved[aimed] = True  # holding it, its color gone from view
        del state.detectors[aimed]
    elif aimed is not None and aimed not in seen:  # it fell or was pushed: where to?
        robot.move_camera(overview_pose(robot.workspace))
        wide = robot.capture()
        belief.add_overview(wide)
        state.spotted = target_in_frames([wide], robot.workspace, cfg.heightmap_cell_m,
                                         state.detectors)
    shown = largest({k: m for k, m in seen.items() if k in state.detectors})
    if state.detectors:
        belief.retarget(state.left())
        state.showing = None if shown is None else (
            perceive(after_hm, belief.mapping, perception, shown), shown[0])
    return seen


def _action(index: int, choice: Choice, feedback: GraspFeedback, seen: bool, planning_s: float,
            aimed: int | None) -> ActionRecord:
    """The record of grasp ``index``: the choice, what the gripper read, whether the view
    after it showed a target, the searcher's time on the step."""
    c = choice.command
    return ActionRecord(
        index=index, kind=choice.kind, mask=choice.mask,
        score=choice.score, grasp_quality=choice.grasp_quality, position_m=list(c.position_m),
        yaw_rad=c.yaw_rad, opening_m=c.opening_m, holding=feedback.holding,
        finger_width_m=feedback.finger_width_m, target_visible_after=seen,
        planning_time_s=planning_s, fallback=choice.fallback, target=aimed)


#: Why a search stops that its map says cannot find what is left (:data:`NO_ROOM`).
NO_ROOM_LEFT = ("no target left to find: the unseen space the map leaves unexplained holds "
                "no target still on the list")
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
        return Choice(found[0], TARGET_MASK, 0.0, found[1])
    clearing = CLEAR_TARGET.choose(focus_on_target(view, cfg.touch_m), rng)
    if clearing is not None:
        return clearing
    if found is not None:
        return Choice(found[0], TARGET_MASK, 0.0, found[1], fallback=PINNED_UNTOUCHED)
    return policy.choose(view, rng)


def changed_box(view: WorkAreaView, choice: Choice, cfg: EpisodeConfig,
                ) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lower and upper world corners of what a grasp may have changed, meters: the
    paper's cube around the grasp point, grown to the footprint of the grasped mask (the
    target's, for a target grasp) plus one voxel, from the table to a voxel above its top."""
    c = np.asarray(choice.command.position_m, dtype=float)
    lower, upper = c - cfg.local_update_half_m, c + cfg.local_update_half_m
    cells = view.target_mask if choice.kind == "target" else view.labels == choice.mask
    if choice.mask != 0 and cells is not None and cells.any():
        rows, cols = np.nonzero(cells)
        xy = view.heightmap.xy_m(rows, cols)
        top = float(np.nanmax(view.heightmap.height_m[rows, cols]))
        pad = cfg.voxel_size_m
        lower = np.minimum(lower, [*(xy.min(axis=0) - pad), 0.0])
        upper = np.maximum(upper, [*(xy.max(axis=0) + pad), top + pad])
    return lower, upper
