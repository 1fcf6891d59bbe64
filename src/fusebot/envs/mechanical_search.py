"""Mechanical search as a Gymnasium environment: find and retrieve the target from a pile.

An episode is one world of a scenario (its seed from ``reset(seed=...)``), scanned as the
searcher scans it (:func:`~fusebot.search.run_scan`: the camera's views and the reader
all along the square path). Then each step is one grasp.

**Action**: a top-down grasp, ``Box(5)`` = (x, y, z) of the point between the finger tips
at the bottom of the approach (world frame, m, within the workspace), the closing axis'
yaw about world z (rad, in [-pi, pi]) and the opening (m, in [0.01, 0.085]); an action
outside these bounds is refused (``InputError``; wrap the env in Gymnasium's
``ClipAction`` to clip). A grasp, not a
mask of the current segmentation: a policy then brings its own segmentation and grasp
network (or none), and is scored by the same physics as every policy of the benchmark.
After the grasp the camera looks down again from over the grasp point, as the searcher
does.

**Observation** (``Dict``):

- ``rgb`` (H, W, 3) uint8 and ``depth_m`` (H, W) float32 (meters along the optical axis,
  0 for no return) of the current view; ``camera_pose`` (4, 4) ``T_world_cam`` (OpenCV
  camera frame). Intrinsics are in ``info["intrinsics"]`` (fx, fy, cx, cy).
- the RF reads so far, the newest ``max_reads`` of them, oldest first, padded at the end:
  ``rf_count`` (number of valid rows), ``rf_tag`` (M,) int64 index into
  ``info["epcs"]`` (-1 padding), ``rf_antenna_m`` (M, 3), ``rf_frequency_hz`` (M,),
  ``rf_phase_rad`` (M,) in [0, 2 pi), ``rf_rssi_dbm`` (M,). ``info["target_epc"]`` is the
  (first) target's EPC when it is tagged.
- ``targets_left`` (K,) int8: 1 for each target of the order still on the table (one
  target: K = 1). ``info["targets"]`` describes them (kind, color, EPC or None), in order.

**Reward and termination** match the benchmark (the limits of ``config.episode``,
:class:`~fusebot.search.episode.EpisodeConfig`):
every grasp costs ``1 / max_actions``; a grasp that carries a target off the table earns
1 per target (ground truth, as the benchmark scores it), and the last one terminates;
``max_consecutive_failures`` grasps in a row that hold nothing terminate; after
``max_actions`` grasps per target the episode is truncated. A return is the targets
retrieved less ``actions / max_actions``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fusebot.bench.config import RunConfig
from fusebot.geometry import D415_640x480, pose_look_down
from fusebot.robot import MAX_OPENING_M, GraspCommand, RFIDReads, RGBDFrame
from fusebot.search import run_scan
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict
from fusebot.validation import InputError

#: Smallest opening an action may ask for, m.
MIN_OPENING_M = 0.01
#: The action's components, and how far outside its bounds one may lie (float32 rounding)
#: before :meth:`MechanicalSearchEnv.step` refuses it instead of clipping it.
ACTION_NAMES = ("x_m", "y_m", "z_m", "yaw_rad", "opening_m")
ACTION_TOLERANCE = 1e-6
#: Worlds tried per reset: a scenario seed whose world cannot be built is replaced by the
#: next one derived from it, the same way every time.
MAX_BUILD_TRIES = 8
#: Largest number of distinct tags an episode's ``info["epcs"]`` indexes.
MAX_TAGS = 64
#: Bound of every length in the observation (depth, poses, antenna positions), m.
MAX_RANGE_M = 10.0


class MechanicalSearchEnv(gym.Env):
    """See the module docstring.

    Args:
        scenario: a bundled scenario's name, a TOML file, or a
            :class:`~fusebot.sim.scenario.Scenario`; each reset replaces its seed.
        targets: an order to search for instead of the scenario's target(s): catalog
            kinds, or :class:`~fusebot.sim.scenario.TargetSpec` fields (``{"kind":
            "tape_roll", "tagged": True}``), at most three.
        config: the world's and the episode's settings (:class:`~fusebot.bench.config.RunConfig`,
            default the benchmark's; a TOML file's: ``load_config``): the reader, channel,
            camera noise and motion of the world, and the limits (``max_actions``,
            ``max_consecutive_failures``, ``view_height_m``).
        max_reads: RF reads kept in the observation (the newest).
        render_mode: None or ``"rgb_array"`` (the current view).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, scenario: str | Scenario = "paper-1pile",
                 config: RunConfig | None = None, max_reads: int = 16384,
                 render_mode: str | None = None,
                 targets: list[str | dict] | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode: None or 'rgb_array', got {render_mode!r}")
        if max_reads < 1:
            raise InputError(f"max_reads: must be >= 1, got {max_reads}")
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        if targets is not None:
            specs = [{"kind": t} if isinstance(t, str) else t for t in targets]
            self.scenario = scenario_from_dict(
                self.scenario.model_dump(exclude={"target", "target_tagged", "target_visibility"})
                | {"targets": specs}, "targets")
        self.n_targets = len(self.scenario.order())
        self.config = config or RunConfig()
        self.max_reads = max_reads
        self.render_mode = render_mode
        self._robot: SimRobot | None = None
        ws = self.scenario.workspace
        self.action_space = spaces.Box(
            np.array([ws.x_min_m, ws.y_min_m, 0.0, -np.pi, MIN_OPENING_M], np.float32),
            np.array([ws.x_max_m, ws.y_max_m, ws.height_m, np.pi, MAX_OPENING_M], np.float32),
        )
        h, w = D415_640x480.height, D415_640x480.width
        m = max_reads
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth_m": spaces.Box(0.0, MAX_RANGE_M, (h, w), np.float32),
            "camera_pose": spaces.Box(-MAX_RANGE_M, MAX_RANGE_M, (4, 4), np.float64),
            "rf_count": spaces.Box(0, m, (), np.int64),
            "rf_tag": spaces.Box(-1, MAX_TAGS - 1, (m,), np.int64),
            "rf_antenna_m": spaces.Box(-MAX_RANGE_M, MAX_RANGE_M, (m, 3), np.float32),
            "rf_frequency_hz": spaces.Box(0.0, 6e9, (m,), np.float64),
            "rf_phase_rad": spaces.Box(0.0, 2 * np.pi, (m,), np.float32),
            "rf_rssi_dbm": spaces.Box(-150.0, 30.0, (m,), np.float32),
            "targets_left": spaces.MultiBinary(self.n_targets),
        })

    # -- Gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.close()
        base = int(self.np_random.integers(2**31)) if seed is None else int(seed)
        self._robot = self._build(base)
        scan = run_scan(self._robot)
        self._reads = scan.reads
        self._frame = scan.frames[-1]
        database = self._robot.tag_database()
        self._epcs = sorted({*(t.epc for t in database), *scan.reads.epc.tolist()})[:MAX_TAGS]
        self._actions = self._failures = self._retrieved = 0
        return self._observation(), self._info()

    def step(self, action):
        if self._robot is None:
            raise RuntimeError("step: call reset first")
        a = np.asarray(action, dtype=float)
        if a.shape != (5,) or not np.all(np.isfinite(a)):
            raise InputError(f"action: expected 5 finite numbers, got {a.shape} {a.tolist()}")
        low, high = self.action_space.low, self.action_space.high
        outside = (a < low - ACTION_TOLERANCE) | (a > high + ACTION_TOLERANCE)
        if outside.any():
            k = int(np.argmax(outside))
            raise InputError(f"action: {ACTION_NAMES[k]} {a[k]:.4g} is outside [{low[k]:.4g}, "
                             f"{high[k]:.4g}] (gymnasium.wrappers.ClipAction clips actions)")
        a = np.clip(a, low, high)  # float32 bounds, by a rounding at most
        robot, world = self._robot, self._robot.generated.world
        feedback = robot.grasp(GraspCommand(tuple(a[:3]), float(a[3]), float(a[4])))
        self._actions += 1
        self._failures = 0 if feedback.holding else self._failures + 1
        limits = self.config.episode
        robot.move_camera(pose_look_down(np.array([a[0], a[1], limits.view_height_m])))
        self._frame = robot.capture()
        self._reads = RFIDReads.concatenate([self._reads, robot.read_rfid()])
        retrieved = int(world.removed[world.target_indices].sum())
        reward = float(retrieved - self._retrieved) - 1.0 / limits.max_actions
        self._retrieved = retrieved
        success = retrieved == self.n_targets
        terminated = success or self._failures >= limits.max_consecutive_failures
        truncated = not terminated and self._actions >= limits.max_actions * self.n_targets
        info = self._info() | {"holding": feedback.holding,
                               "finger_width_m": feedback.finger_width_m,
                               "lifted": [world.objects[i].name
                                          for i in robot.outcomes[-1].lifted]}
        return self._observation(), reward, terminated, truncated, info

    def render(self):
        return None if self._robot is None else self._frame.rgb.copy()

    def close(self) -> None:
        if self._robot is not None:
            self._robot.close()
            self._robot = None

    # -- internals -------------------------------------------------------------------------

    def _build(self, seed: int) -> SimRobot:
        """The robot in the world of the scenario with ``seed``, or with the next seed
        derived from it when that world cannot be built."""
        reason = ""
        for attempt in range(MAX_BUILD_TRIES):
            world_seed = seed if attempt == 0 else int(
                np.random.SeedSequence([seed, attempt]).generate_state(1)[0] >> 1)
            scenario = self.scenario.model_copy(update={"seed": world_seed})
            try:
                return self.config.sim_robot(scenario)
            except ScenarioError as error:
                reason = str(error)
        raise RuntimeError(f"reset: no world of {MAX_BUILD_TRIES} seeds from {seed}: {reason}")

    def _observation(self) -> dict[str, np.ndarray]:
        frame: RGBDFrame = self._frame
        reads = self._reads
        keep = slice(max(len(reads) - self.max_reads, 0), len(reads))
        n, m = keep.stop - keep.start, self.max_reads
        index = {epc: i for i, epc in enumerate(self._epcs)}

        def padded(values, fill, dtype, shape=()):
            out = np.full((m, *shape), fill, dtype=dtype)
            out[:n] = values[keep]
            return out

        tags = np.array([index.get(e, -1) for e in reads.epc[keep]], dtype=np.int64)
        world = self._robot.generated.world
        return {
            "rgb": frame.rgb.copy(),
            "depth_m": np.clip(np.nan_to_num(frame.depth_m, nan=0.0), 0.0, MAX_RANGE_M
                               ).astype(np.float32),
            "camera_pose": np.asarray(frame.T_world_cam, dtype=np.float64).copy(),
            "rf_count": np.array(n, dtype=np.int64),
            "rf_tag": np.concatenate([tags, np.full(m - n, -1, np.int64)]),
            "rf_antenna_m": padded(reads.antenna_m, 0.0, np.float32, (3,)),
            "rf_frequency_hz": padded(reads.frequency_hz, 0.0, np.float64),
            "rf_phase_rad": padded(np.mod(reads.phase_rad, 2 * np.pi), 0.0, np.float32),
            "rf_rssi_dbm": padded(reads.rssi_dbm, 0.0, np.float32),
            "targets_left": (~world.removed[world.target_indices]).astype(np.int8),
        }

    def _info(self) -> dict[str, Any]:
        robot = self._robot
        k = robot.intrinsics
        order = robot.target_descriptions()
        world = robot.generated.world
        kinds = [world.objects[i].kind.name for i in world.target_indices]
        return {"epcs": list(self._epcs), "target_epc": order[0].epc, "n_actions": self._actions,
                "targets": [{"kind": kind, "color": t.color, "epc": t.epc}
                            for kind, t in zip(kinds, order, strict=True)],
                "success": bool(world.removed[world.target_indices].all()),
                "scenario_seed": robot.scenario.seed,
                "intrinsics": (k.fx, k.fy, k.cx, k.cy)}
