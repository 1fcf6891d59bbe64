"""The physical world: a MuJoCo model of the piles, settled, with ids resolved by name."""

from __future__ import annotations

import copy
import logging
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from fusebot.geometry import CameraIntrinsics, Workspace
from fusebot.sim.layout import ObjectSpec, PileLayout
from fusebot.sim.model import scene_xml

log = logging.getLogger(__name__)

#: Where removed objects are kept: far off the table, out of every camera view, meters.
BIN_ORIGIN_M = np.array([3.0, 0.0, 0.5])
#: (8, 3) corner signs of a box.
_BOX_SIGNS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T.astype(float)
#: Downward speed items are released with when dropped on the pile, m/s.
DROP_SPEED_M_S = 0.1


@dataclass(frozen=True)
class SettleTolerance:
    """When a pile counts as settled.

    Attributes:
        linear_m_s: every object's linear speed below this, m/s.
        angular_rad_s: every object's angular speed below this, rad/s.
        max_time_s: simulated time allowed before giving up, s.
    """

    linear_m_s: float = 0.005
    angular_rad_s: float = 0.05
    max_time_s: float = 6.0


class World:
    """A MuJoCo model with one free body per object, a table and a floating gripper.

    Attributes:
        objects: the spawned items, the order's targets first (index 0 the first).
        workspace: the searched region of the table.
        model, data: the MuJoCo model and state.
        dropped: which objects have been released onto the table (the rest are staged).
        removed: which objects have been taken off the table (moved to the bin).
    """

    def __init__(
        self, layout: PileLayout, workspace: Workspace, intrinsics: CameraIntrinsics
    ) -> None:
        self.objects: tuple[ObjectSpec, ...] = layout.objects
        self.layout = layout
        self.workspace = workspace
        self.model = mujoco.MjModel.from_xml_string(
            scene_xml(layout.objects, workspace, intrinsics)
        )
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.body_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, o.name) for o in self.objects]
        )
        self._qpos_adr = m.jnt_qposadr[m.body_jntadr[self.body_ids]]
        self._dof_adr = m.jnt_dofadr[m.body_jntadr[self.body_ids]]
        #: Per object, the bodies of its tree (one for a rigid item, its segments for a
        #: soft one) and the qpos addresses of its ball joints.
        self._bodies = [np.flatnonzero(m.body_rootid == b) for b in self.body_ids]
        self._ball_qpos_adr = [
            m.jnt_qposadr[np.flatnonzero(np.isin(m.jnt_bodyid, bodies[1:]))]
            for bodies in self._bodies
        ]
        #: Per object, its dofs after the free joint's six (a soft item's ball joints).
        self._bend_dofs = [
            np.arange(a + 6, a + int(m.body_dofnum[bodies].sum())) for a, bodies in
            zip(self._dof_adr, self._bodies, strict=True)
        ]
        #: geom id -> object index, -1 for table, floor and gripper.
        self.object_of_geom = np.full(m.ngeom, -1, dtype=int)
        for i, bodies in enumerate(self._bodies):
            self.object_of_geom[np.isin(m.geom_bodyid, bodies)] = i
        self.removed = np.zeros(len(self.objects), dtype=bool)
        self.dropped = np.zeros(len(self.objects), dtype=bool)
        self._bin_slots = 0
        joints = {
            n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
            for n in ("grip_x", "grip_y", "grip_z", "grip_yaw", "finger_l", "finger_r")
        }
        self.gripper_joint_qpos = {n: int(m.jnt_qposadr[j]) for n, j in joints.items()}
        self.gripper_joint_dof = {n: int(m.jnt_dofadr[j]) for n, j in joints.items()}
        self.actuator = {
            n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"act_{n}")
            for n in ("x", "y", "z", "yaw", "l", "r")
        }
        mujoco.mj_forward(m, self.data)

    def copy(self) -> World:
        """An independent twin in the same state (model included: contacts and gravity are
        switched per object), so every policy can search the same settled piles without
        building them again. Stepping both gives bit-identical states."""
        twin = object.__new__(World)  # not copy.copy: that would pickle the state twice
        twin.__dict__.update(self.__dict__)
        twin.model = copy.deepcopy(self.model)
        twin.data = copy.deepcopy(self.data)
        twin.removed = self.removed.copy()
        twin.dropped = self.dropped.copy()
        return twin

    def __getstate__(self) -> dict:
        """What pickling keeps (:mod:`fusebot.sim.world_cache`): every attribute, MuJoCo's
        state as every field of ``data`` (MjData's own pickling leaves out the sleeping
        islands' counters, and a world restored from it fails its next step)."""
        return self.__dict__ | {"data": _data_fields(self.data, self.model)}

    def __setstate__(self, state: dict) -> None:
        """A world that steps bit for bit as the pickled one would."""
        self.__dict__.update(state)
        fields, self.data = state["data"], mujoco.MjData(self.model)
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                getattr(self.data, name)[...] = value
            else:
                setattr(self.data, name, value)

    # -- state ------------------------------------------------------------------------------
    @property
    def target_indices(self) -> list[int]:
        """(K,) the object indices of the order's targets, in the order's order."""
        return [o.index for o in self.objects if o.is_target]

    def positions_m(self) -> np.ndarray:
        """(N, 3) object positions (body frame origins) in the world."""
        return self.data.xpos[self.body_ids].copy()

    def object_speeds(self, index: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(N,) linear and (N,) angular speeds of the objects, m/s and rad/s (of object
        ``index`` alone, as floats, if given); a soft item's angular speed is the fastest
        of its body's and its joints' (relative) rotations."""
        qvel = self.data.qvel

        def speeds(a: int, bend: np.ndarray) -> tuple[float, float]:
            ang = max(np.linalg.norm(qvel[a + 3 : a + 6]),
                      np.max(np.linalg.norm(qvel[bend].reshape(-1, 3), axis=1), initial=0.0))
            return float(np.linalg.norm(qvel[a : a + 3])), float(ang)

        if index is not None:
            return speeds(self._dof_adr[index], self._bend_dofs[index])
        pairs = [speeds(a, bend) for a, bend in zip(self._dof_adr, self._bend_dofs, strict=True)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def on_table(self) -> np.ndarray:
        """(N,) which objects still lie inside the workspace footprint on the table."""
        pos = self.positions_m()
        inside = self.workspace.contains_xy(pos[:, :2]) & (pos[:, 2] > -0.01)
        return self.dropped & ~self.removed & inside

    # -- dynamics -----------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        mujoco.mj_step(self.model, self.data, nstep=n)

    def settle(self, tol: SettleTolerance | None = None) -> bool:
        """Simulate until every object on the table is at rest; return whether it got there."""
        tol = tol or SettleTolerance()
        steps = int(tol.max_time_s / self.model.opt.timestep)
        chunk = 25
        for _ in range(0, steps, chunk):
            self.step(chunk)
            lin, ang = self.object_speeds()
            active = self.dropped & ~self.removed
            if np.all(lin[active] < tol.linear_m_s) and np.all(ang[active] < tol.angular_rad_s):
                return True
        return False

    def set_object_pose(
        self, index: int, pos_m: np.ndarray, quat: np.ndarray | None = None
    ) -> None:
        """Teleport object ``index`` (free joint) in its rest shape and zero its velocity."""
        a, d = self._qpos_adr[index], self._dof_adr[index]
        self.data.qpos[a : a + 3] = pos_m
        if quat is not None:
            self.data.qpos[a + 3 : a + 7] = quat
        for b in self._ball_qpos_adr[index]:
            self.data.qpos[b : b + 4] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[d : d + 6] = 0.0
        self.data.qvel[self._bend_dofs[index]] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def _set_physical(self, index: int, physical: bool) -> None:
        """Turn object ``index``'s contacts and gravity on (on the table) or off (staged/bin)."""
        m = self.model
        bodies = self._bodies[index]
        geoms = self.object_of_geom == index
        m.geom_contype[geoms] = int(physical)
        m.geom_conaffinity[geoms] = int(physical)
        m.body_contype[bodies] = int(physical)  # the broadphase filters on these body masks
        m.body_conaffinity[bodies] = int(physical)
        m.body_gravcomp[bodies] = 0.0 if physical else 1.0
        # A staged or binned object must not fall asleep: teleporting a sleeping body does
        # not wake it, and it would hang in the air where it was released.
        policy = (
            mujoco.mjtSleepPolicy.mjSLEEP_AUTO_ALLOWED
            if physical
            else mujoco.mjtSleepPolicy.mjSLEEP_NEVER
        )
        m.tree_sleep_policy[m.body_treeid[bodies[0]]] = policy

    def drop(self, index: int, pos_m: np.ndarray, quat: np.ndarray) -> None:
        """Release object ``index`` at ``pos_m`` (3,) with orientation ``quat`` (4,), tossed
        down at :data:`DROP_SPEED_M_S` (a body released at rest whose sleep timer ran out
        while it lay elsewhere would otherwise fall asleep in mid-air)."""
        self._set_physical(index, True)
        self.dropped[index] = True
        self.set_object_pose(index, pos_m, quat)
        self.data.qvel[self._dof_adr[index] + 2] = -DROP_SPEED_M_S

    def move_to_bin(self, index: int) -> None:
        """Take object ``index`` off the table: it floats in the bin with contacts disabled."""
        self._set_physical(index, False)
        slot = np.array([0.3 * (self._bin_slots % 10), 0.3 * (self._bin_slots // 10), 0.0])
        self._bin_slots += 1
        self.removed[index] = True
        self.set_object_pose(index, BIN_ORIGIN_M + slot)

    def park_gripper(self) -> None:
        """Put the gripper at ``model.GRIPPER_PARK_M`` (all its joints at zero), open, at rest."""
        for name, adr in self.gripper_joint_qpos.items():
            self.data.qpos[adr] = 0.0
            self.data.qvel[self.gripper_joint_dof[name]] = 0.0
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def aabbs_m(self) -> np.ndarray:
        """(N, 2, 3) world axis-aligned bounding boxes [min, max] of the objects."""
        m, d = self.model, self.data
        out = np.empty((len(self.objects), 2, 3))
        for i in range(len(self.objects)):
            geoms = np.flatnonzero(self.object_of_geom == i)
            local = m.geom_aabb[geoms, None, :3] + _BOX_SIGNS * m.geom_aabb[geoms, None, 3:]
            rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
            pts = np.einsum("gij,gkj->gki", rot, local) + d.geom_xpos[geoms, None, :]
            pts = pts.reshape(-1, 3)
            out[i] = pts.min(axis=0), pts.max(axis=0)
        return out

    def drop_height_m(self, index: int, xy_m: np.ndarray, quat: np.ndarray) -> float:
        """Height to release object ``index`` with orientation ``quat`` over ``xy_m`` (2,):
        just clear of the bounding boxes of everything on the table beneath it."""
        kind = self.objects[index].kind
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, quat)
        corners = kind.bbox_min_m + _BOX_SIGNS.clip(0) * kind.dims_m
        rotated = corners @ R.reshape(3, 3).T
        lo, hi = rotated.min(axis=0), rotated.max(axis=0)
        box = self.aabbs_m()
        on = self.dropped & ~self.removed
        on[index] = False
        below = (
            on
            & np.all(box[:, 0, :2] < xy_m + hi[:2], axis=1)
            & np.all(box[:, 1, :2] > xy_m + lo[:2], axis=1)
        )
        top = float(np.max(box[below, 1, 2], initial=0.0))
        return top - lo[2] + 0.005

    def drop_over(self, index: int, xy_m: np.ndarray) -> None:
        """Release object ``index`` with its planned orientation just clear of whatever lies
        beneath world (x, y) ``xy_m`` (2,), and step until it has landed."""
        quat = np.asarray(self.objects[index].drop_quat)
        self.drop(index, np.array([*xy_m, self.drop_height_m(index, xy_m, quat)]), quat)
        self._wait_landed(index)

    def wait_at_rest(self, index: int, tol: SettleTolerance) -> bool:
        """Step until object ``index`` alone is at rest (``tol``'s speeds; the rest of the
        world may still move) or ``tol.max_time_s`` has passed; return whether it is."""
        chunk = 25
        for _ in range(0, int(tol.max_time_s / self.model.opt.timestep), chunk):
            self.step(chunk)
            lin, ang = self.object_speeds(index)
            if lin < tol.linear_m_s and ang < tol.angular_rad_s:
                return True
        return False

    def _wait_landed(self, index: int, speed_m_s: float = 0.05, max_time_s: float = 0.6) -> None:
        """Step until object ``index`` has landed (slower than ``speed_m_s``, after a first
        0.1 s of fall) or ``max_time_s`` has passed."""
        dt = self.model.opt.timestep
        self.step(int(0.1 / dt))
        for _ in range(int((max_time_s - 0.1) / (10 * dt))):
            if (
                np.linalg.norm(self.data.qvel[self._dof_adr[index] : self._dof_adr[index] + 3])
                < speed_m_s
            ):
                return
            self.step(10)

    def build_piles(
        self,
        rng: np.random.Generator,
        tol: SettleTolerance,
        aim_cover: Callable[[int], np.ndarray | None] | None = None,
    ) -> bool:
        """Drop every object in rank order over its pile, then settle, re-dropping any
        that leave the workspace (:meth:`settle_inside`).

        Args:
            aim_cover: where an item covering target ``t`` should land, ``aim_cover(t)``
                (2,) world xy: what of that target still shows; None once it is hidden
                (then the item's planned heap point is used, so a hidden target is not
                buried deeper on purpose).

        Returns:
            whether the piles came to rest with every object inside the workspace.
        """
        for i in sorted(range(len(self.objects)), key=lambda k: self.objects[k].drop_rank):
            obj = self.objects[i]
            covers = obj.cover_of is not None and aim_cover is not None
            aim = aim_cover(obj.cover_of) if covers else None
            self.drop_over(i, np.asarray(obj.drop_xy_m) if aim is None else aim)
        return self.settle_inside(rng, tol)

    def settle_inside(self, rng: np.random.Generator, tol: SettleTolerance) -> bool:
        """Settle, re-dropping onto its pile any object that left the workspace (up to 3
        rounds); return whether the piles came to rest with every object inside it."""
        settled = self.settle(tol)
        for _ in range(3):
            fallen = np.flatnonzero(self.dropped & ~self.removed & ~self.on_table())
            if len(fallen) == 0:
                break
            log.debug("re-dropping %d objects that left the workspace", len(fallen))
            for i in fallen:
                pile = self.objects[i].pile
                xy = (
                    self.layout.centers_m[pile]
                    + rng.normal(scale=0.3, size=2) * self.layout.radii_m[pile]
                )
                self.drop_over(int(i), xy)
            settled = self.settle(tol)
        return settled and bool(np.all(self.on_table()))


def _data_fields(data: mujoco.MjData, model: mujoco.MjModel) -> dict[str, np.ndarray | float]:
    """The state of ``data`` a fresh MjData of ``model`` needs to step on bit for bit,
    copied: every array the model sizes (those the last step's contacts and constraints
    size are recomputed by the next), the time and the sleeping islands' counters."""
    fresh = mujoco.MjData(model)
    fields: dict[str, np.ndarray | float] = {n: getattr(data, n) for n in _AWAKE_COUNTS}
    for name in dir(data):
        value = None if name.startswith("_") else getattr(data, name)
        if isinstance(value, np.ndarray) and value.shape == getattr(fresh, name).shape:
            fields[name] = value.copy()
    return fields


#: MjData's numbers besides its arrays that say what sleeps (its others are sizes and
#: pointers into its own memory, set by every step).
_AWAKE_COUNTS = ("time", "nbody_awake", "nparent_awake", "ntree_awake", "nv_awake")
