"""The episode loop's eight stage kinds: one typed protocol each, and the order the loop builds them in.

Kinds outside the loop (the data engine's teachers, a trainer) are declared by their plugins
through ``step_register_kinds`` (:mod:`step_framework.kinds`).

A stage is any object with the protocol's methods; :class:`StageBase` supplies the optional
ones (``reset``, ``close``). A stage is built by its factory as ``factory(params, context)``
with its validated pydantic ``params`` and a :class:`BuildContext`.

Stages see an episode as its public :class:`~step_framework.types.Episode` (``reset``,
``decompose``, ``PlannerInput.episode``). A stage registered as *privileged* (the expert, the
oracle decomposer) gets the whole :class:`~step_framework.types.EpisodeSpec`, ground truth
included, in the same places; the environment always does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from pydantic import BaseModel

from .types import (
    Action,
    Episode,
    EpisodeSpec,
    GoalStatus,
    LocalPlan,
    MarkerSet,
    NavigationGoal,
    Observation,
    PlannerInput,
    PlannerReply,
    RenderedMap,
    Segmentation,
    SemanticMap,
    Subgoal,
)
from .vocabulary import Vocabulary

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


class StageCatalogue(Protocol):
    """The registered stages, as a factory sees them (a :class:`~step_framework.registry.StageRegistry`)."""

    def get(self, kind: str, name: str, where: str = "") -> Any:
        """The ``StageSpec`` of stage ``name`` of ``kind``; a UserError if there is none."""


@dataclass
class BuildContext:
    """What a stage factory may use besides its params.

    The runner fills every field before the first factory runs, except ``stages``, which
    grows as stages are built, and ``environment_vocabulary`` and ``environment_settings``,
    set once the environment is. A factory that builds a stage inside itself (a wrapper)
    looks it up in ``registry``. Only privileged factories (an expert) see the built stages,
    the environment's params and the whole registry: the environment holds the ground truth
    (its params rebuild the split), so every other factory gets ``stages`` empty, a registry
    without environments or privileged stages, and ``stage_params`` holding its own params
    and those of the kinds its registration ``reads`` (a decomposer sharing its planner's
    model); it reads the household facts through :meth:`vocabulary` (for it the environment's
    :meth:`Vocabulary.public` record, no held-out phrases) and the agent's body (rotation step, …)
    in ``environment_settings``.

    Attributes:
        seed: the recipe's seed.
        recipe_name: the recipe's ``name``.
        registry: the registered stages, to build nested stages with.
        stage_types: the registered name the recipe gives each stage kind (None when off).
        stage_params: validated params by stage kind: this factory's own and those it
            ``reads`` (every kind the recipe turns on, for privileged factories).
        stages: the stages built so far, by kind (privileged factories only).
        environment_vocabulary: the built environment's :meth:`Environment.vocabulary` (its
            public copy for factories that are not privileged).
        environment_settings: the built environment's public settings
            (:func:`environment_settings`), e.g. ``{"rotate_step_deg": 30.0}``.
        threads: CPU threads this worker's native thread pools may use
            (:func:`step_framework.threads.thread_budget`); a factory caps the pools it owns.
    """

    seed: int
    recipe_name: str = ""
    registry: StageCatalogue | None = None
    stage_types: dict[str, str | None] = field(default_factory=dict)
    stage_params: dict[str, BaseModel] = field(default_factory=dict)
    stages: dict[str, Any] = field(default_factory=dict)
    environment_vocabulary: Vocabulary | None = None
    environment_settings: dict[str, Any] = field(default_factory=dict)
    threads: int | None = None

    def vocabulary(self) -> Vocabulary | None:
        """The built environment's household facts (None before it is built)."""
        if self.environment_vocabulary is not None:
            return self.environment_vocabulary
        environment = self.stages.get("environment")
        return environment.vocabulary() if environment is not None else None


class StageBase:
    """Optional life-cycle methods with do-nothing defaults."""

    def reset(self, episode: Episode) -> None:
        """Forget everything about the previous episode."""

    def close(self) -> None:
        """Release resources (renderers, model weights, sockets)."""


@runtime_checkable
class Environment(Protocol):
    """A benchmark: a split of episodes, a simulator that runs them, and their goal checks."""

    def episodes(self) -> list[EpisodeSpec]:
        """The split's episodes in a fixed order."""

    def vocabulary(self) -> Vocabulary:
        """The benchmark's household facts: categories in a fixed order and what they afford.

        The one source every other stage reads (segmenters, mappers, decomposers, planners).
        The whole record, ``held_out`` phrases included: the runner gives stages that are not
        privileged its :meth:`~step_framework.vocabulary.Vocabulary.public` copy."""

    def reset(self, episode: EpisodeSpec) -> Observation:
        """Load the episode's scene and return the first observation."""

    def step(self, action: Action) -> Observation:
        """Execute one low-level action; a failed action sets ``last_action_success=False``."""

    def goal_status(self, stopped: bool) -> GoalStatus:
        """The episode's goal conditions as they stand now.

        :param stopped: True when the planner declared the task done with ``stop`` (the loop's
            stop reason ``"stop"``); False when a limit ended the episode (steps, failed actions,
            decisions), the last subgoal ended with an interaction, or the episode is still
            running. Benchmarks whose success needs the agent's own stop (ObjectNav: stop
            within reach of a visible target) count that condition only when it is True; others
            (ALFRED) evaluate their conditions whatever the ending and ignore it."""

    def close(self) -> None:
        """Release the simulator.

        Optional capabilities (not part of the protocol, found with ``getattr``): an environment
        whose episodes the STEP-CoT data engine distils also offers ``scene_objects()`` (a list
        of :class:`~step_framework.types.SceneObject`, the ground truth of the current scene),
        and a privileged ``expert`` planner drives its expert trajectories. What stages that
        are not privileged may read of it: ``public_info_keys()``, the keys of
        ``Observation.info`` they see (none when absent; :func:`public_info_keys`), and
        ``public_settings()``, facts about the agent any stage may know, such as
        ``rotate_step_deg`` (:func:`environment_settings`)."""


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

    def reset(self, episode: Episode) -> None: ...

    def update(self, observation: Observation, segmentation: Segmentation | None) -> SemanticMap: ...


@runtime_checkable
class MapRenderer(Protocol):
    """Turns the semantic map into the image the planner sees (eq. 3's G_t)."""

    def render(self, semantic_map: SemanticMap, focus: Sequence[str] = ()) -> RenderedMap: ...


@runtime_checkable
class TaskDecomposer(Protocol):
    """Splits an episode's instruction into subgoals (the paper's Task Breakdown)."""

    def decompose(self, episode: Episode) -> list[Subgoal]: ...


@runtime_checkable
class Planner(Protocol):
    """Chooses the next decision from the planner input (eq. 7–8)."""

    def reset(self, episode: Episode) -> None: ...

    def decide(self, planner_input: PlannerInput) -> PlannerReply: ...


@runtime_checkable
class LocalPlanner(Protocol):
    """Turns a navigation goal into the next low-level move on the semantic map."""

    def reset(self, episode: Episode) -> None: ...

    def plan(
        self, semantic_map: SemanticMap, goal: NavigationGoal, observation: Observation
    ) -> LocalPlan: ...


def public_info_keys(environment: Any) -> frozenset[str]:
    """The keys of ``Observation.info`` that ``environment`` lets every stage read: its
    ``public_info_keys()``, or none when it declares none."""
    declared = getattr(environment, "public_info_keys", None)
    return frozenset(declared()) if callable(declared) else frozenset()


def environment_settings(environment: Any) -> dict[str, Any]:
    """What ``environment`` lets every factory know about the agent: its ``public_settings()``,
    or nothing when it declares none."""
    declared = getattr(environment, "public_settings", None)
    return dict(declared()) if callable(declared) else {}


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


def methods_of(protocol: type) -> list[str]:
    """Names of the public methods a ``Protocol`` class declares, sorted."""
    return sorted(name for name, value in vars(protocol).items() if callable(value) and not name.startswith("_"))


def protocol_methods(kind: str) -> list[str]:
    """Names of the methods a stage of the loop's ``kind`` must have (other kinds:
    :meth:`~step_framework.kinds.KindRegistry.methods`)."""
    return methods_of(STAGE_PROTOCOLS[kind])
