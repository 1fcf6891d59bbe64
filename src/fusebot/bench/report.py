"""``report.md`` and Fig. 6-like plots from a benchmark's summary, with the paper's
numbers beside ours."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from pathlib import Path

from fusebot.bench.policy_labels import (
    PAPER_TABLE1,
    in_label_order,
    peer,
    policy_label,
    table1_label,
)
from fusebot.bench.records import WALL_PARTS, mixed_rows, split_row
from fusebot.bench.report_figures import plot_groups, plot_paired, plot_search_room, plot_table1
from fusebot.bench.report_leaks import leaks_section
from fusebot.bench.report_orders import ORDERS_SUITE, orders_section, ratio_text
from fusebot.bench.suites import SUITES
from fusebot.bench.summary import (
    FAILURE_ACTIONS,
    NEAR_TARGET_M,
    PERCENTILES,
    percentiles,
    several_groups,
)
from fusebot.search.timed_robot import MOTION_PARTS
from fusebot.sim.catalog import UNBURIABLE_KINDS

#: The paper's Tables II and III (10th, median, 90th percentile).
PAPER_TABLE2_S = {"FuseBot (Untagged)": (40, 62, 132), "X-Ray": (50, 142, 237)}
#: The paper's median actions of the rows of Table II (Table I), for its time per action.
PAPER_MEDIAN_ACTIONS = {"FuseBot (Untagged)": 3, "X-Ray": 5}
PAPER_TABLE3 = {"fusebot": (2, 2.5, 4), "naive": (2.1, 4, 6.9)}
TABLE1_FIGURE = "table1.png"
SEARCH_ROOM_FIGURE = "search_room.png"
FIGURES = {"complexity": "fig6a_complexity.png", "num-tags": "fig6b_num_tags.png",
           "tag-distance": "fig6c_tag_distance.png"}


def _fmt(v, digits: int = 1) -> str:
    """``v`` rounded to ``digits`` decimals without trailing zeros; a dash for None."""
    if v is None:
        return "–"
    text = f"{v:.{digits}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def _vs(row: str, s: dict, other: str) -> str:
    """``row ÷ other`` actions on the scenarios both solved with its bootstrap interval,
    and the scenarios each solved alone with McNemar's p (``other``'s row of ``row``'s
    label where it ran: :func:`~fusebot.bench.policy_labels.peer`); a dash without."""
    return _pair_text(s["paired"].get(peer(row, other, s["paired"])))


def _pair_text(pair: dict | None) -> str:
    """A paired comparison (:func:`fusebot.bench.summary.paired_comparison`'s) as the
    tables show it."""
    if pair is None or pair["n"] == 0:
        return "–"
    return (f"{ratio_text(pair)}; {pair['only_this']} / {pair['only_other']}, "
            f"p {pair['mcnemar_p']:.2g}")


def _row(label: str, row: str, s: dict, paper: tuple | None, time: bool = False) -> str:
    """Row ``row``'s statistics ``s`` as ``label`` in the actions table (or the time
    table), beside the paper's ``paper`` numbers."""
    keys = [f"time_p{q}_s" if time else f"actions_p{q}" for q in PERCENTILES]
    ours = " | ".join(_fmt(s[k], 0 if time else 1) for k in keys)
    rate = f"{s['success_rate']:.0%} [{s['success_ci95'][0]:.0%}, {s['success_ci95'][1]:.0%}]"
    if paper is None:
        theirs = "–"
    else:
        theirs = " / ".join(str(v) for v in paper[:3])
        theirs += f", {paper[3]:.0%}" if len(paper) > 3 else ""
    if time:
        split = f"{_fmt(s['motion_p50_s'], 0)} / {_fmt(s['planning_p50_s'], 1)}"
        parts = s.get("motion_parts_p50_s")
        motion = " / ".join(_fmt(parts[k], 0) for k in MOTION_PARTS) if parts else "–"
        per = _fmt(s.get("time_per_action_p50_s"), 1)
        paper_per = "–" if paper is None else _fmt(paper[1] / PAPER_MEDIAN_ACTIONS[label], 1)
        return (f"| {label} | {ours} | {split} | {motion} | {per} | {s['n']} | {theirs} | "
                f"{paper_per} |")
    near = s.get("first_grasp_near_share")
    near = "–" if near is None else f"{near:.0%}"
    return (f"| {label} | {ours} | {rate} | {s['n']} | {_fmt(s['actions_penalized_mean'], 2)} | "
            f"{_fmt(s['oracle_gap_mean'], 2)} | {near} | {_vs(row, s, 'oracle')} | "
            f"{_vs(row, s, 'xray')} | {_vs(row, s, 'xray-learned')} | {theirs} |")


ACTIONS_HEAD = ("| System | 10th pctl | Median | 90th pctl | Success rate [95 % CI] | n | "
                f"mean actions, a failure as {FAILURE_ACTIONS} | mean gap to oracle count | "
                f"first grasp within {NEAR_TARGET_M * 100:.0f} cm of a target | "
                "÷ executed oracle [95 % CI] (both solved); only this / only oracle, McNemar p | "
                "÷ X-Ray with a perfect network (`xray`), likewise | ÷ X-Ray with its learned "
                "network (`xray-learned`), likewise | paper 10th / median / 90th |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
TIME_HEAD = ("| System | 10th pctl (s) | Median (s) | 90th pctl (s) | median motion / "
             "planning (s) | median motion for the scan / looks / grasps and bin trips / "
             "views after grasps (s) | median time per action (s) | n | paper (s) | paper's "
             "median time ÷ median actions (s) |\n"
             "|---|---|---|---|---|---|---|---|---|---|")


def write_report(summary: dict, out: Path, runs: list[dict], rejected: list[str] = (),
                 pile_sizes: dict | None = None, oracle_counts: dict | None = None,
                 records: list[dict] = ()) -> Path:
    """Write ``out/report.md`` (and the figures it shows) from ``summary``; return it.
    ``rejected``: a note per line of the episodes file the summary could not use;
    ``pile_sizes`` table1's statistics by pile size
    (:func:`~fusebot.bench.summary.by_pile_size`) and ``oracle_counts`` its worlds' oracle
    counts (:func:`~fusebot.bench.summary.oracle_counts`), where there are any;
    ``records`` the episodes themselves (the picture of one order's search)."""
    lines = ["# FuseBot benchmark report", "",
             "Percentiles of actions and times are over successful episodes (as in the paper); "
             "the success interval is Wilson's 95 %. The failure-penalized mean counts a failed "
             f"episode as {FAILURE_ACTIONS} actions (the limit), so no policy looks efficient "
             "by failing the hard worlds. The gap to the oracle count is the mean of actions "
             "minus the count (objects lying directly on the target + 1) over successes. A "
             "ratio to another policy is total actions over its total on the scenarios both "
             "solved, with a percentile bootstrap 95 % interval over those scenarios; beside it, "
             "how many scenarios each solved that the other did not, and McNemar's exact "
             "two-sided p on those.", ""]
    if runs:
        lines += _runs_section(merge_runs(runs), records)
    if rejected:
        shown = "; ".join(rejected[:10])
        more = f"; and {len(rejected) - 10} more" if len(rejected) > 10 else ""
        lines += ["## Records not read", "",
                  f"**{len(rejected)} line(s) of episodes.jsonl are not in this report**: "
                  f"{shown}{more}.", ""]
    lines += _mixed_rows_section(list(records))
    lines += _scenarios_section(summary)
    lines += _tables_i_and_ii(summary, out)
    lines += _pile_size_section(pile_sizes or {}, oracle_counts or {})
    ablation = summary.get("policy-ablation", {}).get("all", {})
    if ablation:
        lines += ["## Table III — extraction policy (suite `policy-ablation`)", "", ACTIONS_HEAD]
        for policy in in_label_order(ablation):
            lines.append(_row(policy_label(policy), policy, ablation[policy],
                              PAPER_TABLE3.get(policy)))
        lines.append("")
    # table1-tagged: every policy in its own section; orders: a section of their own
    tabled = ("table1", "policy-ablation", ORDERS_SUITE)
    for suite in [*(s for s in FIGURES if s in summary),
                  *(s for s in summary if s not in FIGURES and s not in tabled)]:
        png = FIGURES.get(suite, f"{suite}.png")
        plot_groups(summary[suite], suite, out / png)
        title = f"Fig. 6 — suite `{suite}`" if suite in FIGURES else f"Suite `{suite}`"
        lines += [f"## {title}", "", f"![{suite}]({png})", ""]
        if plot_paired(summary[suite], suite, out / f"{suite}_paired.png"):
            lines += [f"![{suite}, each group against its first, world for world]"
                      f"({suite}_paired.png)", ""]
        lines.append(ACTIONS_HEAD)
        several = several_groups(summary[suite])  # one group: reported as a whole, "all"
        for group in (g for g in summary[suite] if g == "all" or g in several):
            by_policy = summary[suite][group]
            for policy in in_label_order(by_policy):
                lines.append(_row(f"{policy_label(policy)} — {group}", policy,
                                  by_policy[policy], None))
        lines.append("")
    lines += orders_section(summary, list(records), out)
    lines += _rf_section(summary, out)
    lines += leaks_section(list(records))
    lines += _wall_time_section(summary, merge_runs(runs))
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _tables_i_and_ii(summary: dict, out: Path) -> list[str]:
    """Tables I and II of suites ``table1`` and ``table1-tagged``, with Table I's picture
    written into ``out``; none where neither suite ran."""
    lines: list[str] = []
    t1 = summary.get("table1", {}).get("all", {})
    tagged = summary.get("table1-tagged", {}).get("all", {})
    if t1 or tagged:
        lines += ["## Table I — efficiency and success rate (suite `table1`, `table1-tagged`)",
                  "", ACTIONS_HEAD]
        rows = [(table1_label(p), p, t1[p]) for p in in_label_order(t1) if p == "fusebot"]
        rows += [(table1_label(p).replace("Untagged", "Tagged"), p, tagged[p])
                 for p in in_label_order(tagged) if split_row(p)[0] == "fusebot"]
        rows += [(table1_label(p), p, t1[p]) for p in in_label_order(t1) if p != "fusebot"]
        lines += [_row(label, p, st, PAPER_TABLE1.get(label)) for label, p, st in rows]
        if t1:
            plot_table1(t1, out / TABLE1_FIGURE)
            lines += ["", f"![Table I]({TABLE1_FIGURE})"]
        lines += ["", "## Table II — search and retrieval time (suite `table1`)", "",
                  "Simulated robot motion (the same speeds for every policy) plus planning: "
                  "the searcher's own compute on this machine (perception, mapping, "
                  "localization, policy), not the simulator's rendering or physics.", "",
                  TIME_HEAD]
        for policy in in_label_order(t1):
            label = table1_label(policy)
            lines.append(_row(label, policy, t1[policy], PAPER_TABLE2_S.get(label), time=True))
        lines.append("")
    return lines


def _pile_size_section(pile_sizes: dict, oracle_counts: dict) -> list[str]:
    """Table I by the distractors in a world, and how many objects lay on the target."""
    if not pile_sizes:
        return []
    lines = ["## Table I by pile size (suite `table1`)", "",
             "The paper's trials had 1-3 piles and 10-40 distractors; each row is over the "
             "worlds of that many distractors, paired within them.", "", ACTIONS_HEAD]
    for size, by_policy in pile_sizes.items():
        lines += [_row(f"{table1_label(p)} — {size} distractors", p, by_policy[p], None)
                  for p in in_label_order(by_policy)]
    if oracle_counts:
        counts = [c for c, n in oracle_counts.items() for _ in range(n)]
        p10, p50, p90 = (_fmt(v) for v in percentiles(counts))
        shown = ", ".join(f"{c}: {n}" for c, n in oracle_counts.items())
        lines += ["", f"The oracle count (objects lying directly on the target + 1) over the "
                  f"{len(counts)} worlds: {shown}; 10th / median / 90th percentile {p10} / "
                  f"{p50} / {p90}, beside the paper's FuseBot 2 / 3 / 6 and X-Ray 2 / 5 / 11 "
                  "actions (it gives no count of its worlds)."]
    return [*lines, ""]


#: (RF on, the same policy with RF off) pairs the RF section compares, world for world.
RF_PAIRS = (("fusebot", "fusebot-no-rf"), ("fusebot-paper-rf", "fusebot-no-rf"),
            ("fusebot-pile-shares", "fusebot-no-rf"), ("fusebot-rf-ceiling", "fusebot-no-rf"),
            ("expected-payoff", "expected-payoff-no-rf"))
#: The search room, and how much of it each map takes: (a row, the informed row) pairs.
ROOM_PAIRS = tuple((p, "fusebot-informed") for p in
                   ("fusebot-no-rf", "fusebot", "fusebot-paper-rf", "fusebot-pile-shares",
                    "fusebot-rf-ceiling", "expected-payoff-no-rf", "expected-payoff"))


def _rf_section(summary: dict, out: Path) -> list[str]:
    """What RF contributes: every RF row against its policy with RF off on the same worlds,
    and, in a paired suite, each group's policies against themselves in its first group
    (num-tags: against no tag at all, on the same piles); the search room's picture
    (``out/search_room.png``) where an informed row ran."""
    head = ("| suite | group | policy | success | mean actions (successes) | ÷ comparison "
            "[95 % CI] (both solved); only this / only comparison, McNemar p |",
            "|---|---|---|---|---|---|")
    rows = []
    for suite, group in _suite_groups(summary):
        by_policy = summary[suite][group]
        for rf, off in (*RF_PAIRS, *ROOM_PAIRS):
            for row in (r for r in in_label_order(by_policy) if split_row(r)[0] == rf):
                other = peer(row, off, by_policy)
                if other in by_policy:
                    rows.append(_rf_row(suite, group, f"{row} ÷ {other}", by_policy[row],
                                        by_policy[row]["paired"].get(other)))
    across = []
    for suite, groups in summary.items():
        for group, by_policy in groups.items():
            for policy in in_label_order(by_policy):
                if "vs_first_group" in by_policy[policy]:
                    first = SUITES[suite].groups[0]
                    across.append(_rf_row(suite, group, f"{policy} ÷ itself at {first}",
                                          by_policy[policy], by_policy[policy]["vs_first_group"]))
    if not rows and not across:
        return []
    lines = ["## What RF contributes", "",
             "Each RF row against the same policy with RF off, on the same worlds; the ceiling "
             "is FuseBot given the true bodies of the tagged items (what an RF-Visual map "
             "could at best say). The **search room** is RF off ÷ informed, FuseBot given "
             "the targets' true voxels (the fewest actions any map can lead it to): what a "
             "better map can still save; each row ÷ informed says how much of it is left. A "
             "paired suite searches one world per index in every group (the tags only "
             "differ), so each group is also compared with its first.", ""]
    cells = {(suite if group == "all" else f"{suite}/{group}"): summary[suite][group]
             for suite, group in _suite_groups(summary)}
    room = [row for row, _ in ROOM_PAIRS]
    if plot_search_room(cells, room, ROOM_PAIRS[0][1], out / SEARCH_ROOM_FIGURE):
        lines += [f"![the search room: each row ÷ informed, per suite]({SEARCH_ROOM_FIGURE})",
                  ""]
    return [*lines, *head, *rows, *across, ""]


def _rf_row(suite: str, group: str, label: str, stats: dict, pair: dict | None) -> str:
    mean = stats.get("actions_mean")
    return (f"| `{suite}` | {group} | {label} | {stats['success_rate']:.0%} | "
            f"{_fmt(mean, 2)} | {_pair_text(pair)} |")


def _mixed_rows_section(records: list[dict]) -> list[str]:
    """A warning naming each row whose episodes ran with more than one setting (a folder
    resumed with other settings before ``bench`` refused that, or merged from machines):
    its statistics pool them."""
    mixed = mixed_rows(records)
    if not mixed:
        return []
    named = "; ".join(f"`{suite}` {group} {row}: {setting} {a} and {b}"
                      for suite, group, row, (setting, a, b) in mixed)
    return ["## Rows of several settings", "",
            f"**{len(mixed)} row(s) pool episodes run with different settings**, each "
            f"reported as one: {named}. Run other settings as rows of their own with "
            "`fusebot bench --label NAME`.", ""]


def _scenarios_section(summary: dict) -> list[str]:
    """What was drawn and built, per suite: scenarios, skipped ones, build attempts and time."""
    lines = ["## Scenarios", "", "Target kinds no suite draws (our piles, rigid or soft, do "
             "not reliably hide them): " + ", ".join(UNBURIABLE_KINDS) + ". Every drawn "
             "scenario is built once; all policies search copies of that one world.", "",
             "| suite | group | scenarios built | drawn but not built | build attempts (mean) "
             "| build time, median (s) |", "|---|---|---|---|---|---|"]
    for suite, group in _suite_groups(summary):
        stats = next(iter(summary[suite][group].values()))
        lines.append(f"| `{suite}` | {group} | {stats['n']} | {stats['skipped']} | "
                     f"{_fmt(stats['build_attempts_mean'], 2)} | "
                     f"{_fmt(stats['build_s_median'], 1)} |")
    return [*lines, ""]


def _suite_groups(summary: dict) -> list[tuple[str, str]]:
    """(suite, group) rows of the per-suite tables: each group of a suite of several (a
    fault, a world variant), else the suite as a whole ("all")."""
    return [(suite, g) for suite, groups in summary.items()
            for g in (several_groups(groups) or ["all"])]


def _wall_time_section(summary: dict, runs: list[dict]) -> list[str]:
    """Where an episode's wall time goes, per suite and policy, the share of actions a stated
    fallback chose, and each finished run's throughput."""
    lines = ["## Where the wall time goes", "",
             "Mean seconds of this machine per episode: the world's build (shared among the "
             "policies of a scenario), the simulator's rendering, physics and RF channel, the "
             "searcher's own compute, and the rest. Fallback: the share of actions a stated "
             "fallback chose (no grasp above tau; for X-Ray, no placement under the heap).", "",
             "| suite | group | policy | wall | build | render | physics | RF | searcher | "
             "other | fallback |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for suite, group in _suite_groups(summary):
        for policy, st in summary[suite][group].items():
            w = st["wall_s_mean"]
            if not w:
                continue
            parts = " | ".join(_fmt(w[k], 2) for k in ("wall_s", *WALL_PARTS))
            share = "–" if st["fallback_share"] is None else f"{st['fallback_share']:.0%}"
            lines.append(f"| `{suite}` | {group} | {policy} | {parts} | {share} |")
    rates = [(r["command"], r["episodes_run"] / r["wall_s"] * 3600) for r in runs
             if r.get("wall_s") and r.get("episodes_run")]
    if rates:
        lines += ["", "Throughput: " + "; ".join(f"`{c}` {rate:.0f} episodes per hour"
                                                 for c, rate in rates) + "."]
    return [*lines, ""]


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


def _runs_section(runs: list[dict], records: Iterable[dict]) -> list[str]:
    """The report's table of runs with their provenance, and a warning for dirty trees. A
    run that ended before its closing line (interrupted, killed) is said so, with the
    episodes of it the records hold (by ``run_id``) out of those it set out to run."""
    lines = ["## Runs", "", "| command | commit | machine | versions | started | wall time | "
             "episodes run |", "|---|---|---|---|---|---|---|"]
    done = Counter(r.get("run_id") for r in records)
    for r in runs:
        commit = (r.get("commit") or "unknown")[:10]
        commit += " (**dirty**)" if r.get("dirty") else ""
        versions = ", ".join(f"{k} {v}" for k, v in r.get("versions", {}).items())
        if "wall_s" in r:
            wall, ran = f"{r['wall_s'] / 60:.1f} min", r.get("episodes_run", "–")
        else:
            wall, ran = "unfinished", f"{done[r.get('run_id')]} of {r.get('episodes_to_run', '?')}"
        lines.append(f"| `{r['command']}` | {commit} | {r['machine']} | {versions or '–'} | "
                     f"{r['started']} | {wall} | {ran} |")
    if any(r.get("dirty") for r in runs):
        lines += ["", "**Some runs came from a tree with uncommitted changes**: their code is "
                  "not exactly the commit named."]
    if any("commit" not in r for r in runs):
        lines += ["", "Runs without a commit were made before provenance was recorded."]
    return [*lines, ""]
