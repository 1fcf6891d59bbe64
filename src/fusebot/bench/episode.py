"""Running one episode in the simulated world and scoring it with ground truth."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fusebot.bench.config import RunConfig
from fusebot.bench.grasp_causes import empty_cause, grasp_truth
from fusebot.bench.policies import POLICIES
from fusebot.robot import GraspCommand, Robot
from fusebot.search.episode import EpisodeResult, StepHook, run_episode
from fusebot.sim.generate import GeneratedWorld
from fusebot.sim.scenario import Scenario
from fusebot.sim.truth import oracle_actions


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
    :data:`~fusebot.bench.policies.POLICIES`), then add the truth: what each
    grasp lifted, whether the target left the table, and the oracle's count.

    ``config``: the world's and the searcher's settings (default: the benchmark's).
    ``truth_hook(robot)`` is called once the world is built (pictures that need truth).
    ``world_time_s``, if given, is filled with the simulator's wall time by part
    (:attr:`SimRobot.world_time_s`). ``wrap_robot(robot)``, if given, is the robot the
    searcher talks to (a recorder around it, say)."""
    cfg = config or RunConfig()
    with cfg.sim_robot(scenario, built) as robot:
        world = robot.generated.world
        searcher = POLICIES[policy](robot)
        result = EpisodeResult(searcher.name, scenario.name, scenario.seed,
                               oracle_actions=oracle_actions(world))  # fmt: skip
        if truth_hook is not None:
            truth_hook(robot)
        rng = np.random.default_rng(np.random.SeedSequence([scenario.seed, 3]))
        searched = robot if wrap_robot is None else wrap_robot(robot)
        run_episode(searched, robot.target_description(), robot.tag_database(), searcher,
                    result, rng, cfg.episode, cfg.perception(), on_step)  # fmt: skip
        for record, outcome in zip(result.actions, robot.outcomes, strict=True):
            record.lifted = [world.objects[i].name for i in outcome.lifted]
            cause = empty_cause(outcome, GraspCommand(tuple(record.position_m), record.yaw_rad,
                                                      record.opening_m))
            record.empty_cause = None if cause is None else cause.value
            record.truth = grasp_truth(outcome, world)
        if world_time_s is not None:
            world_time_s.update(robot.world_time_s)
        result.success = bool(world.removed[0])
        if result.success:
            result.failure_reason = None
        elif result.believed_success:
            result.failure_reason = "grasped something else believing it was the target"
    return result
