"""A rig's file: where its sensors sit on the tool, its clocks and its workspace (TOML).

.. code-block:: toml

    # The world frame is the table's: origin on its top, z up.
    [workspace]               # the region searched, meters
    x_m = [-0.4, 0.4]
    y_m = [-0.4, 0.4]
    height_m = 0.3

    [camera_in_tool]          # the hand-eye calibration: the camera's optical frame
    position_m = [0.0, 0.0, 0.08]       # (OpenCV: x right, y down, z forward) in the
    quaternion_xyzw = [0.0, 0.0, 0.0, 1.0]  # tool flange's frame

    [antenna]
    position_in_tool_m = [0.06, 0.0, 0.08]  # the antenna's phase center

    [clocks]
    reader_to_arm_s = 0.0     # added to the reader's timestamps
    quiet_s = 0.1             # the reader's silence that ends a move's reads

Bad input is an ``InputError`` of one line naming the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy.spatial.transform import Rotation

from fusebot.drivers.parts import RigCalibration
from fusebot.geometry import Workspace
from fusebot.validation import InputError, first_error, read_toml

Vector = tuple[float, float, float]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _WorkspaceSection(_Section):
    x_m: tuple[float, float]
    y_m: tuple[float, float]
    height_m: float = Field(0.30, gt=0)

    @model_validator(mode="after")
    def _ordered(self) -> _WorkspaceSection:
        for name in ("x_m", "y_m"):
            low, high = getattr(self, name)
            if not low < high:
                raise InputError(f"workspace.{name}: expected [min, max] with min < max")
        return self


class _PoseSection(_Section):
    position_m: Vector
    quaternion_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @model_validator(mode="after")
    def _unit(self) -> _PoseSection:
        if abs(np.linalg.norm(self.quaternion_xyzw) - 1.0) > 1e-3:
            raise InputError("camera_in_tool.quaternion_xyzw: not a unit quaternion")
        return self


class _AntennaSection(_Section):
    position_in_tool_m: Vector


class _ClocksSection(_Section):
    reader_to_arm_s: float = 0.0
    quiet_s: float = Field(0.1, gt=0, le=5.0)


class _RigFile(_Section):
    workspace: _WorkspaceSection
    camera_in_tool: _PoseSection
    antenna: _AntennaSection
    clocks: _ClocksSection = _ClocksSection()


def load_rig(path: str | Path) -> tuple[Workspace, RigCalibration]:
    """The workspace and the calibration of the rig file at ``path`` (module doc).

    Raises:
        InputError: no such file, not TOML, or a field missing or wrong (named).
    """
    try:
        rig = _RigFile.model_validate(read_toml(path, "rig"))
    except ValidationError as err:
        raise InputError(f"{path}: {first_error(err)}") from None
    w = rig.workspace
    T_tool_cam = np.eye(4)
    T_tool_cam[:3, :3] = Rotation.from_quat(rig.camera_in_tool.quaternion_xyzw).as_matrix()
    T_tool_cam[:3, 3] = rig.camera_in_tool.position_m
    calibration = RigCalibration(T_tool_cam, np.array(rig.antenna.position_in_tool_m),
                                 rig.clocks.reader_to_arm_s, rig.clocks.quiet_s)
    return Workspace(w.x_m[0], w.x_m[1], w.y_m[0], w.y_m[1], w.height_m), calibration
