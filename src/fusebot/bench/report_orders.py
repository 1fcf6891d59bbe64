"""The ``multi-target`` suite in the report: orders of several targets searched at once,
against the same policy searching them one after another and the executed oracle, and a
picture of one order's search (which target each grasp served)."""

from __future__ import annotations

from pathlib import Path

from fusebot.bench.policy_labels import peer
from fusebot.bench.records import row_name, split_row
from fusebot.bench.summary import PERCENTILES
from fusebot.sim.catalog import TARGET_COLORS

#: The suite this section reports.
ORDERS_SUITE = "multi-target"
#: Its picture of one order's search.
ORDER_FIGURE = "multi_target_order.png"
#: Each policy searching all targets at once, and its one-after-another baseline.
BASELINES = {"fusebot": "fusebot-in-turn", "expected-payoff": "expected-payoff-in-turn"}
ORDERS_HEAD = ("| group | policy | targets retrieved | orders done [95 % CI] | actions 10th / "
               "median / 90th pctl (orders done) | ÷ one after another [95 % CI] (both done) "
               "| ÷ executed oracle, likewise | time ÷ one after another, likewise | "
               "median time: episode / scan (s) | median step (s) | n |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|")


def orders_section(summary: dict, records: list[dict], out: Path) -> list[str]:
    """The suite's table per group and policy, and the picture of the first order of its
    largest group that every policy ran (written to ``out``); nothing without the suite."""
    groups = summary.get(ORDERS_SUITE)
    if not groups:
        return []
    lines = [f"## Several targets in one search (suite `{ORDERS_SUITE}`)", "",
             "An order of K targets in one pile set. A policy searches for all of them at "
             "once (one map, the mean of the remaining targets' distributions) or, as its "
             "`-in-turn` twin, one after another with a scan and a map for each. Actions "
             "count for the whole order; a ratio pairs the worlds both finished.", "",
             ORDERS_HEAD]
    for group in sorted(g for g in groups if g != "all"):
        for policy, stats in sorted(groups[group].items()):
            lines.append(_order_row(group, policy, stats))
    if _plot_order(records, out / ORDER_FIGURE):
        lines += ["", f"![One order's search: the target each grasp served]({ORDER_FIGURE})"]
    return [*lines, ""]


def _order_row(group: str, policy: str, s: dict) -> str:
    """One row's of :data:`ORDERS_HEAD` (a policy, with its run's label if it has one),
    against the rows of its baseline and the oracle of the same label where they ran."""
    base = BASELINES.get(split_row(policy)[0])
    baseline = s["paired"].get(peer(policy, base, s["paired"])) if base else None
    oracle = s["paired"].get(peer(policy, "oracle", s["paired"]))
    lo, hi = s["success_ci95"]
    actions = " / ".join("–" if s[f"actions_p{q}"] is None else f"{s[f'actions_p{q}']:.1f}"
                         for q in PERCENTILES)
    step = "–" if s["step_p50_s"] is None else f"{s['step_p50_s']:.3f}"
    parts = s["motion_parts_p50_s"] or {}
    time = "–" if s["time_p50_s"] is None else f"{s['time_p50_s']:.0f} / {parts['scan']:.0f}"
    return (f"| {group} | {policy} | {s['targets_retrieved']} / {s['targets']} | "
            f"{s['success_rate']:.0%} [{lo:.0%}, {hi:.0%}] | {actions} | "
            f"{ratio_text(baseline)} | {ratio_text(oracle)} | {ratio_text(baseline, 'time')} | "
            f"{time} | {step} | "
            f"{s['n']} |")


def ratio_text(pair: dict | None, what: str = "actions") -> str:
    """A paired ratio of ``what`` (actions or time) with its interval and the worlds it is
    over, as :func:`fusebot.bench.summary.paired_comparison` gives it; a dash without."""
    if pair is None or pair.get(f"{what}_ratio") is None:
        return "–"
    lo, hi = pair[f"{what}_ratio_ci95"]
    return f"{pair[f'{what}_ratio']:.2f} [{lo:.2f}, {hi:.2f}] ({pair['both_solved']})"


def _plot_order(records: list[dict], path: Path) -> bool:
    """Draw one order's search per policy, a square per grasp colored by the target it
    served (its record's ``truth["served"]``: gray for none, the first where it served
    several), hollow where the gripper held nothing, a star on each target grasp; the order is
    the first world of the largest K that every policy ran. False when there is none."""
    runs = [r for r in records if r["suite"] == ORDERS_SUITE and r["error"] is None]
    policies = sorted({row_name(r) for r in runs})
    worlds: dict[tuple, dict[str, dict]] = {}
    for r in runs:
        worlds.setdefault((r["group"], r["index"]), {})[row_name(r)] = r
    full = [k for k, by in worlds.items() if len(by) == len(policies)]
    if not full:
        return False
    key = max(full, key=lambda k: (k[0], -k[1]))
    from fusebot.viz import subplots

    fig, ax = subplots(figsize=(9.0, 1.0 + 0.5 * len(policies)))
    for row, policy in enumerate(policies):
        result = worlds[key][policy]["result"]
        for action in result["actions"]:
            served = action.get("truth", {}).get("served") or []
            color = TARGET_COLORS[served[0]][1][:3] if served else "0.6"  # the world's
            x = action["index"]
            ax.scatter(x, row, s=140, marker="s", edgecolors=color, linewidths=2,
                       facecolors=color if action["holding"] else "none")
            if action["kind"] == "target":
                ax.scatter(x, row, s=40, marker="*", color="black")
    end = max(worlds[key][p]["result"]["n_actions"] for p in policies)
    for row, policy in enumerate(policies):
        targets = worlds[key][policy]["result"].get("retrieved") or [False]
        ax.text(end + 0.2, row, f"{sum(targets)} of {len(targets)} retrieved", va="center",
                fontsize=8)
    ax.set_xlim(-0.7, end + 2.5)
    ax.set_yticks(range(len(policies)), policies)
    ax.set_xlabel("grasp: the color of the target it served (gray: none); hollow: nothing "
                  "held; star: a target grasp")
    ax.set_title(f"{ORDERS_SUITE} {key[0]}, world {key[1]}: which target each grasp served")
    ax.set_ylim(-0.7, len(policies) - 0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True
