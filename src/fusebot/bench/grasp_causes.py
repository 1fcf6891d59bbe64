"""Why a grasp lifted nothing, told from the physics of the grasp (its
:class:`~fusebot.sim.gripper.GraspTrace`): ground truth for the benchmark's records and
the cause tables, never for the searcher."""

from __future__ import annotations

import dataclasses
from enum import StrEnum

from fusebot.robot import GraspCommand
from fusebot.sim.gripper import EMPTY_WIDTH_M, GraspOutcome
from fusebot.sim.world import World

#: Finger tips stopping this far above the commanded height landed on something, m.
STALL_M = 0.008
#: Finger tips at most this far below the top at the grasp point closed over it, m.
ABOVE_TOP_M = 0.006


class EmptyCause(StrEnum):
    """The cause of an empty grasp, in the order :func:`empty_cause` tests them."""

    BARE = "aimed at the bare table"
    NEIGHBOUR = "a finger landed on a neighbour"
    ON_ITEM = "a finger landed on the item itself (too wide, or off its middle)"
    ABOVE = "the fingers closed above the item (grasp height off)"
    SQUEEZED_OUT = "the fingers closed on air beside it (squeezed out, or too thin)"
    PINNED = "pinned: others lie on it"
    WEDGED = "held, but wedged: nothing lies on it"
    SLIPPED = "slipped during the lift"
    LET_GO = "rose pinched or hooked in fingers that read empty, and fell back"


def empty_cause(outcome: GraspOutcome, command: GraspCommand) -> EmptyCause | None:
    """Why ``outcome`` (of ``command``) lifted nothing; None if it lifted something."""
    if outcome.lifted:
        return None
    t = outcome.trace
    if t.aimed < 0:
        return EmptyCause.BARE
    if t.let_go:
        return EmptyCause.LET_GO
    if t.rose:
        return EmptyCause.SLIPPED
    if t.stall_m > STALL_M:  # the fingers never reached the grasp height
        return EmptyCause.NEIGHBOUR if set(t.landed_on) - {t.aimed} else EmptyCause.ON_ITEM
    if t.squeezed and t.closed_gap_m > EMPTY_WIDTH_M:  # closed on something that stayed
        return EmptyCause.PINNED if t.aimed in t.squeezed and t.on_aimed else EmptyCause.WEDGED
    if t.top_m - command.position_m[2] < ABOVE_TOP_M:
        return EmptyCause.ABOVE
    return EmptyCause.SQUEEZED_OUT


def grasp_truth(outcome: GraspOutcome, world: World) -> dict:
    """The outcome's trace as plain JSON types, objects by name ("" for the bare table)."""
    def name(i: int) -> str:
        return world.objects[i].name if i >= 0 else ""

    out = dataclasses.asdict(outcome.trace)
    for key, value in out.items():
        if key == "aimed":
            out[key] = name(value)
        elif isinstance(value, tuple):
            out[key] = [name(i) for i in value]
    return out | {"result": outcome.result.value}
