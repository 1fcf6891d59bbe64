"""How the report names the policies, in its order, and the paper's Table I beside them."""

from __future__ import annotations

from fusebot.bench.policy_names import POLICY_LABELS
from fusebot.bench.records import LABEL_MARK, split_row

#: The paper's Table I (10th, median, 90th percentile, success rate).
PAPER_TABLE1 = {"FuseBot (Untagged)": (2, 3, 6, 0.95), "FuseBot (Tagged)": (2, 2, 5, 0.95),
                "X-Ray": (2, 5, 11, 0.84)}


def in_label_order(by_policy: dict) -> list[str]:
    """The rows of ``by_policy`` (rows' names, or a dict keyed by them: a policy, with its
    run's label, :func:`~fusebot.bench.records.row_name`) in :data:`POLICY_LABELS`' order
    of their policies, unknown ones last; a policy's unlabelled row before its labelled."""
    order = list(POLICY_LABELS)

    def rank(row: str) -> tuple:
        policy, label = split_row(row)
        return (order.index(policy) if policy in order else len(order), policy, label or "")

    return sorted(by_policy, key=rank)


def policy_label(row: str) -> str:
    """How the report names a row: its policy's label, and its run's label in brackets."""
    policy, label = split_row(row)
    return POLICY_LABELS.get(policy, policy) + (f" [{label}]" if label else "")


def table1_label(row: str) -> str:
    """How Tables I and II name a row (the paper's names where it has them: an
    unlabelled row of its policy)."""
    policy, label = split_row(row)
    name = "FuseBot (Untagged)" if policy == "fusebot" else POLICY_LABELS.get(policy, policy)
    return name + (f" [{label}]" if label else "")


def peer(row: str, policy: str, rows) -> str:
    """The row of ``policy`` a row is compared with: the one of its own run's label where
    ``rows`` (names, or a dict keyed by them) hold it, else ``policy``'s unlabelled row."""
    label = split_row(row)[1]
    labelled = f"{policy}{LABEL_MARK}{label}"
    return labelled if label and labelled in rows else policy
