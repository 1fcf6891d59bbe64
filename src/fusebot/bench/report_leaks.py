"""The report's section on whether the worlds give their targets away: the leak checks
(:func:`fusebot.bench.leaks.leak_tests`) over every world a suite built."""

from __future__ import annotations

import json

from fusebot.bench.leaks import NEAR_M, WorldLeaks, leak_tests


def world_readings(records: list[dict]) -> dict[str, list[WorldLeaks]]:
    """{suite: the leak checks' reading of each world it built} from the records' builds
    (one per world: a paired suite's groups and a world's policies share one build);
    records without a reading (an older run, a visible target) are left out."""
    seen: dict[str, dict[tuple, WorldLeaks]] = {}
    for r in records:
        reading = (r.get("generation") or {}).get("leaks") if isinstance(r, dict) else None
        if not isinstance(reading, dict):
            continue
        try:
            row = WorldLeaks(**reading)
        except TypeError:  # a record that does not say it the way the checks read it
            continue
        # A world read twice reads the same (a paired suite's groups search one world).
        seen.setdefault(r["suite"], {})[r["seed"], r["index"], json.dumps(reading)] = row
    return {suite: list(rows.values()) for suite, rows in sorted(seen.items())}


def leaks_section(records: list[dict]) -> list[str]:
    """The section's lines (none without readings)."""
    readings = world_readings(records)
    if not readings:
        return []
    lines = ["## Does the world give its target away?", "",
             "Every pile hides items alike and the target is drawn among those that ended "
             "hidden (docs/world.md), so a policy that knows everything the camera sees but "
             "not the target finds it first only as often as the share of those items its "
             "pick finds. Over each suite's worlds: the items the target could be, the "
             "target's pile against the share of them each pile holds (piles ranked by size "
             "as the camera sees them; chi-square), and how often \"dig the deepest unseen "
             f"column first\" (within {NEAR_M * 100:.0f} cm) and \"largest pile first\" find "
             "it, against what the rule predicts (p: of finding it at least that often). "
             "The tables above give every policy's own first grasps.", "",
             "| suite | worlds | candidates per world | target's pile: chi2, p | deepest "
             "column: found / predicted, p | largest pile: found / predicted, p |",
             "|---|---|---|---|---|---|"]
    for suite, rows in readings.items():
        try:
            t = leak_tests(rows)
        except (TypeError, ValueError, IndexError, KeyError):  # readings of another shape
            lines.append(f"| `{suite}` | {len(rows)} | the readings could not be read | | | |")
            continue
        pile = t["pile"]
        pile_text = "–" if pile["p"] is None else f"{pile['chi2']:.2f}, {pile['p']:.2f}"
        lines.append(f"| `{suite}` | {t['worlds']} | {t['candidates_mean']:.2f} | {pile_text} | "
                     f"{_check(t['deepest'])} | {_check(t['largest'])} |")
    return [*lines, ""]


def _check(check: dict) -> str:
    return f"{check['observed']:.0%} / {check['predicted']:.0%}, {check['p']:.2f}"
