"""What the planner remembers: for the whole episode, and for the current subgoal only."""

from __future__ import annotations

from dataclasses import dataclass, field

Point = tuple[float, float]


@dataclass
class EpisodeMemory:
    """What lasts the episode."""

    scans: int = 0  # rotations in place taken to look around
    walked: list[Point] = field(default_factory=list)  # marker points walked to
    blocked: list[Point] = field(default_factory=list)  # marker points the local planner could not reach
    decisions_without_subgoal: int = 0  # decisions taken with no subgoal to pursue
    searched: list[Point] = field(default_factory=list)  # containers looked into (or skipped)
    checked: list[Point] = field(default_factory=list)  # usual places already looked at
    avoid: dict[str, list[Point]] = field(default_factory=dict)  # per category: places that proved useless
    placed: dict[str, list[Point]] = field(default_factory=dict)  # per category: where it put objects down
    last_marker: Point | None = None  # the marker point the previous decision walked to
    last_put: tuple[str, Point] | None = None  # (object, where) of the last PutObject, until its outcome
    last_target_world: Point | None = None  # where the last interaction's target was
    last_step: int = -1  # low-level step count at the previous decision
    initial_pitch: float | None = None  # camera pitch at the episode's start (the walking pitch)
    arrived: str | None = None  # category the local planner last brought the agent to
    inside_looks: int = 0  # camera tilts to look into the container just opened
    opened: tuple[str, Point, str] | None = None  # (container, where, looked for) opened while searching


@dataclass
class SubgoalMemory:
    """What resets when the subgoal changes (a new record per subgoal)."""

    key: tuple | None = None  # (subgoal index, subgoal) this record belongs to
    decisions: int = 0  # decisions spent on the subgoal
    failures: int = 0  # failed interactions
    looked: int = 0  # LookDown/LookUp taken to find a surface or a target out of view
    turns_to_face: int = 0  # turns to face a mapped target next to the agent
    explores: int = 0  # exploration decisions
    already: bool = False  # the environment said the subgoal's state already holds
    tilts: int = 0  # camera tilts to retry an interaction
    near_tries: int = 0  # decisions spent next to a mapped target or container that stays out of view
    prior_trips: int = 0  # trips to usual places
    unreachable: dict[str, int] = field(default_factory=dict)  # per category: failed navigates (the map grows)
