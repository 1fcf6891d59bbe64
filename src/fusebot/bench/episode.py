"""Running one episode in the simulated world and scoring it with ground truth."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fusebot.bench.config import RunConfig
from fusebot.bench.grasp_causes import empty_cause, grasp_truth
from fusebot.bench.policies import make_policy
from fusebot.bench.policy_names import IN_TURN
from fusebot.robot import GraspCommand, Robot
from fusebot.search.episode import StepHook, run_episode
from fusebot.search.records import EpisodeResult
from fusebot.sim.generate import GeneratedWorld
from fusebot.sim.scenario import Scenario
from fusebot.sim.truth import covering_objects, order_oracle_actions


def run_sim_episode(
    scenario: Scenario,
    policy: str,
    config: RunConfig | None = None,
    on_step: StepHook | None = None,
    truth_hook=None,
    built: GeneratedWorld | None = None,
    world_time_s: dict[str, float] | None = None,
    wrap_robot: Callable[[Robot], Robot] | None = None,
) -> EpisodeResult:
    """Build the scenario's world (or search a fork of ``built``, the same world already
    generated), search it with the policy named ``policy`` (a key of
    :data:`~fusebot.bench.policies.FACTORIES`), then add the truth: what each
    grasp lifted (and which targets it served: those it lifted, or lifted an item of what
    covered them as the search began), which targets left the table, and the oracle's
    count for the order.
    A policy of :data:`~fusebot.bench.policy_names.IN_TURN` searches an order's targets one
    after another, each with a scan and a map of its own (a searcher that knows one
    target at a time); its record is the searches' together.

    ``config``: the world's and the searcher's settings (default: the benchmark's).
    ``truth_hook(robot)`` is called once the world is built (pictures that need truth).
    ``world_time_s``, if given, is filled with the simulator's wall time by part
    (:attr:`SimRobot.world_time_s`). ``wrap_robot(robot)``, if given, is the robot the
    searcher talks to (a recorder around it, say)."""
    cfg = config or RunConfig()
    with cfg.sim_robot(scenario, built) as robot:
        world = robot.generated.world
        searcher = make_policy(policy, robot)
        result = EpisodeResult(searcher.name, scenario.name, scenario.seed,
                               oracle_actions=order_oracle_actions(world))
        if truth_hook is not None:
            truth_hook(robot)
        rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, 3]))
        searched = robot if wrap_robot is None else wrap_robot(robot)
        order = robot.target_descriptions()
        covers = [covering_objects(world, t) | {t} for t in world.target_indices]
        result.truth["targets_xy_m"] = world.positions_m()[world.target_indices, :2].tolist()
        for targets in ([[t] for t in order] if policy in IN_TURN else [order]):
            part = run_episode(searched, targets, robot.tag_database(), searcher,
                               EpisodeResult(searcher.name, scenario.name, scenario.seed),
                               rng, cfg.episode, cfg.perception(), on_step)
            add_search(result, part)
        for record, outcome in zip(result.actions, robot.outcomes, strict=True):
            record.lifted = [world.objects[i].name for i in outcome.lifted]
            cause = empty_cause(outcome, GraspCommand(tuple(record.position_m), record.yaw_rad,
                                                      record.opening_m))
            record.empty_cause = None if cause is None else cause.value
            record.truth = grasp_truth(outcome, world)
            record.truth["served"] = [k for k, c in enumerate(covers) if c & set(outcome.lifted)]
        if world_time_s is not None:
            world_time_s.update(robot.world_time_s)
        result.retrieved = [bool(world.removed[t]) for t in world.target_indices]
        result.success = all(result.retrieved)
        if result.success:
            result.failure_reason = None
        elif result.believed_success:
            result.failure_reason = "grasped something else believing it was the target"
    return result


def add_search(result: EpisodeResult, part: EpisodeResult) -> None:
    """Add the search ``part`` (of one or more of the order's targets) to ``result``: its
    grasps (renumbered, their targets by place in the whole order), times, errors and
    beliefs; the first reason a part failed is the result's."""
    offset = len(result.believed_retrieved)
    for action in part.actions:
        action.index += result.n_actions
        action.target = None if action.target is None else action.target + offset
        result.actions.append(action)
    result.n_actions += part.n_actions
    for name in ("motion_time_s", "planning_time_s", "robot_time_s", "robot_errors"):
        setattr(result, name, getattr(result, name) + getattr(part, name))
    for name, seconds in part.motion_parts_s.items():
        result.motion_parts_s[name] = result.motion_parts_s.get(name, 0.0) + seconds
    result.believed_retrieved += part.believed_retrieved
    result.believed_success = all(result.believed_retrieved)
    result.failure_reason = result.failure_reason or part.failure_reason
