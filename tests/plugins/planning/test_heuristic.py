"""The heuristic planner, alone on hand-built inputs and in the real loop over an analytic world.

The analytic world (perception's ray-cast ``synthetic.kitchen``) stands in for the simulator so
these tests run in seconds; tests/test_end_to_end.py runs the same stages on SAPIEN.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import (
    Action,
    Decision,
    EpisodeSpec,
    GoalStatus,
    Marker,
    Observation,
    PlannerInput,
    Pose2D,
    Subgoal,
)
from step_plugins.perception import synthetic
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams

PLUGINS = load_plugins()
PICKUPABLE = {"Apple", "Bread", "Mug"}


class KitchenWorld:
    """ALFRED-like actions over the analytic kitchen: 0.25 m moves, 90° turns, 1.5 m reach."""

    def __init__(self, start: Pose2D = Pose2D(-1.5, -1.5, 0.0)) -> None:
        self.start = start
        self.scene = synthetic.kitchen()
        self.episode: EpisodeSpec | None = None

    def categories(self) -> tuple[str, ...]:
        return synthetic.KITCHEN_CATEGORIES

    def episodes(self) -> list[EpisodeSpec]:
        return []

    def _render(self, success: bool = True, message: str = "") -> Observation:
        obs = synthetic.render(self.scene, self.pose, pitch_down_deg=self.pitch)
        obs.last_action_success, obs.last_action_message, obs.step = success, message, self.steps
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
                return self._render(False, "blocked")
            self.pose = Pose2D(x, y, p.heading_deg)
        elif action.name == "PickupObject":
            before = self._render()
            ids = before.instance_ids[action.mask] if action.mask is not None else np.zeros(0, int)
            ids = ids[ids > 0]
            if not ids.size:
                return self._render(False, "no target")
            target = next(b for b in self.scene.boxes if b.instance_id == int(np.bincount(ids).argmax()))
            centre = ((target.lo[0] + target.hi[0]) / 2, (target.lo[1] + target.hi[1]) / 2)
            if target.category not in PICKUPABLE or math.dist(centre, (p.x, p.y)) > 1.5 or self.held:
                return self._render(False, "cannot pick that up from here")
            self.scene.boxes.remove(target)
            self.held = target.category
        else:
            return self._render(False, f"unsupported {action.name}")
        return self._render()

    def goal_status(self) -> GoalStatus:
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
    return Stages(
        environment=world,
        segmenter=build("segmenter", "gt", ctx),
        marker_prompter=build("marker_prompter", "som", ctx),
        mapper=build("mapper", "voxel", ctx),
        map_renderer=build("map_renderer", "asm", ctx),
        task_decomposer=build("task_decomposer", decomposer, ctx),
        local_planner=build("local_planner", "fmm", ctx),
        planner=build("planner", "heuristic", ctx, **planner_params),
    )


def run(world: KitchenWorld, episode: EpisodeSpec, decomposer: str = "oracle"):
    runner = EpisodeRunner(stages(world, decomposer), PLUGINS.hook, None, Limits(max_steps=200))
    return runner.run_episode(episode)


class _Hook:
    """Records every decision the loop reports (observer hooks, as a recorder would)."""

    def __init__(self) -> None:
        self.decisions: list[tuple[PlannerInput, Decision]] = []

    def step_after_decision(self, run, episode, planner_input, decision) -> None:
        self.decisions.append((planner_input, decision))

    def step_after_action(self, **kwargs) -> None: ...
    def step_episode_start(self, **kwargs) -> None: ...
    def step_episode_end(self, **kwargs) -> None: ...


def test_objectnav_finds_the_fridge_and_stops_near_it():
    world = KitchenWorld()
    episode = EpisodeSpec("nav", "objectnav", "Find the fridge.", subgoals=(Subgoal("navigate", "Fridge"),))
    hook = _Hook()
    result = EpisodeRunner(stages(world), hook, None, Limits(max_steps=200)).run_episode(episode)
    assert result.error is None, result.error
    assert result.success and result.stop_reason == "stop"
    assert result.planner_calls * 4 <= result.steps + 4  # point-level: several actions per call
    final_input, final = hook.decisions[-1]
    assert final.kind == "stop" and "Fridge is in view" in final.reasoning


def test_pickup_the_apple_on_the_table_from_the_rules_decomposer():
    world = KitchenWorld()
    episode = EpisodeSpec("pick", "pickup", "Pick up the apple.", subgoals=(Subgoal("navigate", "Apple"),
                                                                          Subgoal("pickup", "Apple")))
    result = run(world, episode, decomposer="rules")
    assert result.error is None, result.error
    assert world.held == "Apple" and result.success
    assert result.stop_reason == "subgoals_done"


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


def test_visible_far_target_picks_the_marker_nearest_to_it():
    planner = HeuristicPlanner(HeuristicParams())
    markers = _markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    decision = planner.decide(_input(markers, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0))
    assert decision.kind == "marker" and decision.marker_id == 2
    assert "Fridge" in decision.reasoning and "Marker 2" in decision.reasoning
    assert decision.raw_text.endswith("Decision: marker 2")


def test_target_in_reach_gives_the_interaction_that_completes_the_subgoal():
    planner = HeuristicPlanner(HeuristicParams())
    decision = planner.decide(_input(_markers((0.5, 0.0)), "Apple", Subgoal("pickup", "Apple"), depth_m=0.9))
    assert decision.kind == "interaction" and decision.action == "PickupObject"
    assert decision.target == "Apple" and decision.completes_subgoal
    put = planner.decide(_input({}, "Fridge", Subgoal("put", "Apple", "Fridge"), depth_m=1.0, held="Apple"))
    assert put.kind == "interaction" and put.action == "PutObject" and put.target == "Fridge"
    assert put.completes_subgoal


def test_put_without_the_object_in_hand_picks_it_up_first():
    planner = HeuristicPlanner(HeuristicParams())
    decision = planner.decide(_input({}, "Apple", Subgoal("put", "Apple", "Fridge"), depth_m=1.0, held=None))
    assert decision.kind == "interaction" and decision.action == "PickupObject" and decision.target == "Apple"
    assert not decision.completes_subgoal  # the put is still to do
    assert "not holding the Apple" in decision.reasoning


def test_navigate_is_done_when_the_target_is_close_and_visible():
    planner = HeuristicPlanner(HeuristicParams())
    decision = planner.decide(_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=0.9))
    assert decision.kind == "stop"
    far = planner.decide(_input(_markers((0.75, 0.0)), "Fridge", Subgoal("navigate", "Fridge"), depth_m=1.6))
    assert far.kind == "marker"


def test_unknown_target_looks_around_then_explores_with_markers():
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=2))
    inp = _input(_markers((0.5, 0.0), (2.0, 0.5)), None, Subgoal("navigate", "Apple"))
    kinds = [planner.decide(inp).describe() for _ in range(3)]
    assert kinds[:2] == ["RotateLeft", "RotateLeft"]
    assert kinds[2].startswith("marker")
    assert "neither in view nor on the map" in planner.decide(inp).reasoning


@pytest.mark.parametrize("bad", [{"reach_m": 2.0}, {"min_target_pixels": 0}, {"nope": 1}])
def test_params_are_validated(bad):
    import pydantic

    with pytest.raises(pydantic.ValidationError):
        HeuristicParams(**bad)


def test_a_marker_reported_unreachable_is_not_chosen_again():
    planner = HeuristicPlanner(HeuristicParams())
    markers = _markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    first = planner.decide(_input(markers, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0))
    assert first.kind == "marker" and first.marker_id == 2
    again = _input(markers, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    again.history, again.feedback = [first], "no path to point (2.25, 0.00): it is walled off on the current map"
    second = planner.decide(again)
    assert not (second.kind == "marker" and second.marker_id == 2)
    assert "walled off" in second.reasoning


def test_an_unseen_object_is_looked_for_inside_a_closed_container():
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=0, search_after_explores=1))
    markers = _markers((0.5, 0.5))
    subgoal = Subgoal("navigate", "Apple")
    explore = planner.decide(_input(markers, None, subgoal))
    assert explore.kind == "marker"  # explores first
    cabinet = _input(markers, None, subgoal)
    cabinet.subgoals = (subgoal, Subgoal("pickup", "Apple"))  # it has to be picked up: worth opening things
    cabinet.segmentation.categories = ("Floor", "Wall", "Fridge", "Apple", "Cabinet")
    cabinet.segmentation.class_ids[40:80, 60:100] = 4
    cabinet.observation.depth[40:80, 60:100] = 1.0
    decision = planner.decide(cabinet)
    assert decision.kind == "interaction" and decision.action == "OpenObject" and decision.target == "Cabinet"
    assert not decision.completes_subgoal
    assert "inside the Cabinet" in decision.reasoning
    # the Apple is not inside: it closes the cabinet again before searching on
    after = _input(markers, None, subgoal)
    after.subgoals = cabinet.subgoals
    after.segmentation.categories = cabinet.segmentation.categories
    after.segmentation.class_ids[40:80, 60:100] = 4
    after.observation.depth[40:80, 60:100] = 1.0
    after.history = [decision]
    looks = []
    for _ in range(4):
        next_decision = planner.decide(after)
        after.history.append(next_decision)
        if next_decision.kind != "base_action":
            break
        looks.append(next_decision.describe())
    assert looks and looks[0] == "LookDown" and "look into the Cabinet" in after.history[1].reasoning
    close = after.history[-1]
    assert close.kind == "interaction" and close.action == "CloseObject" and close.target == "Cabinet"


def test_without_markers_it_turns_towards_a_visible_target_and_steps_ahead():
    planner = HeuristicPlanner(HeuristicParams())
    inp = _input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    inp.prompted_view = None  # rgb-only: no markers drawn
    decision = planner.decide(inp)
    assert decision.kind == "base_action" and decision.action == "MoveAhead"
