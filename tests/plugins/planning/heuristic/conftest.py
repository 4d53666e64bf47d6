"""Shared pieces of the heuristic planner's tests: an analytic kitchen world, hand-built inputs.

The analytic world (perception's ray-cast ``synthetic.kitchen``) stands in for the simulator so
these tests run in seconds; tests/test_end_to_end.py runs the same stages on SAPIEN.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import (
    Action,
    EpisodeSpec,
    FailureCode,
    GoalStatus,
    Marker,
    Observation,
    PlannerInput,
    PlannerReply,
    Pose2D,
    Subgoal,
)
from step_framework.vocabulary import Vocabulary
from step_plugins.perception import synthetic
from step_plugins.sapien_env.vocabulary import VOCABULARY

PLUGINS = load_plugins()
PICKUPABLE = {"Apple", "Bread", "Mug"}


def restricted(vocabulary: Vocabulary, categories: tuple[str, ...]) -> Vocabulary:
    """``vocabulary``'s facts about ``categories`` only, over exactly those categories."""
    keep = set(categories)
    groups = {
        f.name: getattr(vocabulary, f.name) & keep
        for f in dataclasses.fields(vocabulary)
        if isinstance(getattr(vocabulary, f.name), frozenset)
    }
    usual = {
        obj: tuple(p for p in places if p in keep)
        for obj, places in vocabulary.usual_places.items()
        if obj in keep
    }
    expansions = {
        macro: steps
        for macro, steps in vocabulary.expansions.items()
        if vocabulary.tools(macro) <= keep
    }
    phrases = {word: c for word, c in vocabulary.phrases.items() if c in keep}
    return dataclasses.replace(
        vocabulary, categories=categories, usual_places=usual, expansions=expansions, phrases=phrases, **groups
    )


#: The benchmark's facts (what the planner used to read from its own tables) over the kitchen's categories.
KITCHEN_VOCABULARY = restricted(VOCABULARY, synthetic.KITCHEN_CATEGORIES)


class KitchenWorld:
    """ALFRED-like actions over the analytic kitchen: 0.25 m moves, 90° turns, 1.5 m reach."""

    def __init__(self, start: Pose2D = Pose2D(-1.5, -1.5, 0.0)) -> None:
        self.start = start
        self.scene = synthetic.kitchen()
        self.episode: EpisodeSpec | None = None

    def vocabulary(self) -> Vocabulary:
        return KITCHEN_VOCABULARY

    def episodes(self) -> list[EpisodeSpec]:
        return []

    def _render(self, failure: FailureCode | None = None, message: str = "") -> Observation:
        obs = synthetic.render(self.scene, self.pose, pitch_down_deg=self.pitch)
        obs.last_action_success, obs.last_action_failure = failure is None, failure
        obs.last_action_message, obs.step = message, self.steps
        obs.held_object = self.held
        return obs

    def reset(self, episode: EpisodeSpec) -> Observation:
        self.episode, self.pose, self.pitch, self.steps, self.held = episode, self.start, 30.0, 0, None
        self.scene = synthetic.kitchen()
        return self._render()

    def _blocked(self, x: float, y: float) -> bool:
        for b in self.scene.boxes:
            if b.category in ("Floor", "Carpet") or b.hi[2] < 0.05:
                continue
            if b.lo[0] - 0.2 < x < b.hi[0] + 0.2 and b.lo[1] - 0.2 < y < b.hi[1] + 0.2:
                return True
        return False

    def step(self, action: Action) -> Observation:
        self.steps += 1
        p = self.pose
        if action.name in ("RotateLeft", "RotateRight"):
            self.pose = Pose2D(p.x, p.y, (p.heading_deg + (90 if action.name == "RotateLeft" else -90)) % 360)
        elif action.name in ("LookUp", "LookDown"):
            self.pitch = min(max(self.pitch + (15 if action.name == "LookDown" else -15), -30), 60)
        elif action.name == "MoveAhead":
            h = math.radians(p.heading_deg)
            x, y = p.x + 0.25 * math.cos(h), p.y + 0.25 * math.sin(h)
            if self._blocked(x, y):
                return self._render(FailureCode.BLOCKED, "blocked")
            self.pose = Pose2D(x, y, p.heading_deg)
        elif action.name == "PickupObject":
            before = self._render()
            ids = before.instance_ids[action.mask] if action.mask is not None else np.zeros(0, int)
            ids = ids[ids > 0]
            if not ids.size:
                return self._render(FailureCode.NO_TARGET, "no target")
            target = next(b for b in self.scene.boxes if b.instance_id == int(np.bincount(ids).argmax()))
            centre = ((target.lo[0] + target.hi[0]) / 2, (target.lo[1] + target.hi[1]) / 2)
            if target.category not in PICKUPABLE:
                return self._render(FailureCode.NOT_INTERACTABLE, "cannot pick that up")
            if self.held:
                return self._render(FailureCode.HANDS_FULL, "already holding something")
            if math.dist(centre, (p.x, p.y)) > 1.5:
                return self._render(FailureCode.OUT_OF_REACH, "too far to pick that up from here")
            self.scene.boxes.remove(target)
            self.held = target.category
        else:
            return self._render(FailureCode.UNKNOWN_ACTION, f"unsupported {action.name}")
        return self._render()

    def goal_status(self, stopped: bool) -> GoalStatus:
        """The last subgoal's effect counts whatever ended the episode (``stopped`` is ignored)."""
        assert self.episode is not None
        last = self.episode.subgoals[-1]
        if last.action == "pickup":
            ok = self.held == last.target
        else:
            box = next(b for b in self.scene.boxes if b.category == last.target)
            dx = max(box.lo[0] - self.pose.x, 0, self.pose.x - box.hi[0])
            dy = max(box.lo[1] - self.pose.y, 0, self.pose.y - box.hi[1])
            ok = math.hypot(dx, dy) <= 1.0
        return GoalStatus(int(ok), 1, ok)

    def close(self) -> None:
        pass


def build(kind: str, name: str, context: BuildContext, **params):
    spec = PLUGINS.stages.get(kind, name)
    stage = spec.build(spec.params(**params), context)
    context.stages[kind] = stage
    return stage


def stages(world: KitchenWorld, decomposer: str = "oracle", **planner_params) -> Stages:
    ctx = BuildContext(seed=0, stages={"environment": world})
    names = {"segmenter": "gt", "marker_prompter": "som", "mapper": "voxel", "map_renderer": "asm",
             "task_decomposer": decomposer, "local_planner": "fmm"}
    built = {kind: build(kind, name, ctx) for kind, name in names.items()}
    names["planner"] = "heuristic"
    built["planner"] = build("planner", "heuristic", ctx, **planner_params)
    privileged = frozenset(kind for kind, name in names.items() if PLUGINS.stages.get(kind, name).privileged)
    return Stages(environment=world, **built, privileged=privileged)


def run(world: KitchenWorld, episode: EpisodeSpec, decomposer: str = "oracle"):
    runner = EpisodeRunner(stages(world, decomposer), PLUGINS.hook, None, Limits(max_steps=200))
    return runner.run_episode(episode)


class _Hook:
    """Records every reply the loop reports (observer hooks, as a recorder would)."""

    def __init__(self) -> None:
        self.replies: list[tuple[PlannerInput, PlannerReply]] = []

    def step_after_decision(self, run, episode, planner_input, reply) -> None:
        self.replies.append((planner_input, reply))

    def step_after_action(self, **kwargs) -> None: ...
    def step_episode_start(self, **kwargs) -> None: ...
    def step_episode_end(self, **kwargs) -> None: ...


def _input(markers, seen_category: str | None, subgoal: Subgoal, depth_m: float = 3.0, held: str | None = None) -> PlannerInput:
    """A hand-built view: a 40×40 patch of ``seen_category`` straight ahead at ``depth_m``."""
    from step_framework.types import Segmentation

    h, w = 120, 160
    k = np.array([[80.0, 0, 79.5], [0, 80.0, 59.5], [0, 0, 1]])
    c2w = np.eye(4)
    c2w[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera looks along +x
    c2w[:3, 3] = (0, 0, 1.5)
    categories = ("Floor", "Wall", "Fridge", "Apple")
    class_ids = np.zeros((h, w), np.int32)
    depth = np.full((h, w), 5.0, np.float32)
    if seen_category:
        class_ids[40:80, 60:100] = categories.index(seen_category)
        depth[40:80, 60:100] = depth_m
    seg = Segmentation(class_ids, categories, class_ids == 0)
    obs = Observation(np.zeros((h, w, 3), np.uint8), depth, k, c2w, Pose2D(0, 0, 0), held_object=held)
    episode = EpisodeSpec("x", "t", "")
    return PlannerInput("", obs, episode, subgoal=subgoal, subgoals=(subgoal,), markers=markers,
                        prompted_view=obs.rgb, segmentation=seg)


def _markers(*points):
    return {i + 1: Marker(i + 1, (0.0, 0.0), (x, y, 0.0)) for i, (x, y) in enumerate(points)}


@pytest.fixture
def kitchen_world() -> KitchenWorld:
    return KitchenWorld()


@pytest.fixture
def kitchen_stages():
    """``kitchen_stages(world, decomposer="oracle", **planner_params)``: the stages over the kitchen."""
    return stages


@pytest.fixture
def run_kitchen():
    """``run_kitchen(world, episode, decomposer="oracle")``: one episode, at most 200 steps."""
    return run


@pytest.fixture
def recording_hook() -> _Hook:
    return _Hook()


@pytest.fixture
def make_input():
    """``make_input(markers, seen_category, subgoal, depth_m=3.0, held=None)``: a hand-built view."""
    return _input


@pytest.fixture
def markers():
    """``markers((x, y), ...)``: floor markers numbered from 1."""
    return _markers
