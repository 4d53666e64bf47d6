"""Stream B skill generators on real keyframes: a SAPIEN episode, the expert's moves, real perception.

Every answer is recomputed here from the scene state (the boxes ``env.scene_objects()`` gives,
the pose the observation gives, the labels the renderer placed), with this file's own geometry,
never through the generators' helpers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pydantic
import pytest

from step_framework.kinds import KindRegistry
from step_framework.registry import StageRegistry
from step_framework.stages import BuildContext
from step_framework.types import PlannerInput, Pose2D, SceneObject
from step_plugins.data import plugin as data_plugin
from step_plugins.data import skills
from step_plugins.data.keyframe import SECTORS, Keyframe, Truth

STEPS = 10  # expert actions after reset: 11 keyframes, two headings
MATCH_M, MARGIN_DEG, MIN_DISTANCE_M = 0.5, 5.0, 0.3  # the grounding params' defaults


@dataclass
class Frame:
    """A keyframe and the scene state this test recomputes answers from."""

    keyframe: Keyframe
    pose: Pose2D  # the observation's
    objects: list[SceneObject]  # env.scene_objects() at the keyframe
    held: str | None


@pytest.fixture(scope="module")
def frames() -> list[Frame]:
    from step_plugins.perception.asm import AsmRenderer
    from step_plugins.perception.gt import GtSegmenter
    from step_plugins.perception.params import AsmParams, SomParams, VoxelParams
    from step_plugins.perception.som import SomPrompter
    from step_plugins.perception.voxel import VoxelMapper
    from step_plugins.sapien_env.environment import SapienEnvironment
    from step_plugins.sapien_env.params import SapienEnvParams

    env = SapienEnvironment(SapienEnvParams(split="valid_unseen", episodes=1, episodes_dir=None, verify=False))
    try:
        episode = env.episodes()[0]
        vocabulary = env.vocabulary()
        segmenter = GtSegmenter(vocabulary.categories, vocabulary.traversable)
        prompter = SomPrompter(SomParams())
        mapper = VoxelMapper(VoxelParams(), vocabulary.categories, vocabulary.structural, vocabulary.traversable)
        heading_up = AsmRenderer(AsmParams(), vocabulary.large)
        north_up = AsmRenderer(AsmParams(heading_normalization=False), vocabulary.large)
        segmenter.reset(episode.public())
        mapper.reset(episode.public())
        subgoal = episode.subgoals[0]
        focus = [n for n in (subgoal.target, subgoal.receptacle) if n]
        observation = env.reset(episode)
        out = []
        for step in range(STEPS + 1):
            public = observation.without_ground_truth()
            segmentation = segmenter.segment(observation)
            semantic_map = mapper.update(public, segmentation)
            markers = prompter.prompt(public, segmentation)
            planner_input = PlannerInput(
                instruction=episode.instruction, observation=public, episode=episode.public(), subgoal=subgoal,
                subgoals=episode.subgoals, subgoal_index=0, prompted_view=markers.image, markers=markers.markers,
                semantic_map=semantic_map, rendered_map=heading_up.render(semantic_map, focus=focus),
                segmentation=segmentation, step=step,
            )
            truth = Truth(observation.pose, tuple(env.scene_objects()), observation.instance_categories,
                          observation.held_object)
            keyframe = Keyframe(episode, step, 0, planner_input, truth, vocabulary,
                                north_map=north_up.render(semantic_map, focus=focus))
            out.append(Frame(keyframe, observation.pose, env.scene_objects(), observation.held_object))
            if step < STEPS:
                action = env.expert_next_action()
                assert action is not None
                observation = env.step(action)
    finally:
        env.close()
    assert len({f.pose.heading_deg for f in out}) >= 2, "the trajectory should turn at least once"
    return out


def _registry() -> StageRegistry:
    """A registry that knows the data plugin's kinds, with the skills registered."""
    kinds = KindRegistry()
    data_plugin.step_register_kinds(kinds)
    registry = StageRegistry(kinds)
    skills.register(registry)
    return registry


def _build(name: str, **params):
    registry = _registry()
    spec = registry.get("skill", name)
    return spec.resolve_factory()(spec.params(**params), BuildContext(seed=0))


def _run(generator, frames: list[Frame]) -> list[list]:
    return [generator.generate(f.keyframe) for f in frames]


# --------------------------------------------------------------------------- this test's geometry


def _bearing(pose: Pose2D, x: float, y: float) -> float:
    """Clockwise from ahead: the offset in the agent's (forward, right) frame."""
    h = math.radians(pose.heading_deg)
    dx, dy = x - pose.x, y - pose.y
    ahead = dx * math.cos(h) + dy * math.sin(h)
    right = dx * math.sin(h) - dy * math.cos(h)
    return math.degrees(math.atan2(right, ahead)) % 360.0


def _sector(bearing: float) -> str:
    return SECTORS[int(round(bearing / 45.0)) % 8]


def _to_edge(bearing: float) -> float:
    return min(_angle_gap(bearing, 22.5 + 45.0 * k) for k in range(8))


def _marked(frame: Frame, label) -> SceneObject | None:
    """The instance of the label's category whose floor box is nearest its world point (≤ 0.5 m)."""
    same = [o for o in frame.objects if o.category == label.category]
    if not same or label.category == frame.held:
        return None
    x, y = label.world
    gaps = [math.dist((x, y), np.clip((x, y), o.lo[:2], o.hi[:2])) for o in same]
    k = int(np.argmin(gaps))
    return same[k] if gaps[k] <= MATCH_M else None


def _centre(o: SceneObject) -> tuple[float, float]:
    return (o.lo[0] + o.hi[0]) / 2, (o.lo[1] + o.hi[1]) / 2


def _arrow_deg(image: np.ndarray) -> float:
    """Direction of the red agent arrow at the image centre: 0 up, clockwise (its tip is the
    arrow pixel farthest from the arrow's centroid)."""
    size = image.shape[0]
    c = (size - 1) / 2
    window = image[int(c) - 20:int(c) + 22, int(c) - 20:int(c) + 22].astype(int)
    red = np.abs(window - np.array([220, 30, 30])).sum(axis=2) < 60
    vs, us = np.nonzero(red)
    assert len(vs) > 30, "no agent arrow at the map centre"
    cu, cv = us.mean(), vs.mean()
    k = int(np.argmax((us - cu) ** 2 + (vs - cv) ** 2))
    return math.degrees(math.atan2(us[k] - cu, -(vs[k] - cv))) % 360.0


def _angle_gap(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


# --------------------------------------------------------------------------- pose


def test_pose_is_the_heading_the_north_up_map_shows(frames):
    pose = _build("pose")
    assert pose.needs == frozenset({"north_map"})
    for frame, samples in zip(frames, _run(pose, frames)):
        (sample,) = samples
        assert sample.skill == "pose" and sample.images == ("north_map",)
        # north up: world +y is up on the image, so a world heading h (ccw from +x) is 90 - h clockwise from up
        expected = (90.0 - frame.pose.heading_deg) % 360.0
        assert sample.truth["heading_deg"] == pytest.approx(expected)
        assert sample.answer == f"{int(round(expected)) % 360}°"
        assert _angle_gap(_arrow_deg(frame.keyframe.north_map.image), expected) < 12


def test_pose_off_the_rotation_grid_and_rounded(frames):
    """A heading between the 90° turns (same map, agent turned to 33°): 57° on the image."""
    from step_plugins.perception.asm import AsmRenderer
    from step_plugins.perception.params import AsmParams

    frame = frames[-1]
    turned = Pose2D(frame.pose.x, frame.pose.y, 33.0)
    semantic_map = dataclasses.replace(frame.keyframe.planner_input.semantic_map, agent_pose=turned)
    north = AsmRenderer(AsmParams(heading_normalization=False)).render(semantic_map)
    keyframe = dataclasses.replace(frame.keyframe, truth=dataclasses.replace(frame.keyframe.truth, pose=turned),
                                   north_map=north)
    (sample,) = _build("pose").generate(keyframe)
    assert sample.answer == "57°" and sample.truth["world_heading_deg"] == 33.0
    assert _angle_gap(_arrow_deg(north.image), 57.0) < 12
    (coarse,) = _build("pose", resolution_deg=45.0).generate(keyframe)
    assert coarse.answer == "45°" and coarse.truth["heading_deg"] == 45.0
    with_view = _build("pose", with_view=True)
    assert with_view.needs == frozenset({"north_map", "view"})
    assert with_view.generate(keyframe)[0].images == ("view", "north_map")
    assert _build("pose").generate(dataclasses.replace(keyframe, north_map=None)) == []


# --------------------------------------------------------------------------- direction


def test_direction_is_the_sector_of_the_marked_instance(frames):
    direction = _build("direction")
    assert direction.needs == frozenset({"map"})
    asked = 0
    for frame, samples in zip(frames, _run(direction, frames)):
        labels = frame.keyframe.rendered_map.labels
        if not samples:
            continue
        (sample,) = samples
        asked += 1
        category = sample.truth["category"]
        assert sample.images == ("map",) and category in sample.question
        mine = [label for label in labels if label.category == category]
        assert mine, "asked about a category the map does not label"
        marked = {_marked(frame, label) for label in mine}
        assert len(marked) == 1 and None not in marked, "every label of the category marks one instance"
        (instance,) = marked
        x, y = _centre(instance)
        bearing = _bearing(frame.pose, x, y)
        assert sample.answer == _sector(bearing)
        assert sample.truth["instance_id"] == instance.instance_id
        assert sample.truth["bearing_deg"] == pytest.approx(bearing, abs=1e-6)
        assert sample.truth["sector"] == sample.answer
        assert math.dist((x, y), (frame.pose.x, frame.pose.y)) >= MIN_DISTANCE_M
        assert _to_edge(bearing) >= MARGIN_DEG
        # and the heading-up picture agrees: the label's anchor lies that way from the agent (image centre)
        mid = (frame.keyframe.rendered_map.image.shape[0] - 1) / 2
        for label in mine:
            u, v = label.anchor_pixel
            assert _angle_gap(math.degrees(math.atan2(u - mid, mid - v)) % 360.0, bearing) < 30
    assert asked >= len(frames) - 1


# --------------------------------------------------------------------------- semantic


def test_semantic_lists_the_labelled_categories(frames):
    semantic = _build("semantic")
    scene = {o.category for o in frames[0].objects}
    for frame, samples in zip(frames, _run(semantic, frames)):
        (sample,) = samples
        names = sorted({label.category for label in frame.keyframe.rendered_map.labels})
        assert sample.answer == ", ".join(names) and sample.truth["categories"] == names
        assert set(names) <= scene and sample.images == ("map",)


# --------------------------------------------------------------------------- topology


def _entities(frame: Frame) -> tuple[dict[tuple[str, int], float], list[float]]:
    """(bearing of each marked instance, bearings of labels that mark none)."""
    marked, doubtful = {}, []
    for label in frame.keyframe.rendered_map.labels:
        instance = _marked(frame, label)
        if instance is None:
            doubtful.append(_bearing(frame.pose, *label.world))
        else:
            marked[(instance.category, instance.instance_id)] = _bearing(frame.pose, *_centre(instance))
    return marked, doubtful


def _sure_sectors(marked: dict[tuple[str, int], float], doubtful: list[float]) -> list[str]:
    """Sectors with no marked entity within the margin of their edges and no doubtful label."""
    out = []
    for k, name in enumerate(SECTORS):
        edges = (45.0 * k - 22.5, 45.0 * k + 22.5)
        if any(_angle_gap(b, e) < MARGIN_DEG for b in marked.values() for e in edges):
            continue
        if any(_sector(b) == name or min(_angle_gap(b, e) for e in edges) < MARGIN_DEG for b in doubtful):
            continue
        out.append(name)
    return out


@pytest.mark.parametrize("p_occupied", [0.8, 1.0, 0.0])
def test_topology_answers_what_lies_in_the_sector(frames, p_occupied):
    topology = _build("topology", p_occupied=p_occupied)
    answers = []
    for frame, samples in zip(frames, _run(topology, frames)):
        if not samples:
            continue
        (sample,) = samples
        where = sample.truth["sector"]
        theta = SECTORS.index(where) * 45
        assert where in sample.question or f"{theta}°" in sample.question
        marked, doubtful = _entities(frame)
        inside = sorted({cat for (cat, _), b in marked.items() if _sector(b) == where})
        assert sample.answer == (", ".join(inside) or "nothing")
        assert sample.truth["categories"] == inside
        # the picture settles it: nothing on the sector's edges, no stale label inside
        lo, hi = theta - 22.5, theta + 22.5
        for b in marked.values():
            assert min(_angle_gap(b, lo), _angle_gap(b, hi)) >= MARGIN_DEG
        assert all(_sector(b) != where for b in doubtful)
        sure = _sure_sectors(marked, doubtful)
        assert where in sure
        occupied = {s for s in sure if any(_sector(b) == s for b in marked.values())}
        if p_occupied == 1.0:
            assert (where in occupied) == bool(occupied)
        if p_occupied == 0.0:
            assert (where in occupied) == (occupied == sure)
        answers.append(sample.answer)
    assert len(answers) >= len(frames) - 1
    if p_occupied == 0.8:
        assert {a == "nothing" for a in answers} == {True, False}


# --------------------------------------------------------------------------- breakdown


def test_breakdown_once_per_episode_in_the_decomposers_form(frames):
    from step_plugins.vlm.decomposer import parse_subgoals

    breakdown = _build("breakdown")
    assert breakdown.needs == frozenset()
    produced = _run(breakdown, frames)
    assert [len(s) for s in produced] == [1] + [0] * (len(frames) - 1)
    (sample,) = produced[0]
    episode = frames[0].keyframe.episode
    assert sample.images == () and episode.instruction in sample.question
    lines = sample.answer.splitlines()
    assert len(lines) == len(episode.subgoals)
    for i, (line, subgoal) in enumerate(zip(lines, episode.subgoals), 1):
        words = [subgoal.action, subgoal.target] + (["in", subgoal.receptacle] if subgoal.receptacle else [])
        assert line == f"{i}. " + " ".join(words)
    parsed = parse_subgoals(sample.answer, frames[0].keyframe.vocabulary)
    assert [(s.action, s.target, s.receptacle) for s in parsed] == [
        (s.action, s.target, s.receptacle) for s in episode.subgoals]
    later_subgoal = dataclasses.replace(frames[0].keyframe, subgoal_index=1)
    assert breakdown.generate(later_subgoal) == []


# --------------------------------------------------------------------------- every skill


NAMES = ("pose", "direction", "semantic", "topology", "breakdown")


@pytest.mark.parametrize("name", NAMES)
def test_same_keyframe_same_sample(frames, name):
    first, second = _build(name), _build(name)
    a = _run(first, frames)
    assert a == _run(second, frames)  # a fresh generator on the same trajectory
    assert a == _run(first, frames)  # the same keyframes shown again
    for samples in a:
        for sample in samples:
            json.dumps(sample.truth)
            assert sample.skill == name and sample.question and sample.answer
            assert "<image>" not in sample.question


@pytest.mark.parametrize("name", ["pose", "semantic", "direction", "topology"])
def test_every_k_th_keyframe(frames, name):
    every = _build(name, every=3)
    each = _build(name)
    for i, (one, all_) in enumerate(zip(_run(every, frames), _run(each, frames))):
        assert one == (all_ if i % 3 == 0 else [])
    with pytest.raises(pydantic.ValidationError):
        skills.PoseSkillParams(every=0)


def test_templates_and_choices_vary_with_the_keyframe(frames):
    questions = {s.question for samples in _run(_build("pose"), frames) for s in samples}
    assert len(questions) >= 2
    seeds = {tuple(s.question for s in _build("pose", seed=k).generate(frames[0].keyframe)) for k in range(8)}
    assert len(seeds) >= 2


def test_registration():
    registry = _registry()
    assert registry.names("skill") == sorted(NAMES)
    for name in NAMES:
        spec = registry.get("skill", name)
        assert spec.summary and spec.params.__doc__
        params = spec.params()
        assert spec.params.model_validate(params.model_dump(mode="json")) == params
        assert all(f.description for f in spec.params.model_fields.values())
        with pytest.raises(pydantic.ValidationError):
            spec.params.model_validate({"surely_not_a_field": 1})
        generator = spec.resolve_factory()(params, BuildContext(seed=0))
        assert callable(generator.generate) and isinstance(generator.needs, frozenset)
    out = subprocess.run(
        [sys.executable, "-c", "import sys; import step_plugins.data.skills; "
         "print([m for m in ('torch', 'transformers', 'sapien', 'cv2', 'skfmm') if m in sys.modules])"],
        capture_output=True, text=True, check=True,
    ).stdout
    assert out.strip() == "[]"


