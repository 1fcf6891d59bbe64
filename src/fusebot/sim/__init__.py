"""The simulated world that stands in for the robot (MuJoCo).

Knows the ground truth; only :mod:`fusebot.bench`, :mod:`fusebot.envs` and the CLI may
import it. MuJoCo's GL
backend is chosen here, before ``mujoco`` is imported: EGL (Mesa, headless) unless the user
set ``MUJOCO_GL``, and OSMesa where no EGL library is installed.
"""

import ctypes.util
import os

if "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"
