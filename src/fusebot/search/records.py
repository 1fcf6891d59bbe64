"""What an episode records: one :class:`ActionRecord` per grasp in its
:class:`EpisodeResult`, plain JSON types once ``to_json`` is called."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass
class ActionRecord:
    """One grasp; ``target``, for a target grasp, which target of the order it aimed at
    (0 for a single target). The ground truth is filled in by the benchmark runner: ``lifted``, the
    items the grasp carried off; ``empty_cause``, why it carried none; ``truth``, how the
    grasp went (the simulator's trace of it, items by name). ``planning_time_s`` is the
    searcher's whole step in this machine's seconds: the choice (each look's perception and
    map update, RF tracking, the policy) and the update after the grasp (the changed box,
    the RF map, the next view's perception), not the robot's calls nor ``on_step``."""

    index: int
    kind: str  # "target" or "extract"
    mask: int
    score: float
    grasp_quality: float
    position_m: list[float]
    yaw_rad: float
    opening_m: float
    holding: bool
    finger_width_m: float
    target_visible_after: bool
    planning_time_s: float
    fallback: str | None = None
    target: int | None = None
    lifted: list[str] = field(default_factory=list)
    empty_cause: str | None = None
    truth: dict = field(default_factory=dict)


@dataclass
class EpisodeResult:
    """Serializable record of an episode (``asdict`` gives plain JSON types).

    ``motion_time_s`` is the robot's motion (its clock); ``planning_time_s`` this machine's
    wall time in the searcher's own compute (perception, mapping, localization, policy);
    ``robot_time_s`` the wall time spent waiting inside the robot's calls (on the simulated
    robot: rendering, physics and the RF channel), which planning excludes;
    ``robot_errors`` the calls the robot could not complete (each tried once more);
    ``motion_parts_s`` the motion split by what it was for
    (:data:`~fusebot.search.timed_robot.MOTION_PARTS`: the scan, the looks over the work
    areas, the grasps with their trips to the bin, the views from over each grasp),
    summing to ``motion_time_s``. Per target of the order:
    ``believed_retrieved``, whether the searcher struck it off (a grasp of it held and it
    left the view), and ``retrieved``, the truth the benchmark fills in (it is in the bin);
    ``success`` is every target retrieved. ``truth`` is what the benchmark knows of the
    world as the search began (``targets_xy_m``: each target's (x, y), meters), empty
    elsewhere.
    """

    policy: str
    scenario: str
    seed: int
    success: bool = False
    believed_success: bool = False
    failure_reason: str | None = None
    n_actions: int = 0
    motion_time_s: float = 0.0
    planning_time_s: float = 0.0
    robot_time_s: float = 0.0
    robot_errors: int = 0
    motion_parts_s: dict[str, float] = field(default_factory=dict)
    oracle_actions: int | None = None
    believed_retrieved: list[bool] = field(default_factory=list)
    retrieved: list[bool] = field(default_factory=list)
    actions: list[ActionRecord] = field(default_factory=list)
    truth: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return asdict(self)
