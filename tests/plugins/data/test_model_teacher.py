"""The model-backed teacher and judge: a tiny Qwen2.5-VL checkpoint in-process, and the openai
backend against the scripted server on 127.0.0.1 (``server``, from ``tests/plugins/conftest.py``)."""

from __future__ import annotations

import base64
import io

import numpy as np
import pydantic
import pytest
from PIL import Image

from step_framework.kinds import KindRegistry
from step_framework.registry import StageRegistry
from step_framework.stages import BuildContext
from step_framework.types import (
    Decision,
    EpisodeSpec,
    MapLabel,
    Marker,
    Observation,
    PlannerInput,
    Pose2D,
    RenderedMap,
    SceneObject,
    Subgoal,
)
from step_framework.vocabulary import Vocabulary
from step_plugins.data import model_teacher
from step_plugins.data import plugin as data_plugin
from step_plugins.data.keyframe import Keyframe, Truth
from step_plugins.data.model_teacher import (
    JUDGE_REJECTED,
    JUDGE_UNPARSED,
    ground_truth_facts,
    parse_verdict,
)
from step_plugins.vlm import backends
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.parser import parse_decision
from step_plugins.vlm.prompts import build_prompt, format_decision

VOCABULARY = Vocabulary(
    ("Floor", "Wall", "Apple", "Fridge", "Lamp", "Bread"),
    structural=frozenset({"Floor", "Wall"}),
    traversable=frozenset({"Floor"}),
)
MARKER_3 = Decision(kind="marker", marker_id=3)
TEACHER_ANSWER = "Thought: the Apple is on the CounterTop near Marker 3, so I walk there. Decision: Marker 3"


def _registry() -> StageRegistry:
    kinds = KindRegistry()
    kinds.current_plugin = "data"
    data_plugin.step_register_kinds(kinds)
    registry = StageRegistry(kinds)
    registry.current_plugin = "data"
    model_teacher.register(registry)
    return registry


REGISTRY = _registry()


def _build(kind: str, name: str, **values):
    spec = REGISTRY.get(kind, name)
    return spec.build(spec.params.model_validate(values), BuildContext(seed=0))


def make_keyframe(subgoal: Subgoal = Subgoal("navigate", "Apple"), held: str | None = None) -> Keyframe:
    """Agent at the origin facing +x; an Apple 2.2 m ahead-right, marker 3 half-way to it."""
    episode = EpisodeSpec(
        "ep-7", "pick_and_place_simple", "Put an apple in the fridge.",
        subgoals=(subgoal, Subgoal("pickup", "Apple")), seed=3,
    )
    rng = np.random.default_rng(0)
    observation = Observation(
        rgb=rng.integers(0, 256, (120, 160, 3), dtype=np.uint8),
        depth=np.full((120, 160), 2.0, dtype=np.float32),
        intrinsics=np.array([[80.0, 0, 80], [0, 80.0, 60], [0, 0, 1]]),
        camera_to_world=np.eye(4),
        pose=Pose2D(0.0, 0.0, 0.0),
        held_object=held,
    )
    prompted = observation.rgb.copy()
    prompted[:10] = 255
    map_image = np.zeros((64, 64, 3), np.uint8)
    map_image[20:30, 30:40] = (0, 200, 0)
    rendered = RenderedMap(
        map_image, [MapLabel("Apple", (35.0, 25.0), (35.0, 15.0), (25.0, 10.0, 45.0, 20.0), (2.0, -1.0))], np.eye(3)
    )
    planner_input = PlannerInput(
        instruction=episode.instruction,
        observation=observation,
        episode=episode.public(),
        subgoal=subgoal,
        subgoals=episode.subgoals,
        prompted_view=prompted,
        markers={0: Marker(0, (40.0, 110.0), (0.5, 0.5, 0.0)), 3: Marker(3, (100.0, 100.0), (1.0, -0.5, 0.0))},
        rendered_map=rendered,
        step=12,
    )
    truth = Truth(
        pose=Pose2D(0.0, 0.0, 0.0),
        objects=(
            SceneObject(1, "Apple", (1.9, -1.1, 0.8), (2.1, -0.9, 1.0)),
            SceneObject(2, "Fridge", (-2.0, 1.0, 0.0), (-1.0, 2.0, 2.0)),
            SceneObject(3, "Apple", (-3.0, 0.0, 0.8), (-2.8, 0.2, 1.0)),
        ),
        visible={1: "Apple", 9: "Floor"},
        held=held,
    )
    return Keyframe(episode, 12, 0, planner_input, truth, VOCABULARY, label=MARKER_3, lookahead=4)


def _images(content: list[dict]) -> list[Image.Image]:
    urls = [part["image_url"]["url"] for part in content if part["type"] == "image_url"]
    assert all(url.startswith("data:image/png;base64,") for url in urls)
    return [Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))) for url in urls]


# --------------------------------------------------------------------------- texts


@pytest.mark.parametrize(
    "decision, held",
    [
        (MARKER_3, None),
        (Decision(kind="stop"), None),
        (Decision(kind="base_action", action="MoveAhead"), None),
        (Decision(kind="base_action", action="RotateLeft"), None),
        (Decision(kind="base_action", action="RotateRight"), None),
        (Decision(kind="interaction", action="PickupObject", target="Apple"), None),
        (Decision(kind="interaction", action="PutObject", target="Fridge"), "Apple"),
        (Decision(kind="interaction", action="PutObject", target="Fridge"), None),
        (Decision(kind="interaction", action="OpenObject", target="Fridge"), None),
        (Decision(kind="interaction", action="ToggleObjectOn", target="Lamp"), None),
        (Decision(kind="interaction", action="SliceObject", target="Bread"), "Knife"),
    ],
    ids=lambda v: v.describe() if isinstance(v, Decision) else str(v),
)
def test_answer_text_reads_back_as_the_label(decision, held):
    text = format_decision(decision, held)
    reply = parse_decision(f"Thought: x.\nDecision: {text}", categories=VOCABULARY.categories)
    assert not reply.parse_failed and reply.decision == decision, text


def test_answer_text_spells_the_prompt_action_space():
    assert format_decision(MARKER_3) == "Marker 3"
    put = Decision(kind="interaction", action="PutObject", target="Fridge")
    assert format_decision(put, "Apple") == "put Apple in Fridge"
    assert format_decision(Decision(kind="base_action", action="MoveAhead")) == "forward"


def test_ground_truth_facts():
    facts = ground_truth_facts(make_keyframe(), MARKER_3)
    assert facts[0] == "Objects visible in the view: Apple"  # structural categories left out
    assert facts[1] == "Holding: nothing"
    assert facts[2].startswith("Nearest Apple: 2.2 m away, front-right of you (bearing 27°")
    assert facts[2].endswith("; visible in the view")
    assert facts[3].startswith("Marker 3: 1.1 m away, front-right of you")
    assert facts[3].endswith("; 1.1 m from the nearest Apple")
    put = ground_truth_facts(make_keyframe(Subgoal("put", "Apple", "Fridge"), held="Apple"),
                             Decision(kind="base_action", action="RotateLeft"))
    assert "Holding: Apple" in put
    assert any(f.startswith("Nearest Fridge: 2.1 m away, back-left of you") and f.endswith("not visible in the view")
               for f in put)
    assert not any(f.startswith("Marker") for f in put)
    missing = ground_truth_facts(make_keyframe(Subgoal("navigate", "Lamp")), MARKER_3)
    assert "Lamp: none in the scene" in missing


@pytest.mark.parametrize(
    "text, reason",
    [
        ("yes", None),
        ("Yes. The reasoning matches the view.", None),
        ("**YES** - grounded", None),
        ("<think>the apple is visible</think>\nyes", None),
        ("no, the apple is on the left, not the right", JUDGE_REJECTED),
        ("No.", JUDGE_REJECTED),
        ("maybe", JUDGE_UNPARSED),
        ("", JUDGE_UNPARSED),
        ("Answer: yes", JUDGE_UNPARSED),
        ("yesterday it was there", JUDGE_UNPARSED),
    ],
)
def test_parse_verdict(text, reason):
    verdict = parse_verdict(text)
    assert verdict.reason == reason
    if reason is not None:
        assert verdict.detail == text.strip()[:300]


def test_rejection_detail_is_truncated():
    verdict = parse_verdict("no " + "x" * 1000)
    assert verdict.reason == JUDGE_REJECTED and len(verdict.detail) == model_teacher.DETAIL_CHARS


def test_params():
    params = REGISTRY.get("teacher", "openai").params.model_validate({"base_url": "http://10.0.0.5:8000/v1",
                                                                      "model": "Qwen/Qwen3-VL-235B-A22B-Instruct"})
    assert params.generation.temperature == 0.0 and params.generation.max_new_tokens == 256
    assert backends.backend_settings(params).model == "Qwen/Qwen3-VL-235B-A22B-Instruct"
    for kind in ("teacher", "judge"):
        for name in ("qwen_vl", "openai"):
            model = REGISTRY.get(kind, name).params
            with pytest.raises(pydantic.ValidationError):
                model.model_validate({"surely_not_a_field": 1})
            params = model()
            with pytest.raises(pydantic.ValidationError):
                params.generation = None  # frozen


# --------------------------------------------------------------------------- openai backend


def test_openai_teacher_sends_both_images_the_planner_text_and_the_answer(server):
    server.script = [("ok", "Thought: The Apple is ahead to my right, past Marker 3.\nDecision: Marker 3")]
    teacher = _build("teacher", "openai", base_url=server.base_url, model="qwen3-vl-235b", backoff_s=0.01)
    keyframe = make_keyframe()
    planner_prompt = build_prompt(keyframe.planner_input, PromptParams())
    try:
        written = teacher.write(keyframe, MARKER_3, planner_prompt)
    finally:
        teacher.close()
    assert written.text == "Thought: The Apple is ahead to my right, past Marker 3.\nDecision: Marker 3"
    assert (written.tokens_in, written.tokens_out) == (1234, 56)
    assert parse_decision(written.text).decision == MARKER_3  # what the consistency check will see
    body = server.requests[0]["body"]
    assert body["model"] == "qwen3-vl-235b"
    assert (body["max_tokens"], body["temperature"], body["seed"]) == (256, 0.0, 0 + 3 + 12)
    system, user = body["messages"]
    assert isinstance(system["content"], str)
    assert "chain of thought" in system["content"]
    assert "Decision: <the correct action, exactly as given>" in system["content"]
    assert "Marker N (walk to the numbered marker N" in system["content"]  # the planner's own rules
    assert [image.size for image in _images(user["content"])] == [(160, 120), (64, 64)]
    text = user["content"][-1]["text"]
    assert "Instruction: Put an apple in the fridge." in text and "Visible markers: 0, 3" in text
    assert "Correct action: Marker 3" in text and text.endswith("end with the line: Decision: Marker 3")
    assert "- Nearest Apple: 2.2 m away, front-right of you" in text


def test_openai_judge_maps_yes_no_and_anything_else(server):
    server.script = [("ok", "Yes, it is grounded."), ("ok", "No: the Apple is not on the left."), ("ok", "maybe")]
    judge = _build("judge", "openai", base_url=server.base_url, model="qwen3-vl-235b", backoff_s=0.01)
    keyframe = make_keyframe()
    text = "Thought: The Apple is on my left.\nDecision: Marker 3"
    try:
        verdicts = [judge.judge(keyframe, MARKER_3, text) for _ in range(3)]
    finally:
        judge.close()
    assert verdicts[0].passed
    assert verdicts[1].reason == JUDGE_REJECTED and verdicts[1].detail == "No: the Apple is not on the left."
    assert verdicts[2].reason == JUDGE_UNPARSED and not verdicts[2].passed
    body = server.requests[0]["body"]
    assert body["max_tokens"] == 64
    system, user = body["messages"]
    assert "yes or no" in system["content"]
    assert [image.size for image in _images(user["content"])] == [(160, 120), (64, 64)]
    asked = user["content"][-1]["text"]
    assert "Instruction: Put an apple in the fridge." in asked
    assert "Thought: The Apple is on my left.\nDecision: Marker 3" in asked
    assert "Correct action: Marker 3" in asked and "- Objects visible in the view: Apple" in asked


def test_judge_shows_the_prompt_it_is_given(server):
    server.script = [("ok", "yes")]
    judge = _build("judge", "openai", base_url=server.base_url, model="m", backoff_s=0.01)
    keyframe = make_keyframe()
    no_map = build_prompt(keyframe.planner_input, PromptParams(use_map=False))
    try:
        assert judge.judge(keyframe, MARKER_3, "Decision: Marker 3", prompt=no_map).passed
    finally:
        judge.close()
    assert len(_images(server.requests[0]["body"]["messages"][1]["content"])) == 1


def test_teacher_and_judge_share_one_backend(server):
    settings = {"base_url": server.base_url, "model": "m"}
    teacher = _build("teacher", "openai", **settings)
    judge = _build("judge", "openai", **settings, generation={"max_new_tokens": 8})
    backend = teacher.backend
    assert judge.backend is backend
    teacher.close()
    teacher.close()  # a second close releases nothing more
    assert any(shared is backend for shared, _ in backends._shared.values())
    judge.close()
    assert all(shared is not backend for shared, _ in backends._shared.values())


# --------------------------------------------------------------------------- qwen_vl backend


@pytest.fixture(scope="module")
def scripted_qwen_vl(tmp_path_factory: pytest.TempPathFactory):
    """A tiny random Qwen2.5-VL whose greedy decoding spells :data:`TEACHER_ANSWER`."""
    from step_plugins.vlm import tiny

    return tiny.build_tiny_qwen_vl(tmp_path_factory.mktemp("teacher_qwen_vl"), answer=TEACHER_ANSWER)


class Recording:
    """Passes prompts to a backend and keeps them."""

    def __init__(self, backend) -> None:
        self.backend = backend
        self.prompts = []

    def complete(self, prompt, generation, seed):
        self.prompts.append(prompt)
        return self.backend.complete(prompt, generation, seed)


def test_qwen_vl_teacher_writes_through_a_local_checkpoint(scripted_qwen_vl):
    teacher = _build("teacher", "qwen_vl", model=str(scripted_qwen_vl), local_files_only=True)
    judge = _build("judge", "qwen_vl", model=str(scripted_qwen_vl), local_files_only=True)
    model = teacher.backend
    assert judge.backend is model  # one loaded model per process
    teacher.backend = recording = Recording(model)
    keyframe = make_keyframe()
    planner_prompt = build_prompt(keyframe.planner_input, PromptParams())
    try:
        written = teacher.write(keyframe, MARKER_3, planner_prompt)
        (sent,) = recording.prompts
        inputs = model.encode(sent)
        verdict = judge.judge(keyframe, MARKER_3, written.text)  # the scripted model does not say yes
    finally:
        teacher.close()
        judge.close()
    assert isinstance(written.text, str) and written.text == TEACHER_ANSWER
    assert parse_decision(written.text).decision == MARKER_3
    assert written.tokens_in == inputs["input_ids"].shape[1] > 100
    assert written.tokens_out > 0
    images = sent.images()
    assert len(images) == 2
    assert all(np.array_equal(a, b) for a, b in zip(images, planner_prompt.images()))
    assert inputs["image_grid_thw"].shape == (2, 3)  # both images reach the vision tower
    assert "Correct action: Marker 3" in sent.text() and "Visible markers: 0, 3" in sent.text()
    assert verdict.reason == JUDGE_UNPARSED and verdict.detail.startswith("Thought:")
    assert model.model is None  # the last user released it
