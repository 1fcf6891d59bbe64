"""Every policy the benchmark runs: its name, how the report names it, and whether it
searches an order's targets one after another. Imports nothing, so that the command line
lists the names without loading a policy (the factories: :mod:`fusebot.bench.policies`)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class PolicySpec:
    """One policy of the benchmark.

    Attributes:
        name: what ``--policies`` and the records call it.
        label: how the report names it.
        in_turn: it searches an order's targets one after another, each with a scan and a
            map of its own, as a system that knows one target at a time must (the
            baseline of searching for them all at once); on one target it is the policy.
    """

    name: str
    label: str
    in_turn: bool = False


#: In the report's order.
POLICY_SPECS = (
    PolicySpec("fusebot", "FuseBot"),
    PolicySpec("expected-payoff", "Expected payoff (beyond the paper)"),
    PolicySpec("fusebot-in-turn", "FuseBot, one target after another", in_turn=True),
    PolicySpec("expected-payoff-in-turn", "Expected payoff, one target after another",
               in_turn=True),
    PolicySpec("fusebot-no-rf", "FuseBot, RF off"),
    PolicySpec("fusebot-paper-rf", "FuseBot, paper's RF kernel"),
    PolicySpec("fusebot-pile-shares", "FuseBot, RF kept within each pile"),
    PolicySpec("fusebot-rf-loop", "FuseBot, scan with an RF-only loop"),
    PolicySpec("fusebot-rf-ceiling", "FuseBot, negative-RF ceiling"),
    PolicySpec("fusebot-informed", "FuseBot, informed (the targets' true voxels)"),
    PolicySpec("expected-payoff-no-rf", "Expected payoff, RF off"),
    PolicySpec("xray", "X-Ray, perfect network"),
    PolicySpec("xray-learned", "X-Ray, learned network"),
    PolicySpec("xray-gq", "X-Ray, perfect network, grasps above tau"),
    PolicySpec("naive", "Naive extraction"),
    PolicySpec("largest", "Largest-first"),
    PolicySpec("random", "Random"),
    PolicySpec("oracle", "Oracle (executed)"),
)
POLICY_NAMES = tuple(spec.name for spec in POLICY_SPECS)
POLICY_LABELS = {spec.name: spec.label for spec in POLICY_SPECS}
IN_TURN = tuple(spec.name for spec in POLICY_SPECS if spec.in_turn)
