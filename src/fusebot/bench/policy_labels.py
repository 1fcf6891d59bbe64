"""How the report names the policies, in its order, and the paper's Table I beside them."""

from __future__ import annotations

#: The paper's Table I (10th, median, 90th percentile, success rate).
PAPER_TABLE1 = {"FuseBot (Untagged)": (2, 3, 6, 0.95), "FuseBot (Tagged)": (2, 2, 5, 0.95),
                "X-Ray": (2, 5, 11, 0.84)}  # fmt: skip
POLICY_LABELS = {"fusebot": "FuseBot", "expected-payoff": "Expected payoff (beyond the paper)",
                 "fusebot-in-turn": "FuseBot, one target after another",
                 "expected-payoff-in-turn": "Expected payoff, one target after another",
                 "fusebot-no-rf": "FuseBot, RF off",
                 "fusebot-paper-rf": "FuseBot, paper's RF kernel",
                 "fusebot-pile-shares": "FuseBot, RF kept within each pile",
                 "fusebot-rf-ceiling": "FuseBot, negative-RF ceiling",
                 "fusebot-informed": "FuseBot, informed (the targets' true voxels)",
                 "expected-payoff-no-rf": "Expected payoff, RF off",
                 "xray": "X-Ray, perfect network",
                 "xray-learned": "X-Ray, learned network",
                 "xray-gq": "X-Ray, perfect network, grasps above tau", "naive": "Naive extraction",
                 "largest": "Largest-first", "random": "Random",
                 "oracle": "Oracle (executed)"}  # fmt: skip


def in_label_order(by_policy: dict) -> list[str]:
    """The policies of ``by_policy`` (policy names, or a dict keyed by them) in
    :data:`POLICY_LABELS`' order, unknown ones last."""
    order = list(POLICY_LABELS)
    return sorted(by_policy, key=lambda p: (order.index(p) if p in order else len(order), p))


def table1_label(policy: str) -> str:
    """How Tables I and II name a policy's row (the paper's names where it has them)."""
    return "FuseBot (Untagged)" if policy == "fusebot" else POLICY_LABELS.get(policy, policy)
