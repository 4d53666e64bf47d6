"""The eight stage kinds: one typed protocol each, and the order the loop builds them in.

A stage is any object with the protocol's methods; :class:`StageBase` supplies the optional
ones (``reset``, ``close``). A stage is built by its factory as ``factory(params, context)``
with its validated pydantic ``params`` and a :class:`BuildContext`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from .types import (
    Action,
    Decision,
    EpisodeSpec,
    GoalStatus,
    LocalPlan,
    MarkerSet,
    NavigationGoal,
    Observation,
    PlannerInput,
    RenderedMap,
    Segmentation,
    SemanticMap,
    Subgoal,
)

#: Stage kinds in build order; earlier stages are visible to later factories.
STAGE_KINDS: tuple[str, ...] = (
    "environment",
    "segmenter",
    "marker_prompter",
    "mapper",
    "map_renderer",
    "task_decomposer",
    "local_planner",
    "planner",
)

#: Stages a recipe must name; every other stage may be ``null`` (turned off).
REQUIRED_STAGES: frozenset[str] = frozenset({"environment", "planner"})


@dataclass
class BuildContext:
    """What a stage factory may use besides its params.

    Attributes:
        seed: the recipe's seed.
        stages: the stages built so far, by kind (the environment is always first).
        recipe_name: the recipe's ``name``.
        stage_types: the registered name the recipe gives each stage kind (None when off),
            so a factory can check at build time a stage that is built after it.
        extras: free-form values a runner passes to factories (e.g. a device string).
    """

    seed: int
    stages: dict[str, Any] = field(default_factory=dict)
    recipe_name: str = ""
    stage_types: dict[str, str | None] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)


class StageBase:
    """Optional life-cycle methods with do-nothing defaults."""

    def reset(self, episode: EpisodeSpec) -> None:
        """Forget everything about the previous episode."""

    def close(self) -> None:
        """Release resources (renderers, model weights, sockets)."""


@runtime_checkable
class Environment(Protocol):
    """A benchmark: a split of episodes, a simulator that runs them, and their goal checks."""

    def episodes(self) -> list[EpisodeSpec]:
        """The split's episodes in a fixed order."""

    def categories(self) -> tuple[str, ...]:
        """The benchmark's category vocabulary (objects, receptacles, structure such as
        ``Floor``, ``Carpet``, ``Wall``), in a fixed order; segmenters and mappers use it."""

    def reset(self, episode: EpisodeSpec) -> Observation:
        """Load the episode's scene and return the first observation."""

    def step(self, action: Action) -> Observation:
        """Execute one low-level action; a failed action sets ``last_action_success=False``."""

    def goal_status(self) -> GoalStatus:
        """The episode's goal conditions as they stand now."""

    def close(self) -> None:
        """Release the simulator."""


@runtime_checkable
class Segmenter(Protocol):
    """Labels each pixel of an observation with a category and traversability."""

    def segment(self, observation: Observation) -> Segmentation: ...


@runtime_checkable
class MarkerPrompter(Protocol):
    """Draws numbered traversable markers on the view (the paper's eq. 1–2)."""

    def prompt(self, observation: Observation, segmentation: Segmentation | None) -> MarkerSet: ...


@runtime_checkable
class Mapper(Protocol):
    """Keeps the persistent top-down semantic map of an episode (eq. 3's M_t)."""

    def reset(self, episode: EpisodeSpec) -> None: ...

    def update(self, observation: Observation, segmentation: Segmentation | None) -> SemanticMap: ...


@runtime_checkable
class MapRenderer(Protocol):
    """Turns the semantic map into the image the planner sees (eq. 3's G_t)."""

    def render(self, semantic_map: SemanticMap, focus: Sequence[str] = ()) -> RenderedMap: ...


@runtime_checkable
class TaskDecomposer(Protocol):
    """Splits an episode's instruction into subgoals (the paper's Task Breakdown)."""

    def decompose(self, episode: EpisodeSpec) -> list[Subgoal]: ...


@runtime_checkable
class Planner(Protocol):
    """Chooses the next decision from the planner input (eq. 7–8)."""

    def reset(self, episode: EpisodeSpec) -> None: ...

    def decide(self, planner_input: PlannerInput) -> Decision: ...


@runtime_checkable
class LocalPlanner(Protocol):
    """Turns a navigation goal into the next low-level move on the semantic map."""

    def reset(self, episode: EpisodeSpec) -> None: ...

    def plan(
        self, semantic_map: SemanticMap, goal: NavigationGoal, observation: Observation
    ) -> LocalPlan: ...


#: The protocol each stage kind must satisfy.
STAGE_PROTOCOLS: dict[str, type] = {
    "environment": Environment,
    "segmenter": Segmenter,
    "marker_prompter": MarkerPrompter,
    "mapper": Mapper,
    "map_renderer": MapRenderer,
    "task_decomposer": TaskDecomposer,
    "local_planner": LocalPlanner,
    "planner": Planner,
}


def protocol_methods(kind: str) -> list[str]:
    """Names of the methods a stage of ``kind`` must have."""
    proto = STAGE_PROTOCOLS[kind]
    return sorted(
        name
        for name, value in vars(proto).items()
        if callable(value) and not name.startswith("_")
    )
