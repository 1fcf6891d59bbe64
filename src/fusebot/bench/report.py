"""``report.md`` and Fig. 6-like plots from a benchmark's summary, with the paper's
numbers beside ours."""

from __future__ import annotations

from pathlib import Path

from fusebot.bench.suites import SUITES
from fusebot.bench.summary import PERCENTILES

#: The paper's Tables I-III (10th, median, 90th percentile; success rate where given).
PAPER_TABLE1 = {"FuseBot (Untagged)": (2, 3, 6, 0.95), "FuseBot (Tagged)": (2, 2, 5, 0.95),
                "X-Ray": (2, 5, 11, 0.84)}  # fmt: skip
PAPER_TABLE2_S = {"FuseBot (Untagged)": (40, 62, 132), "X-Ray": (50, 142, 237)}
PAPER_TABLE3 = {"fusebot": (2, 2.5, 4), "naive": (2.1, 4, 6.9)}
#: Medians the paper's text gives for Fig. 6b and 6c (FuseBot; X-Ray over all scenarios).
PAPER_FIG6_MEDIANS = {
    "num-tags": {"fusebot": {"0": 4, "6-9": 2}, "xray": 7},
    "tag-distance": {"fusebot": {"other_piles": 2, "opposite": 3, "touching": 3}, "xray": 7},
}
POLICY_LABELS = {"fusebot": "FuseBot", "xray": "X-Ray", "naive": "Naive extraction",
                 "largest": "Largest-first", "random": "Random",
                 "oracle": "Oracle (executed)"}  # fmt: skip
COLORS = {"fusebot": "tab:green", "xray": "tab:blue", "naive": "tab:orange",
          "largest": "tab:purple", "random": "tab:gray", "oracle": "black"}  # fmt: skip
FIGURES = {"complexity": "fig6a_complexity.png", "num-tags": "fig6b_num_tags.png",
           "tag-distance": "fig6c_tag_distance.png"}  # fmt: skip


def _fmt(v, digits: int = 1) -> str:
    """``v`` rounded to ``digits`` decimals without trailing zeros; a dash for None."""
    if v is None:
        return "–"
    text = f"{v:.{digits}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def _row(label: str, s: dict, paper: tuple | None, time: bool = False) -> str:
    keys = [f"time_p{q}_s" if time else f"actions_p{q}" for q in PERCENTILES]
    ours = " | ".join(_fmt(s[k], 0 if time else 1) for k in keys)
    rate = f"{s['success_rate']:.0%} [{s['success_ci95'][0]:.0%}, {s['success_ci95'][1]:.0%}]"
    gap = _fmt(s["oracle_gap_mean"], 2)
    ratio = _fmt(s["actions_ratio_to_xray"], 2)
    if paper is None:
        theirs = "–"
    else:
        theirs = " / ".join(str(v) for v in paper[:3])
        theirs += f", {paper[3]:.0%}" if len(paper) > 3 else ""
    if time:
        return f"| {label} | {ours} | {s['n']} | {theirs} |"
    return f"| {label} | {ours} | {rate} | {s['n']} | {gap} | {ratio} ({s['paired_with_xray']}) | {theirs} |"  # noqa: E501


ACTIONS_HEAD = ("| System | 10th pctl | Median | 90th pctl | Success rate [95 % CI] | n | "
                "mean gap to oracle | actions ÷ X-Ray (pairs) | paper 10th / median / 90th |\n"
                "|---|---|---|---|---|---|---|---|---|")  # fmt: skip
TIME_HEAD = ("| System | 10th pctl (s) | Median (s) | 90th pctl (s) | n | paper (s) |\n"
             "|---|---|---|---|---|---|")  # fmt: skip


def _table1_label(policy: str) -> str:
    """How Tables I and II name a policy's row (the paper's names where it has them)."""
    return "FuseBot (Untagged)" if policy == "fusebot" else POLICY_LABELS.get(policy, policy)


def write_report(summary: dict, out: Path, runs: list[dict]) -> Path:
    """Write ``out/report.md`` (and the figures it shows) from ``summary``; return it."""
    lines = ["# FuseBot benchmark report", "",
             "Actions and times are over successful episodes (as in the paper); the success "
             "interval is Wilson's 95 %. The gap to the oracle is the mean of actions minus the "
             "oracle's count (objects lying directly on the target + 1) over successes. The "
             "ratio to X-Ray is total actions over total X-Ray actions on the scenarios both "
             "solved.", ""]  # fmt: skip
    if runs:
        lines += _runs_section(merge_runs(runs))
    skipped = {suite: max(st["skipped"] for g in groups.values() for st in g.values())
               for suite, groups in summary.items()}  # fmt: skip
    if any(skipped.values()):
        lines += ["Scenarios the generator could not build (the target never fully hidden) are "
                  "left out for every policy: " + ", ".join(
                      f"`{k}` {v}" for k, v in skipped.items() if v) + ".", ""]  # fmt: skip
    t1 = summary.get("table1", {}).get("all", {})
    tagged = summary.get("table1-tagged", {}).get("all", {})
    if t1 or tagged:
        lines += ["## Table I — efficiency and success rate (suite `table1`, `table1-tagged`)",
                  "", ACTIONS_HEAD]  # fmt: skip
        rows = [(_table1_label(p), st) for p, st in t1.items() if p == "fusebot"]
        if "fusebot" in tagged:
            rows.append(("FuseBot (Tagged)", tagged["fusebot"]))
        rows += [(_table1_label(p), st) for p, st in t1.items() if p != "fusebot"]
        lines += [_row(label, st, PAPER_TABLE1.get(label)) for label, st in rows]
        lines += ["", "## Table II — search and retrieval time (suite `table1`)", "",
                  "Simulated robot motion (the same speeds for every policy) plus planning "
                  "on this machine.", "", TIME_HEAD]  # fmt: skip
        for policy, st in t1.items():
            label = _table1_label(policy)
            lines.append(_row(label, st, PAPER_TABLE2_S.get(label), time=True))
        lines.append("")
    ablation = summary.get("policy-ablation", {}).get("all", {})
    if ablation:
        lines += ["## Table III — extraction policy (suite `policy-ablation`)", "", ACTIONS_HEAD]
        for policy, s in ablation.items():
            lines.append(_row(POLICY_LABELS.get(policy, policy), s, PAPER_TABLE3.get(policy)))
        lines.append("")
    for suite, png in FIGURES.items():
        if suite in summary:
            _plot_groups(summary[suite], suite, out / png)
            lines += [f"## Fig. 6 — suite `{suite}`", "", f"![{suite}]({png})", "", ACTIONS_HEAD]
            for group, by_policy in summary[suite].items():
                for policy, s in by_policy.items():
                    lines.append(_row(f"{POLICY_LABELS.get(policy, policy)} — {group}", s, None))
            lines.append("")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def merge_runs(lines: list[dict]) -> list[dict]:
    """One dict per run from ``runs.jsonl``: a run's provenance line (written before its
    first episode) merged with its ``finished`` line; lines without a ``run_id`` (runs from
    before provenance was recorded) as they are."""
    runs: dict[str, dict] = {}
    merged = []
    for line in lines:
        if "run_id" not in line:
            merged.append(line)
        elif line["run_id"] in runs:
            runs[line["run_id"]].update(line)
        else:
            runs[line["run_id"]] = dict(line)
            merged.append(runs[line["run_id"]])
    return merged


def _runs_section(runs: list[dict]) -> list[str]:
    """The report's table of runs with their provenance, and a warning for dirty trees."""
    lines = ["## Runs", "", "| command | commit | machine | versions | started | wall time | "
             "episodes run |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in runs:
        commit = (r.get("commit") or "unknown")[:10]
        commit += " (**dirty**)" if r.get("dirty") else ""
        versions = ", ".join(f"{k} {v}" for k, v in r.get("versions", {}).items())
        wall = f"{r['wall_s'] / 60:.1f} min" if "wall_s" in r else "unfinished"
        lines.append(f"| `{r['command']}` | {commit} | {r['machine']} | {versions or '–'} | "
                     f"{r['started']} | {wall} | {r.get('episodes_run', '–')} |")
    if any(r.get("dirty") for r in runs):
        lines += ["", "**Some runs came from a tree with uncommitted changes**: their code is "
                  "not exactly the commit named."]  # fmt: skip
    if any("commit" not in r for r in runs):
        lines += ["", "Runs without a commit were made before provenance was recorded."]
    return [*lines, ""]


def _plot_groups(by_group: dict, suite: str, path: Path) -> None:
    """Median actions per group and policy, with 10th-90th percentile error bars; the
    paper's medians (where its text gives them) as crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [g for g in SUITES[suite].groups if g in by_group]  # the suite's order
    policies = sorted({p for g in groups for p in by_group[g]})
    width = 0.8 / max(len(policies), 1)
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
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
        ax.bar(xs, med, width, yerr=[lo, hi], capsize=3, color=COLORS.get(policy, "tab:red"),
               label=POLICY_LABELS.get(policy, policy))  # fmt: skip
        theirs = paper.get(policy)
        for i, g in enumerate(groups):
            value = theirs.get(g) if isinstance(theirs, dict) else theirs
            if value is not None:
                x = i + (k - (len(policies) - 1) / 2) * width
                ax.plot(x, value, "kx", ms=8, label="paper median" if (k, i) == (0, 0) else None)
    ax.set_xticks(range(len(groups)), groups)
    ax.set_ylabel("grasp actions (successes)")
    ax.set_title(f"{suite}: median, 10th-90th percentile")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
