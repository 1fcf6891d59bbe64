"""The report's pictures: Table I at a glance, and each suite's groups, paired and not."""

from __future__ import annotations

from pathlib import Path

from fusebot.bench.policy_labels import PAPER_TABLE1, in_label_order, policy_label, table1_label
from fusebot.bench.records import split_row
from fusebot.bench.suites import SUITES

#: Medians the paper's text gives for Fig. 6b and 6c (FuseBot; X-Ray over all scenarios).
PAPER_FIG6_MEDIANS = {
    "num-tags": {"fusebot": {"0": 4, "6-9": 2}, "xray": 7},
    "tag-distance": {"fusebot": {"other_piles": 2, "opposite": 3, "touching": 3}, "xray": 7},
}
COLORS = {"fusebot": "tab:green", "expected-payoff": "tab:red", "fusebot-no-rf": "tab:olive",
          "fusebot-paper-rf": "tab:brown", "fusebot-rf-ceiling": "lime",
          "fusebot-pile-shares": "darkgreen", "fusebot-informed": "gold",
          "expected-payoff-no-rf": "salmon",
          "xray": "tab:blue", "xray-learned": "navy", "xray-gq": "tab:cyan",
          "naive": "tab:orange", "largest": "tab:purple",
          "random": "tab:gray", "oracle": "black"}


def _color(row: str) -> str:
    """A row's color: its policy's (a labelled row's too)."""
    return COLORS.get(split_row(row)[0], "tab:red")


def plot_table1(by_policy: dict, path: Path) -> None:
    """Table I at a glance: each policy's success rate with its Wilson interval (left) and
    its actions over successes, 10th-50th-90th percentile, beside the failure-penalized
    mean (right); the paper's values as crosses."""
    from fusebot.viz import subplots

    policies = in_label_order(by_policy)
    fig, (left, right) = subplots(1, 2, figsize=(9, 3.4))
    for i, policy in enumerate(policies):
        s, color = by_policy[policy], _color(policy)
        lo, hi = s["success_ci95"]
        rate = s["success_rate"]
        # Wilson's bound of 10 in 10 is 1 less a rounding: never a negative error bar
        left.bar(i, rate, color=color, yerr=[[max(rate - lo, 0.0)], [max(hi - rate, 0.0)]],
                 capsize=4)
        if s["actions_p50"] is not None:
            right.errorbar(i - 0.1, s["actions_p50"], fmt="o", color=color, capsize=4,
                           yerr=[[s["actions_p50"] - s["actions_p10"]],
                                 [s["actions_p90"] - s["actions_p50"]]])
        right.plot(i + 0.1, s["actions_penalized_mean"], "s", color=color, mfc="none")
        paper = PAPER_TABLE1.get(table1_label(policy))
        if paper is not None:
            left.plot(i, paper[3], "kx", ms=8)
            right.plot(i - 0.1, paper[1], "kx", ms=8)
    for ax in (left, right):
        _name_ticks(ax, policies, slant=True)
    left.set_ylim(0, 1)
    left.set_ylabel("success rate (95 % CI)")
    right.set_ylabel("grasp actions")
    right.set_title("median, 10th-90th (dot); failures as the limit, mean (square)",
                    fontsize=8)
    left.set_title(f"table1, {by_policy[policies[0]]['n']} scenarios; x: paper", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_paired(by_group: dict, suite: str, path: Path) -> bool:
    """A paired suite's policies, each against itself in the suite's first group on the
    same worlds: total actions over the first group's on the worlds both solved, with the
    bootstrap 95 % interval, per group. Returns whether there was anything to draw."""
    groups = [g for g in SUITES[suite].groups[1:] if g in by_group] if suite in SUITES else []
    policies = in_label_order({p for g in groups for p, s in by_group[g].items()
                                if s.get("vs_first_group", {}).get("actions_ratio")})
    if not policies:
        return False
    from fusebot.viz import subplots

    width = 0.8 / len(policies)
    fig, ax = subplots(figsize=(8.4, 3.6))
    for k, policy in enumerate(policies):
        for i, g in enumerate(groups):
            pair = by_group[g].get(policy, {}).get("vs_first_group")
            if not pair or pair["actions_ratio"] is None:
                continue
            lo, hi = pair["actions_ratio_ci95"]
            x = i + (k - (len(policies) - 1) / 2) * width
            ax.errorbar(x, pair["actions_ratio"], yerr=[[pair["actions_ratio"] - lo],
                        [hi - pair["actions_ratio"]]], fmt="o", capsize=3,
                        color=_color(policy),
                        label=policy_label(policy) if i == 0 else None)
    _save_ratios(fig, ax, groups, f"actions ÷ the same worlds at {SUITES[suite].groups[0]}",
                 f"{suite}, paired: each policy against itself in the first group "
                 "(both solved; 95 % bootstrap)", path)
    return True


def _save_ratios(fig, ax, names: list[str], ylabel: str, title: str, path: Path) -> None:
    """Finish a picture of ratios at ``names`` (a line at 1, the names as ticks, the
    legend beside) and write it to ``path``."""
    ax.axhline(1.0, color="k", lw=0.8)
    _name_ticks(ax, names, slant=len(names) > 4)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1))
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_search_room(cells: dict[str, dict], rows: list[str], reference: str,
                     path: Path) -> bool:
    """Each of ``rows`` against ``reference`` (the informed row) on the worlds both solved,
    per cell of ``cells`` ({"suite" or "suite/group": {policy: statistics}}): total actions
    over the reference's with the bootstrap 95 % interval; RF off's is the search room.
    Returns whether there was anything to draw."""
    shown = [(name, row) for name in cells for row in rows
             if cells[name].get(row, {}).get("paired", {}).get(reference, {}).get("actions_ratio")]
    if not shown:
        return False
    from fusebot.viz import subplots

    names = [n for n in cells if any(n == m for m, _ in shown)]
    drawn = [r for r in rows if any(r == q for _, q in shown)]
    width = 0.8 / len(drawn)
    fig, ax = subplots(figsize=(8.4, 3.6))
    for k, row in enumerate(drawn):
        for i, name in enumerate(names):
            pair = cells[name].get(row, {}).get("paired", {}).get(reference)
            if not pair or pair["actions_ratio"] is None:
                continue
            lo, hi = pair["actions_ratio_ci95"]
            ax.errorbar(i + (k - (len(drawn) - 1) / 2) * width, pair["actions_ratio"],
                        yerr=[[pair["actions_ratio"] - lo], [hi - pair["actions_ratio"]]],
                        fmt="o", capsize=3, color=_color(row),
                        label=policy_label(row) if i == names.index(
                            next(n for n, q in shown if q == row)) else None)
    _save_ratios(fig, ax, names, f"actions ÷ {reference}",
                 "the search room: each row against the targets' true voxels\n(world for "
                 "world, both solved; 95 % bootstrap)", path)
    return True


def plot_groups(by_group: dict, suite: str, path: Path) -> None:
    """Median actions per group and policy, with 10th-90th percentile error bars; the
    paper's medians (where its text gives them) as crosses."""
    from fusebot.viz import subplots

    order = SUITES[suite].groups if suite in SUITES else sorted(by_group)  # the suite's
    groups = [g for g in order if g in by_group]
    policies = in_label_order({p for g in groups for p in by_group[g]})
    width = 0.8 / max(len(policies), 1)
    fig, ax = subplots(figsize=(8.4, 3.6))
    paper = PAPER_FIG6_MEDIANS.get(suite, {})
    for k, policy in enumerate(policies):
        xs, med, lo, hi = [], [], [], []
        for i, g in enumerate(groups):
            s = by_group[g].get(policy)
            if s is None or s["actions_p50"] is None:
                continue
            xs.append(i + (k - (len(policies) - 1) / 2) * width)
            med.append(s["actions_p50"])
            lo.append(s["actions_p50"] - s["actions_p10"])
            hi.append(s["actions_p90"] - s["actions_p50"])
        ax.bar(xs, med, width, yerr=[lo, hi], capsize=3, color=_color(policy),
               label=policy_label(policy))
        theirs = paper.get(policy)
        for i, g in enumerate(groups):
            value = theirs.get(g) if isinstance(theirs, dict) else theirs
            if value is not None:
                x = i + (k - (len(policies) - 1) / 2) * width
                ax.plot(x, value, "kx", ms=8, label="paper median" if (k, i) == (0, 0) else None)
    _name_ticks(ax, groups, slant=len(groups) > 4)
    ax.set_ylabel("grasp actions (successes)")
    ax.set_title(f"{suite}: median, 10th-90th percentile")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1))  # beside the bars
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _name_ticks(ax, names: list[str], slant: bool) -> None:
    """One tick per name along x; slanted names (long ones, or many) do not overlap."""
    if slant:
        ax.set_xticks(range(len(names)), names, fontsize=8, rotation=25, ha="right")
    else:
        ax.set_xticks(range(len(names)), names)
