"""The episode loop: from the environment's observation to the next action, in one place.

Per decision step: segment the view, update the map, draw markers, render the map, ask the
planner, then execute its decision — a marker or a mapped category through the local planner
(re-planning after every low-level move), a base action or an interaction directly. Every
low-level action is followed by segmentation and a map update so the map stays current.

Besides the counters of :class:`EpisodeResult`, the loop leaves in ``result.extra``:

* ``failures``: how often each :class:`FailureCode` occurred, by its value (a failed low-level
  action counts its environment's code, :attr:`FailureCode.OTHER` when none was given; a
  decision the local planner could not carry out counts its own code), e.g.
  ``{"not_visible": 3, "unreachable": 1}``;
* ``subgoal_index``: how many subgoals were finished when the episode ended, and ``subgoals``
  how many the decomposer gave (both 0 without a decomposer);
* ``trajectory``: the fingerprint of every decision and low-level action
  (:mod:`step_framework.fingerprint`): equal fingerprints, equal trajectories.

``step-report`` derives each failed episode's failure mode from these (see
:mod:`step_framework.report.failures`).
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field, fields
from typing import Any

from .contract import StageChecks, StageContractError
from .disk import DiskFull
from .fingerprint import EXTRA_KEY as TRAJECTORY_KEY
from .fingerprint import TrajectoryFingerprint
from .observer import EpisodeObserver
from .run_info import RunInfo
from .stages import (
    Environment,
    LocalPlanner,
    MapRenderer,
    Mapper,
    MarkerPrompter,
    Planner,
    Segmenter,
    TaskDecomposer,
    public_info_keys,
)
from .types import (
    Action,
    Decision,
    Episode,
    EpisodeResult,
    EpisodeSpec,
    FailureCode,
    MarkerSet,
    NavigationGoal,
    Observation,
    PlannerInput,
    Segmentation,
    SemanticMap,
    Subgoal,
    ends_subgoal,
)


@dataclass(frozen=True)
class Limits:
    """When an episode ends regardless of the planner (ALFRED: 1000 steps, 10 failures)."""

    max_steps: int = 1000
    max_failed_actions: int = 10
    max_local_steps: int = 40


class EpisodeAborted(Exception):
    """Raised inside the loop when a limit ends the episode."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass
class Stages:
    """The built stages of a run; any but ``environment`` and ``planner`` may be None."""

    environment: Environment
    planner: Planner
    segmenter: Segmenter | None = None
    marker_prompter: MarkerPrompter | None = None
    mapper: Mapper | None = None
    map_renderer: MapRenderer | None = None
    task_decomposer: TaskDecomposer | None = None
    local_planner: LocalPlanner | None = None
    #: kinds whose stage is registered as privileged: they see the episode's ground truth
    privileged: frozenset[str] = frozenset()
    #: the registered name of each kind's stage (the recipe's ``type:``), for error messages
    names: dict[str, str | None] = field(default_factory=dict)

    def all(self) -> list[Any]:
        """The stages that are on, in field order."""
        return [stage for _, stage in self.on()]

    def on(self) -> list[tuple[str, Any]]:
        """(kind, stage) of every stage that is on, in field order."""
        return [(f.name, stage) for f in fields(self) if f.name not in _NOT_STAGES and (stage := getattr(self, f.name)) is not None]

    def view(self, kind: str, episode: EpisodeSpec) -> Episode:
        """What ``kind``'s stage may see of ``episode``: all of it if privileged, else its public part."""
        return episode if kind in self.privileged or kind == "environment" else episode.public()


_NOT_STAGES = frozenset({"privileged", "names"})


@dataclass(frozen=True)
class Outcome:
    """How a decision's execution went: ``failure`` is None when it succeeded."""

    failure: FailureCode | None = None
    feedback: str = ""

    @property
    def succeeded(self) -> bool:
        return self.failure is None


SUCCEEDED = Outcome()


@dataclass
class _Perception:
    observation: Observation  # as the environment gave it (ground truth included)
    public: Observation  # without its ground-truth fields, for stages that are not privileged
    segmentation: Segmentation | None = None
    semantic_map: SemanticMap | None = None


def _count_failure(r: EpisodeResult, code: FailureCode) -> None:
    """Count one occurrence of ``code`` in ``r.extra["failures"]`` (see the module doc)."""
    counts = r.extra.setdefault("failures", {})
    counts[code.value] = counts.get(code.value, 0) + 1


def perceive(stages: Stages, observation: Observation, checks: StageChecks | None = None) -> _Perception:
    """Segment and map one observation; stages that are not privileged see it without its ground truth."""
    # instance ids and undeclared info keys only for privileged stages (gt, expert)
    public = observation.without_ground_truth(public_info_keys(stages.environment))
    call = (checks or StageChecks(stages.names)).call

    def seen(kind: str) -> Observation:
        return observation if kind in stages.privileged else public

    segmenter, mapper = stages.segmenter, stages.mapper
    segmentation = call("segmenter", segmenter, "segment", seen("segmenter")) if segmenter else None
    semantic_map = call("mapper", mapper, "update", seen("mapper"), segmentation) if mapper else None
    return _Perception(observation, public, segmentation, semantic_map)


class EpisodeRunner:
    """Runs one episode with a fixed set of stages and reports its :class:`EpisodeResult`.

    ``observer`` is told what the life-cycle hooks are told, for this runner only (see
    :mod:`.observer`)."""

    def __init__(
        self, stages: Stages, hook: Any, run: RunInfo, limits: Limits, observer: EpisodeObserver | None = None
    ) -> None:
        self.stages = stages
        self.hook = hook
        self.run = run
        self.limits = limits
        self.observer = observer or EpisodeObserver()
        self.checks = StageChecks(stages.names)
        self._trace = TrajectoryFingerprint()

    # -- perception --------------------------------------------------------------------

    def _perceive(self, observation: Observation) -> _Perception:
        return perceive(self.stages, observation, self.checks)

    # -- acting ------------------------------------------------------------------------

    def _environment(self, r: EpisodeResult, method: str, argument: Any) -> Observation:
        """The environment's ``reset`` or ``step``, its time counted into ``r.environment_s``."""
        began = time.perf_counter()
        try:
            return self.checks.call("environment", self.stages.environment, method, argument)
        finally:
            r.environment_s += time.perf_counter() - began

    def _act(self, episode: EpisodeSpec, action: Action, now: _Perception, r: EpisodeResult) -> _Perception:
        if r.steps >= self.limits.max_steps:
            raise EpisodeAborted("max_steps")
        before = now.observation.pose
        observation = self._environment(r, "step", action)
        r.steps += 1
        self._trace.action(action, observation)
        after = observation.pose
        r.path_length_m += math.hypot(after.x - before.x, after.y - before.y)
        if not observation.last_action_success:
            r.failed_actions += 1
            _count_failure(r, observation.last_action_failure or FailureCode.OTHER)
        self.hook.step_after_action(run=self.run, episode=episode, action=action, observation=observation)
        self.observer.after_action(episode, action, observation)
        if r.failed_actions >= self.limits.max_failed_actions:
            raise EpisodeAborted("max_failed_actions")
        return self._perceive(observation)

    def _navigate(
        self, episode: EpisodeSpec, goal: NavigationGoal, now: _Perception, r: EpisodeResult
    ) -> tuple[_Perception, Outcome]:
        """Follow the local planner towards ``goal``; returns how it went."""
        local = self.stages.local_planner
        if local is None or now.semantic_map is None:
            raise RuntimeError(
                "the planner chose a navigation goal but the recipe has no local_planner and mapper"
            )
        for _ in range(self.limits.max_local_steps):
            plan = self.checks.call("local_planner", local, "plan", now.semantic_map, goal, now.public)
            if plan.status == "reached":
                return now, SUCCEEDED
            if plan.status == "unreachable":
                _count_failure(r, FailureCode.UNREACHABLE)
                return now, Outcome(FailureCode.UNREACHABLE, plan.message or "goal unreachable on the current map")
            if not plan.action:
                raise RuntimeError(f"local planner {type(local).__name__} answered 'move' without an action")
            now = self._act(episode, Action(plan.action), now, r)
        _count_failure(r, FailureCode.NOT_REACHED)
        return now, Outcome(FailureCode.NOT_REACHED, f"goal not reached after {self.limits.max_local_steps} moves")

    def _interaction_action(self, decision: Decision, now: _Perception) -> Action:
        mask = None
        seg = now.segmentation
        if decision.target_id is None and seg is not None:
            height, width = seg.class_ids.shape
            pixel = decision.target_pixel
            if pixel is not None and seg.instance_ids is not None:
                u, v = pixel
                instance = int(seg.instance_ids[v, u]) if 0 <= u < width and 0 <= v < height else 0
                mask = seg.instance_ids == instance if instance else None
            elif decision.target:
                category_mask = seg.mask_of(decision.target)
                mask = category_mask if category_mask.any() else None
        return Action(str(decision.action), object_id=decision.target_id, mask=mask)

    def _execute(
        self, episode: EpisodeSpec, decision: Decision, markers: MarkerSet | None, now: _Perception, r: EpisodeResult
    ) -> tuple[_Perception, Outcome]:
        """Execute a non-stop decision; returns the new perception and how it went."""
        if decision.kind == "marker":
            if markers is None or decision.marker_id not in markers.markers:
                _count_failure(r, FailureCode.MARKER_NOT_IN_VIEW)
                return now, Outcome(FailureCode.MARKER_NOT_IN_VIEW, f"marker {decision.marker_id} is not on the current view")
            x, y, _ = markers.world_point(int(decision.marker_id))
            return self._navigate(episode, NavigationGoal(point=(x, y)), now, r)
        if decision.kind == "navigate":
            return self._navigate(episode, NavigationGoal(category=decision.target), now, r)
        if decision.kind == "base_action":
            now = self._act(episode, Action(str(decision.action)), now, r)
        elif decision.kind == "interaction":
            now = self._act(episode, self._interaction_action(decision, now), now, r)
        else:
            raise ValueError(f"unknown decision kind {decision.kind!r}")
        observation = now.observation
        if observation.last_action_success:
            return now, SUCCEEDED
        failure = observation.last_action_failure or FailureCode.OTHER
        return now, Outcome(failure, observation.last_action_message or "action failed")

    # -- the loop ----------------------------------------------------------------------

    def run_episode(self, episode: EpisodeSpec) -> EpisodeResult:
        """Run ``episode`` to its end; an exception inside it is recorded, not raised."""
        s = self.stages
        result = EpisodeResult(episode.episode_id, episode.task_type, expert_length=episode.expert_length,
                               shortest_path_m=episode.shortest_path_m)
        started = time.perf_counter()
        self._trace = TrajectoryFingerprint()
        try:
            result.stop_reason = self._loop(episode, result)
        except EpisodeAborted as aborted:
            result.stop_reason = aborted.reason
        except (StageContractError, DiskFull):  # every episode would fail the same way: the run stops
            raise
        except Exception:  # one broken episode must not end the run
            result.stop_reason = "error"
            result.error = traceback.format_exc()
        try:
            status = self.checks.call("environment", s.environment, "goal_status", stopped=result.stop_reason == "stop")
            result.success = bool(status.success) and result.error is None
            result.conditions_met = int(status.conditions_met)
            result.conditions_total = int(status.conditions_total)
            for key, value in status.extra.items():  # the environment's facts never replace the loop's
                result.extra.setdefault(key, value)
        except (StageContractError, DiskFull):
            raise
        except Exception:
            if result.error is None:
                result.error = traceback.format_exc()
        result.extra[TRAJECTORY_KEY] = self._trace.hexdigest()
        result.path_length_m = round(result.path_length_m, 4)
        result.planner_latency_ms = round(result.planner_latency_ms, 3)
        result.duration_s = round(time.perf_counter() - started, 3)
        result.environment_s = round(result.environment_s, 3)
        try:
            self.hook.step_episode_end(run=self.run, episode=episode, result=result)
        except DiskFull:
            raise
        except Exception:  # an observer's bug is this episode's error, not the run's end
            result.error = (result.error or "") + "in step_episode_end:\n" + traceback.format_exc()
            result.success = False
        return result

    def _loop(self, episode: EpisodeSpec, r: EpisodeResult) -> str:
        """The decision loop; counts into ``r`` and returns the stop reason."""
        s, call = self.stages, self.checks.call
        observation = self._environment(r, "reset", episode)
        for kind, stage in s.on():
            if kind != "environment" and hasattr(stage, "reset"):
                stage.reset(s.view(kind, episode))
        decomposer = s.task_decomposer
        subgoals: tuple[Subgoal, ...] = (
            tuple(call("task_decomposer", decomposer, "decompose", s.view("task_decomposer", episode))) if decomposer else ()
        )
        seen_by_planner = s.view("planner", episode)
        index = 0
        r.extra.update(failures={}, subgoal_index=index, subgoals=len(subgoals))
        self.hook.step_episode_start(run=self.run, episode=episode, observation=observation)
        self.observer.episode_start(episode, observation)
        now = self._perceive(observation)
        outcome = SUCCEEDED
        history: list[Decision] = []
        while True:
            if r.steps >= self.limits.max_steps:
                return "max_steps"
            if r.planner_calls >= self.limits.max_steps:
                return "max_decisions"
            prompter = s.marker_prompter
            markers = call("marker_prompter", prompter, "prompt", now.public, now.segmentation) if prompter else None
            subgoal = subgoals[index] if index < len(subgoals) else None
            focus = [name for name in (subgoal.target, subgoal.receptacle) if name] if subgoal else []
            rendered = (
                call("map_renderer", s.map_renderer, "render", now.semantic_map, focus=focus)
                if s.map_renderer and now.semantic_map is not None
                else None
            )
            planner_input = PlannerInput(
                instruction=episode.instruction,
                observation=now.observation if "planner" in s.privileged else now.public,
                episode=seen_by_planner,
                subgoal=subgoal,
                subgoals=subgoals,
                subgoal_index=index,
                prompted_view=markers.image if markers else None,
                markers=markers.markers if markers else {},
                semantic_map=now.semantic_map,
                rendered_map=rendered,
                segmentation=now.segmentation,
                history=list(history),
                failure=outcome.failure,
                feedback=outcome.feedback,
                step=r.steps,
            )
            asked = time.perf_counter()
            reply = self.checks.reply(s.planner, s.planner.decide(planner_input))
            latency_ms = reply.latency_ms
            if latency_ms is None:  # planners that do not time themselves are timed here
                latency_ms = (time.perf_counter() - asked) * 1000.0
            decision = reply.decision
            r.planner_calls += 1
            r.planner_latency_ms += latency_ms
            r.tokens_in += reply.tokens_in
            r.tokens_out += reply.tokens_out
            r.parse_failures += int(reply.parse_failed)
            history.append(decision)
            self._trace.decision(decision)
            self.hook.step_after_decision(run=self.run, episode=episode, planner_input=planner_input, reply=reply)
            self.observer.after_decision(episode, planner_input, reply)
            if decision.kind == "stop":
                outcome = SUCCEEDED
            else:
                now, outcome = self._execute(episode, decision, markers, now, r)
            if ends_subgoal(subgoal, decision, outcome.succeeded):
                index += 1
                r.extra["subgoal_index"] = min(index, len(subgoals))
                if index >= len(subgoals):
                    return "stop" if decision.kind == "stop" else "subgoals_done"
