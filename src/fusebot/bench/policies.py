"""The policies a benchmark can run, by name."""

from __future__ import annotations

from collections.abc import Callable

from fusebot.bench.ceiling import TrueTagBodies
from fusebot.bench.informed import InformedPolicy
from fusebot.bench.oracle import OraclePolicy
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
from fusebot.validation import parse_names

#: Policy factories by name; each gets the episode's robot once its world is built (X-Ray
#: reads the target's dimensions from the task; the oracle, the negative-RF ceiling,
#: FuseBot given the tagged items' true bodies, and the informed row, FuseBot given the
#: targets' true voxels, read the world's truth).
POLICIES: dict[str, Callable[[SimRobot], Policy]] = {
    "fusebot": lambda robot: FuseBotPolicy(),
    "xray": lambda robot: XRayPolicy(tuple(robot.target_description().dims_m)),
    "xray-gq": lambda robot: XRayPolicy(tuple(robot.target_description().dims_m),
                                        tau=FuseBotPolicy().tau, name="xray-gq"),
    "xray-learned": lambda robot: XRayPolicy(tuple(robot.target_description().dims_m),
                                             name="xray-learned",
                                             network=load_xray_network()),
    "fusebot-no-rf": lambda robot: FuseBotPolicy(name="fusebot-no-rf", uses_rf=False),
    "fusebot-paper-rf": lambda robot: FuseBotPolicy(name="fusebot-paper-rf",
                                                    tag_bodies=PaperKernels()),
    "fusebot-rf-loop": lambda robot: FuseBotPolicy(name="fusebot-rf-loop", rf_loop=True),
    "fusebot-pile-shares": lambda robot: FuseBotPolicy(
        name="fusebot-pile-shares", tag_bodies=TagBodyKernels(keep_pile_shares=True)),
    "fusebot-rf-ceiling": lambda robot: FuseBotPolicy(
        name="fusebot-rf-ceiling", tag_bodies=TrueTagBodies(robot.generated.world)),
    "fusebot-informed": lambda robot: InformedPolicy(robot.generated.world),
    "expected-payoff": lambda robot: ExpectedPayoffPolicy(),
    "expected-payoff-no-rf": lambda robot: ExpectedPayoffPolicy(name="expected-payoff-no-rf",
                                                                uses_rf=False),
    "naive": lambda robot: NaivePolicy(),
    "largest": lambda robot: LargestFirstPolicy(),
    "random": lambda robot: RandomPolicy(),
    "oracle": lambda robot: OraclePolicy(robot.generated.world),
    "fusebot-in-turn": lambda robot: FuseBotPolicy(name="fusebot-in-turn"),
    "expected-payoff-in-turn": lambda robot: ExpectedPayoffPolicy(
        name="expected-payoff-in-turn"),
}
#: The policies that search an order's targets one after another, each with a scan and a
#: map of its own, as a system that knows one target at a time must (the baseline of
#: searching for all of them at once); on one target they are the policy itself.
IN_TURN = ("fusebot-in-turn", "expected-payoff-in-turn")


def parse_policies(text: str) -> list[str]:
    """Comma-separated policy names, checked (:func:`parse_names`)."""
    return parse_names(text, "policies", POLICIES)
