"""MJCF for a scenario: table, items, a floating parallel-jaw gripper and the wrist camera.

Contact settings are the ones measured to make piles of 40+ light items settle
(``shared/design/FACTS.md``): implicitfast, elliptic cones, impratio 10, noslip, condim 6,
small free-joint damping and sleeping.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fusebot.geometry import CameraIntrinsics, Workspace
from fusebot.sim.layout import ObjectSpec

#: Geom groups, used to render subsets; an object is moved to ``GROUP_ALONE`` while it is
#: rendered alone (:meth:`fusebot.sim.camera.WristCamera.segmentation`).
GROUP_TABLE, GROUP_DISTRACTOR, GROUP_TARGET, GROUP_GRIPPER, GROUP_ALONE = 0, 1, 2, 3, 4
#: Simulation step, seconds.
TIMESTEP_S = 0.002
#: Where the gripper waits when not grasping: above the camera, outside its view.
GRIPPER_PARK_M = (0.0, 0.0, 1.4)
#: Robotiq 2F-85 finger pads: half-thickness (closing axis), half-width, half-length, m.
PAD_HALF_M = (0.006, 0.011, 0.025)
#: Force the fingers squeeze with, N (2F-85 range: 20-235 N).
GRIP_FORCE_N = 20.0
#: Finger pad contacts and finger limits as a direct spring-damper (N/m, N s/m): MuJoCo's
#: default contacts are soft relative to body mass, and a 20 N squeeze on 0.1 kg fingers
#: would push the pads through a light item. The pads' ``priority`` makes their setting the
#: contact's (``solmix``, which mixed it in, is gone from MuJoCo 4.1).
PAD_SOLREF = "-20000 -80"
#: Finger closing speed, m/s per finger (2F-85: 20-150 mm/s).
FINGER_SPEED_M_S = 0.1
#: Rotor inertia of a soft item's ball joints, kg m^2: below a segment's own (~5e-6; the scene's
#: default, 1e-3, would make a 10 g segment swing like a flywheel).
SOFT_ARMATURE_KG_M2 = 1e-6
#: Force limit of the vertical axis, N: the gripper stalls on the pile rather than crushing it.
PUSH_FORCE_N = 25.0


def staging_pos_m(index: int) -> np.ndarray:
    """Where object ``index`` floats, contacts off, before it is dropped on the table."""
    return np.array([-3.0 - 0.3 * (index % 10), 0.3 * (index // 10), 0.5])


def _fmt(v: Sequence[float]) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _body_origins_m(obj: ObjectSpec) -> list[np.ndarray]:
    """(3,) item-frame origin of the body each part belongs to: its own joint point for a
    hinged part, its parent's body origin for a fixed one (the main part's is 0)."""
    origins: list[np.ndarray] = []
    for j, p in enumerate(obj.kind.parts):
        if j == 0:
            origins.append(np.zeros(3))
        else:
            origins.append(np.asarray(p.joint_m) if p.joint_m else origins[p.parent])
    return origins


def _object_xml(obj: ObjectSpec) -> tuple[str, str]:
    """(asset xml, body xml) for one item: a free body, and for a soft item a tree of
    bodies hinged on ball joints (rest shape: every joint at its identity)."""
    kind = obj.kind
    group = GROUP_TARGET if obj.is_target else GROUP_DISTRACTOR
    volumes = [float(np.prod(2 * p.half_extents_m)) for p in kind.parts]
    origins = _body_origins_m(obj)
    # The body each part's geom goes in: its own if hinged, else its parent's.
    body_of = [0] * len(kind.parts)
    for j, p in enumerate(kind.parts[1:], start=1):
        body_of[j] = j if p.joint_m else body_of[p.parent]
    geoms: dict[int, list[str]] = {}
    assets = []
    for j, (p, vol) in enumerate(zip(kind.parts, volumes, strict=True)):
        mass = kind.mass_kg * vol / sum(volumes)
        pos = np.asarray(p.pos_m) - origins[j]
        common = (
            f'name="{obj.name}_g{j}" pos="{_fmt(pos)}" quat="{_fmt(p.quat)}" mass="{mass:.6g}" '
            f'rgba="{_fmt(obj.rgba)}" group="{group}" condim="6" contype="0" conaffinity="0" '
            f'friction="{kind.friction:.3g} 0.01 0.01"'
        )
        if p.shape == "mesh":
            mesh = f"{obj.name}_mesh{j}"
            assets.append(f'<mesh name="{mesh}" vertex="{_fmt(np.ravel(p.vertices_m))}"/>')
            geom = f'<geom type="mesh" mesh="{mesh}" {common}/>'
        else:
            geom = f'<geom type="{p.shape}" size="{_fmt(p.size_m)}" {common}/>'
        geoms.setdefault(body_of[j], []).append(geom)

    def body(j: int) -> str:
        children = "".join(
            body(c) for c, p in enumerate(kind.parts) if c > 0 and p.joint_m and
            body_of[p.parent] == j
        )
        if j == 0:
            return (
                f'<body name="{obj.name}" pos="{_fmt(staging_pos_m(obj.index))}" gravcomp="1" '
                f'sleep="never"><joint name="{obj.name}_joint" type="free" damping="0.002"/>'
                f'{"".join(geoms[0])}{children}</body>'
            )
        joint = (
            f'<joint name="{obj.name}_j{j}" type="ball" '
            f'stiffness="{kind.bend_stiffness_nm_rad:.6g}" '
            f'damping="{kind.bend_damping_nms_rad:.6g}" range="0 {kind.max_bend_rad:.6g}" '
            f'armature="{SOFT_ARMATURE_KG_M2:.6g}"/>'
        )
        rel = origins[j] - origins[body_of[kind.parts[j].parent]]
        return (
            f'<body name="{obj.name}_b{j}" pos="{_fmt(rel)}" gravcomp="1">'
            f'{joint}{"".join(geoms[j])}{children}</body>'
        )

    return "".join(assets), body(0)


def _gripper_xml() -> str:
    px, py, pz = PAD_HALF_M
    finger = (
        '<body name="finger_{side}" pos="{x} 0 {pz}" gravcomp="1">'
        '<joint name="finger_{side}" type="slide" axis="{ax} 0 0" range="0 0.0425" damping="5" '
        'solreflimit="{solref}"/>'
        '<geom name="pad_{side}" type="box" size="{px} {py} {pz}" mass="0.1" '
        'friction="1.5 0.01 0.005" condim="6" solref="{solref}" priority="1" '
        'rgba="0.2 0.2 0.2 1" group="3"/></body>'
    )
    open_x = 0.0425 + px
    return (
        f'<body name="gripper" pos="{_fmt(GRIPPER_PARK_M)}" gravcomp="1">'
        '<joint name="grip_x" type="slide" axis="1 0 0" damping="60"/>'
        '<joint name="grip_y" type="slide" axis="0 1 0" damping="60"/>'
        '<joint name="grip_z" type="slide" axis="0 0 1" damping="60"/>'
        '<joint name="grip_yaw" type="hinge" axis="0 0 1" damping="5"/>'
        f'<geom name="palm" type="box" size="0.055 0.02 0.02" pos="0 0 {2 * pz + 0.02:.4g}" '
        'mass="0.9" rgba="0.3 0.3 0.35 1" group="3"/>'
        + finger.format(side="l", x=-open_x, ax=1, px=px, py=py, pz=pz, solref=PAD_SOLREF)
        + finger.format(side="r", x=open_x, ax=-1, px=px, py=py, pz=pz, solref=PAD_SOLREF)
        + "</body>"
    )


def _actuators_xml() -> str:
    f, p = GRIP_FORCE_N, PUSH_FORCE_N
    return (
        "<actuator>"
        '<position name="act_x" joint="grip_x" kp="3000" kv="250" forcerange="-60 60"/>'
        '<position name="act_y" joint="grip_y" kp="3000" kv="250" forcerange="-60 60"/>'
        f'<position name="act_z" joint="grip_z" kp="3000" kv="250" forcerange="-{p} {p}"/>'
        '<position name="act_yaw" joint="grip_yaw" kp="50" kv="5" forcerange="-5 5"/>'
        f'<position name="act_l" joint="finger_l" kp="2000" kv="20" forcerange="-{f} {f}"/>'
        f'<position name="act_r" joint="finger_r" kp="2000" kv="20" forcerange="-{f} {f}"/>'
        "</actuator>"
    )


def scene_xml(
    objects: Sequence[ObjectSpec], workspace: Workspace, intrinsics: CameraIntrinsics
) -> str:
    """The whole MJCF document for ``objects`` on a table under ``workspace``."""
    assets, bodies = zip(*(_object_xml(o) for o in objects), strict=True)
    sx, sy = workspace.size_m
    cx, cy, _ = workspace.center_m
    fovy = np.degrees(intrinsics.fovy_rad)
    return f"""<mujoco model="fusebot_world">
<compiler angle="radian" autolimits="true"/>
<option timestep="{TIMESTEP_S}" integrator="implicitfast" cone="elliptic" impratio="10"
        noslip_iterations="5" sleep_tolerance="1e-3"><flag sleep="enable"/></option>
<visual><global offwidth="{intrinsics.width}" offheight="{intrinsics.height}"/>
        <quality shadowsize="0" offsamples="0"/>
        <headlight ambient="0.25 0.25 0.25" diffuse="0.2 0.2 0.2" specular="0 0 0"/>
        <map znear="0.01" zfar="50"/></visual>
<statistic extent="2" center="0 0 0.2"/>
<default><joint armature="0.001"/></default>
<asset>{"".join(assets)}</asset>
<worldbody>
<light pos="0 0 2.5" dir="0 0 -1" diffuse="0.45 0.45 0.45" castshadow="false"/>
<light pos="1 -1 2" dir="-0.4 0.4 -0.8" diffuse="0.2 0.2 0.2" castshadow="false"/>
<geom name="floor" type="plane" size="5 5 0.1" pos="0 0 -0.75" rgba="0.4 0.4 0.4 1" group="0"/>
<geom name="table" type="box" size="{sx / 2 + 0.1:.4g} {sy / 2 + 0.1:.4g} 0.02"
      pos="{cx:.4g} {cy:.4g} -0.02" rgba="0.78 0.74 0.66 1" friction="0.8 0.005 0.002"
      condim="6" group="0"/>
<camera name="wrist" pos="0 0 0.6" fovy="{fovy:.6g}"/>
{"".join(bodies)}
{_gripper_xml()}
</worldbody>
{_actuators_xml()}
</mujoco>"""
