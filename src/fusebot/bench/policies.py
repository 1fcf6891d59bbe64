"""The policies a benchmark can run, by name."""

from __future__ import annotations

from collections.abc import Callable

from fusebot.bench.ceiling import TrueTagBodies
from fusebot.bench.informed import InformedPolicy
from fusebot.bench.oracle import OraclePolicy
from fusebot.bench.policy_names import POLICY_NAMES
from fusebot.mapping import PaperKernels, TagBodyKernels
from fusebot.perception.xray_network import load_xray_network
from fusebot.policy import (
    ExpectedPayoffPolicy,
    FuseBotPolicy,
    LargestFirstPolicy,
    NaivePolicy,
    Policy,
    RandomPolicy,
    XRayPolicy,
)
from fusebot.sim.robot import SimRobot
from fusebot.validation import InputError, parse_names

#: Each policy's factory by name (:data:`~fusebot.bench.policy_names.POLICY_SPECS`): called
#: with its name and the episode's robot once its world is built (X-Ray reads the target's
#: dimensions from the task; the oracle, the negative-RF ceiling, FuseBot given the tagged
#: items' true bodies, and the informed row, FuseBot given the targets' true voxels, read
#: the world's truth).
FACTORIES: dict[str, Callable[[str, SimRobot], Policy]] = {
    "fusebot": lambda name, robot: FuseBotPolicy(name=name),
    "xray": lambda name, robot: XRayPolicy(_dims(robot), name=name),
    "xray-gq": lambda name, robot: XRayPolicy(_dims(robot), tau=FuseBotPolicy().tau, name=name),
    "xray-learned": lambda name, robot: XRayPolicy(_dims(robot), name=name,
                                                   network=load_xray_network()),
    "fusebot-no-rf": lambda name, robot: FuseBotPolicy(name=name, uses_rf=False),
    "fusebot-paper-rf": lambda name, robot: FuseBotPolicy(name=name, tag_bodies=PaperKernels()),
    "fusebot-rf-loop": lambda name, robot: FuseBotPolicy(name=name, rf_loop=True),
    "fusebot-pile-shares": lambda name, robot: FuseBotPolicy(
        name=name, tag_bodies=TagBodyKernels(keep_pile_shares=True)),
    "fusebot-rf-ceiling": lambda name, robot: FuseBotPolicy(
        name=name, tag_bodies=TrueTagBodies(robot.generated.world)),
    "fusebot-informed": lambda name, robot: InformedPolicy(robot.generated.world, name=name),
    "expected-payoff": lambda name, robot: ExpectedPayoffPolicy(name=name),
    "expected-payoff-no-rf": lambda name, robot: ExpectedPayoffPolicy(name=name, uses_rf=False),
    "naive": lambda name, robot: NaivePolicy(name=name),
    "largest": lambda name, robot: LargestFirstPolicy(name=name),
    "random": lambda name, robot: RandomPolicy(name=name),
    "oracle": lambda name, robot: OraclePolicy(robot.generated.world, name=name),
    "fusebot-in-turn": lambda name, robot: FuseBotPolicy(name=name),
    "expected-payoff-in-turn": lambda name, robot: ExpectedPayoffPolicy(name=name),
}
if set(FACTORIES) != set(POLICY_NAMES):  # one table: a policy named is a policy made
    raise ImportError(f"policies without a factory or a spec: "
                      f"{sorted(set(FACTORIES) ^ set(POLICY_NAMES))}")


def make_policy(name: str, robot: SimRobot) -> Policy:
    """The policy ``name`` (of :data:`~fusebot.bench.policy_names.POLICY_NAMES`, or one
    :func:`register_policy` added) for the episode of ``robot``."""
    return FACTORIES[name](name, robot)


def register_policy(name: str, factory: Callable[[SimRobot], Policy]) -> None:
    """Add a policy of your own to this process's benchmark as ``name``: ``factory(robot)``
    makes it for each episode once its world is built (a worker process of ``fusebot
    bench`` is a fresh interpreter and knows only the benchmark's own).

    Raises:
        InputError: ``name`` is one of the benchmark's own policies."""
    if name in POLICY_NAMES:
        raise InputError(f"policy: {name!r} is one of the benchmark's own; name yours otherwise")
    FACTORIES[name] = lambda _, robot: factory(robot)


def _dims(robot: SimRobot) -> tuple[float, float, float]:
    """The first target's box, as the task gives it, meters."""
    return tuple(robot.target_description().dims_m)


def parse_policies(text: str) -> list[str]:
    """Comma-separated policy names, checked (:func:`parse_names`)."""
    return parse_names(text, "policies", POLICY_NAMES)
