"""Physical top-down grasps with the floating two-finger gripper.

The gripper is teleported above the grasp point, descends under position control with a
force-limited vertical axis (it stalls on the pile instead of crushing it), squeezes with a
force-limited finger drive, and lifts. What comes up is decided by contact physics alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from fusebot.robot import MAX_OPENING_M, GraspCommand, GraspFeedback
from fusebot.sim.model import FINGER_SPEED_M_S, GRIPPER_PARK_M
from fusebot.sim.truth import objects_above, top_at
from fusebot.sim.world import SettleTolerance, World

#: Vertical tool speed while descending and lifting, m/s.
TOOL_SPEED_M_S = 0.25
#: Height of the finger tips above the grasp point when the approach starts, m.
APPROACH_CLEARANCE_M = 0.12
#: Finger-tip height the lift ends at, m.
LIFT_HEIGHT_M = 0.45
#: A lifted object must rise this much above where it lay, m.
LIFTED_RISE_M = 0.05
#: Finger gap below which the gripper reports that it holds nothing (closed on itself), m.
EMPTY_WIDTH_M = 0.003


class GraspResult(StrEnum):
    NOTHING = "nothing"
    ONE = "one"
    SEVERAL = "several"
    DROPPED = "dropped"  # something rose with the fingers but fell before the lift ended


@dataclass(frozen=True)
class GraspTrace:
    """Ground truth of how a grasp went, to explain the ones that lift nothing.

    Attributes:
        aimed: the object on top at the grasp point before the grasp (-1: bare table).
        top_m: the height of its top surface there, m (0 for the bare table).
        on_aimed: objects lying directly on ``aimed`` before the grasp.
        stall_m: how far above the commanded height the finger tips stopped descending, m.
        landed_on: objects a finger pad touched on the way down.
        squeezed: objects touching a pad once the fingers closed.
        closed_gap_m: the finger gap once closed, m.
        rose: objects that rose more than :data:`LIFTED_RISE_M` at some time in the lift.
        let_go: objects still up against a pad at the top of the lift though the fingers
            read empty (pinched by their edges, or hooked on a finger): they fall back.
    """

    aimed: int
    top_m: float
    on_aimed: tuple[int, ...]
    stall_m: float
    landed_on: tuple[int, ...]
    squeezed: tuple[int, ...]
    closed_gap_m: float
    rose: tuple[int, ...]
    let_go: tuple[int, ...] = ()


@dataclass(frozen=True)
class GraspOutcome:
    """What a grasp did.

    Attributes:
        feedback: what the robot observes (finger width, holding bit).
        result: ground-truth category.
        lifted: indices of the objects carried to the bin (ground truth).
        trace: how it went (ground truth).
    """

    feedback: GraspFeedback
    result: GraspResult
    lifted: tuple[int, ...]
    trace: GraspTrace


def _finger_gap_m(world: World) -> float:
    q = world.data.qpos
    return (
        MAX_OPENING_M
        - q[world.gripper_joint_qpos["finger_l"]]
        - q[world.gripper_joint_qpos["finger_r"]]
    )


def _pad_contacts(world: World) -> set[int]:
    """Objects touching either finger pad."""
    m, d = world.model, world.data
    pads = {m.geom("pad_l").id, m.geom("pad_r").id}
    touching = set()
    for c in d.contact[: d.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if a in pads and world.object_of_geom[b] >= 0:
                touching.add(int(world.object_of_geom[b]))
    return touching


def _ramp(
    world: World,
    actuators: tuple[str, ...],
    start: float,
    end: float,
    speed: float,
    every_10_steps: Callable[[], None] | None = None,
) -> None:
    """Move the setpoint of ``actuators`` from ``start`` to ``end`` at ``speed`` (units/s),
    then hold 0.3 s, calling ``every_10_steps()`` on the way."""
    dt = world.model.opt.timestep
    steps = max(1, int(abs(end - start) / speed / dt))
    ids = [world.actuator[a] for a in actuators]
    for k in range(steps + int(0.3 / dt)):
        world.data.ctrl[ids] = start + (end - start) * min(1.0, (k + 1) / steps)
        world.step()
        if every_10_steps is not None and k % 10 == 0:
            every_10_steps()


def execute_grasp(world: World, command: GraspCommand, tol: SettleTolerance) -> GraspOutcome:
    """Approach, close, lift; objects held at the top go to the bin; the pile resettles.
    Nothing is held when the gripper reads empty (its fingers closed to
    :data:`EMPTY_WIDTH_M`): an item still up then rode pinched by its edges or hooked on a
    finger, and falls back as the gripper leaves (:attr:`GraspTrace.let_go`).

    Args:
        world: the world, gripper parked.
        command: grasp point (finger-tip center at the bottom of the approach), yaw, opening.
        tol: how the pile must come to rest afterwards.
    """
    x, y, z = command.position_m
    q = world.gripper_joint_qpos  # ordered x, y, z, yaw, finger_l, finger_r like the setpoints
    ctrl = world.data.ctrl
    px, py, pz = GRIPPER_PARK_M
    start_z = z + APPROACH_CLEARANCE_M
    finger = (MAX_OPENING_M - command.opening_m) / 2
    # Teleport above the grasp point, open to the requested width.
    setpoints = {"x": x - px, "y": y - py, "z": start_z - pz, "yaw": command.yaw_rad,
                 "l": finger, "r": finger}
    for (joint, adr), value in zip(q.items(), setpoints.values(), strict=True):
        world.data.qpos[adr] = value
        world.data.qvel[world.gripper_joint_dof[joint]] = 0.0
    for name, value in setpoints.items():
        ctrl[world.actuator[name]] = value
    before = world.positions_m()[:, 2]
    aimed, top_m = top_at(world, x, y)
    on_aimed = tuple(sorted(objects_above(world, aimed))) if aimed >= 0 else ()

    landed: set[int] = set()
    _ramp(world, ("z",), start_z - pz, z - pz, TOOL_SPEED_M_S,
          lambda: landed.update(_pad_contacts(world)))
    stall_m = float(world.data.qpos[q["grip_z"]] + pz - z)
    # Close: drive both fingers past the middle; the force limit sets the squeeze.
    _ramp(world, ("l", "r"), finger, MAX_OPENING_M / 2 + 0.005, FINGER_SPEED_M_S)
    squeezed, closed_gap_m = _pad_contacts(world), float(_finger_gap_m(world))
    top = before.copy()
    _ramp(world, ("z",), z - pz, LIFT_HEIGHT_M - pz, TOOL_SPEED_M_S,
          lambda: np.maximum(top, world.positions_m()[:, 2], out=top))

    rose = (top - before) > LIFTED_RISE_M
    now_up = (world.positions_m()[:, 2] - before) > LIFTED_RISE_M
    gap = max(float(_finger_gap_m(world)), 0.0)
    feedback = GraspFeedback(finger_width_m=gap, holding=gap > EMPTY_WIDTH_M)
    # Fingers that read empty hold nothing between them: what is still up rides pinched
    # by its edges or hooked on a finger, and falls off as the arm swings to the bin.
    up = sorted(i for i in _pad_contacts(world) if now_up[i] and not world.removed[i])
    held = up if feedback.holding else []
    if len(held) > 1:
        result = GraspResult.SEVERAL
    elif held:
        result = GraspResult.ONE
    elif np.any(rose & ~world.removed):
        result = GraspResult.DROPPED
    else:
        result = GraspResult.NOTHING
    trace = GraspTrace(aimed, top_m, on_aimed, stall_m, tuple(sorted(landed)),
                       tuple(sorted(squeezed)), closed_gap_m,
                       tuple(int(i) for i in np.flatnonzero(rose & ~world.removed)),
                       () if feedback.holding else tuple(up))
    for i in held:
        world.move_to_bin(i)
    world.park_gripper()
    world.settle(tol)
    return GraspOutcome(feedback, result, tuple(held), trace)
