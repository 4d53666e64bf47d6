"""STEP-lite's optional parts: the chain-of-thought facts the decision reads (true ones when
forced, its own otherwise), the where-to-look input of each marker, the failure inputs, and
weights without the parts still saving and loading as before."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from step_framework.types import Decision, EpisodeSpec, FailureCode, Observation, PlannerInput, Pose2D, Subgoal
from step_plugins.data.visits import Visits
from step_plugins.lite.features import FAILURES, HISTORY, OUTCOMES, Categories, encode, outcome_tokens
from step_plugins.lite.model import LiteConfig, StepLite, mapped_categories
from step_plugins.lite.planner import batch_of
from step_plugins.lite.weights import FORMAT, FORMAT_EXTENDED, header, load, save
from step_plugins.lite.where import GRID
from step_plugins.vlm.pointing import PromptPoints

CATEGORIES = ["Bowl", "Fridge", "Sink"]


def _batch(b: int = 4, failure: FailureCode | None = None, outcomes=None, left: int | None = None,
           visits: Visits | None = None, age: int | None = None, search: int | None = None) -> dict[str, torch.Tensor]:
    rng = np.random.default_rng(1)
    rows = []
    for i in range(b):
        points = PromptPoints(view_size=(320, 240), map_size=(480, 480),
                              view_markers={m: (30.0 * m, 200.0) for m in range(1, 7)},
                              map_markers={m: (float(rng.uniform(0, 480)), float(rng.uniform(0, 480))) for m in range(1, 7)},
                              map_labels=(("Sink", 100.0, 400.0), ("Fridge", 300.0, 60.0)), map_agent=(239.5, 239.5))
        view = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
        world = rng.integers(0, 256, (480, 480, 3), dtype=np.uint8)
        history = [Decision(kind="marker", marker_id=2), Decision(kind="base_action", action="MoveAhead")]
        rows.append(encode(view, world, points, Categories(CATEGORIES), Subgoal("pickup", "Bowl"), None, history,
                           failure, outcomes, left, visits, age, search))
    batches = [batch_of(r) for r in rows]
    return {k: torch.cat([x[k] for x in batches]) for k in batches[0]}


def _model(**parts: bool) -> StepLite:
    torch.manual_seed(0)
    return StepLite(LiteConfig(categories=CATEGORIES, width=8, hidden=16, **parts)).eval()


def _reaches_only(aware: StepLite, blind: StepLite, one: dict[str, torch.Tensor], other: dict[str, torch.Tensor]) -> None:
    """The two batches (which differ in one input) get other choices from ``aware`` and the same from ``blind``."""
    with torch.no_grad():
        assert not torch.allclose(aware(one)["kind"], aware(other)["kind"])
        assert torch.equal(blind(one)["kind"], blind(other)["kind"])


def _facts(b: int, forced: list[bool], cell: int) -> dict[str, torch.Tensor]:
    where = torch.zeros(b, 2, GRID * GRID)
    where[:, 0, cell] = 1.0
    return {"known": torch.ones(b, 2, dtype=torch.long), "sector": torch.full((b,), 3), "where": where,
            "where_have": torch.tensor([[True, False]] * b), "forced": torch.tensor(forced)}


def test_forced_rows_read_the_true_facts_and_the_others_their_own():
    model, batch = _model(where=True, cot_condition=True), _batch()
    with torch.no_grad():
        own = model(batch)
        mixed = model(batch, _facts(4, [True, False, True, False], cell=5))
        none_forced = model(batch, _facts(4, [False] * 4, cell=5))
        other_cell = model(batch, _facts(4, [True, False, True, False], cell=200))
    for key in ("kind", "markers"):
        assert torch.equal(none_forced[key], own[key])  # nothing forced: the model's own facts
        assert torch.equal(mixed[key][[1, 3]], own[key][[1, 3]])  # rows not forced are untouched
        assert not torch.allclose(mixed[key][[0, 2]], own[key][[0, 2]])  # forced rows read the truth
    # where the truth says the target is moves how the forced rows score their markers
    assert not torch.allclose(mixed["markers"][[0, 2]], other_cell["markers"][[0, 2]])
    assert torch.equal(mixed["where"], own["where"])  # the prediction itself is not forced


def test_without_cot_conditioning_the_facts_change_nothing():
    model, batch = _model(where=True), _batch()
    with torch.no_grad():
        assert torch.equal(model(batch)["kind"], model(batch, _facts(4, [True] * 4, cell=5))["kind"])


def test_the_own_where_prediction_reaches_each_marker():
    model, batch = _model(where=True), _batch()
    with torch.no_grad():
        before = model(batch)
        model.where.affinity.weight.copy_(torch.randn_like(model.where.affinity.weight) * 3)
        after = model(batch)
    assert not torch.allclose(before["where"], after["where"])  # another where-to-look map ...
    valid = torch.isfinite(before["markers"])
    assert not torch.allclose(before["markers"][valid], after["markers"][valid])  # ... scores the markers otherwise
    assert torch.equal(before["kind"], after["kind"])  # and, without cot_condition, only them


def test_failure_inputs_are_encoded_and_reach_the_model():
    plain = _batch()
    failed = _batch(failure=FailureCode.BLOCKED, outcomes=[None, FailureCode.BLOCKED])
    assert plain["failure"][0].item() == 0 and FAILURES[failed["failure"][0].item()] == "blocked"
    assert [OUTCOMES[i] for i in failed["outcomes"][0, -3:].tolist()] == ["<pad>", "ok", "blocked"]
    assert [OUTCOMES[i] for i in plain["outcomes"][0, -3:].tolist()] == ["<pad>", "ok", "ok"]
    with torch.no_grad():
        aware = _model(failure_inputs=True)
        assert not torch.allclose(aware(plain)["kind"], aware(failed)["kind"])
        blind = _model()
        assert torch.equal(blind(plain)["kind"], blind(failed)["kind"])


def test_the_plan_position_is_encoded_and_reaches_only_a_model_that_reads_it():
    assert [_batch(1, left=n)["plan"].item() for n in (None, 0, 1, 2, 7)] == [0, 1, 2, 3, 3]
    _reaches_only(_model(plan_position=True), _model(where=True, failure_inputs=True), _batch(left=0), _batch(left=3))


def test_visit_counts_are_encoded_per_marker_row_and_reach_only_a_model_that_reads_them():
    walked = Visits({2: 3, 5: 1}, here=2)
    batch = _batch(2, visits=walked)
    assert batch["visits"][0, :6].tolist() == pytest.approx([0.0, np.log1p(3), 0.0, 0.0, np.log1p(1), 0.0])
    assert batch["visits_here"][0, 0].item() == pytest.approx(np.log1p(2))
    fresh = _batch(2)
    assert not fresh["visits"].any() and not fresh["visits_here"].any()
    with torch.no_grad():
        aware = _model(visits=True)
        assert not torch.allclose(aware(batch)["markers"][:, :6], aware(fresh)["markers"][:, :6])
        blind = _model(plan_position=True)
        assert torch.equal(blind(batch)["markers"], blind(fresh)["markers"])


def test_the_subgoal_age_is_encoded_in_doubling_buckets_and_reaches_only_a_model_that_reads_it():
    assert [_batch(1, age=n)["age"].item() for n in (None, 0, 1, 2, 3, 4, 7, 8, 31, 32, 900)] == \
        [0, 0, 1, 2, 2, 3, 3, 4, 5, 6, 6]
    _reaches_only(_model(subgoal_age=True), _model(plan_position=True, visits=True), _batch(age=0), _batch(age=20))
    assert "subgoal_age" not in _model(visits=True).config.to_dict()  # off: the header of before
    assert _model(subgoal_age=True).config.to_dict()["subgoal_age"] is True


def test_the_search_age_is_nothing_while_the_object_is_known_and_reaches_only_a_model_that_reads_it():
    assert [_batch(1, search=n)["unknown_for"].item() for n in (None, 0, 1, 2, 3, 4, 8, 15, 16, 900)] == \
        [0, 1, 2, 3, 3, 4, 5, 5, 6, 6]
    _reaches_only(_model(search_age=True), _model(subgoal_age=True), _batch(search=0), _batch(search=12))


def test_the_mapped_categories_are_a_multi_hot_of_the_map_labels():
    cats = torch.tensor([[2, 3, 3, -1], [-1, -1, -1, -1], [0, -1, 1, -1]])
    assert mapped_categories(cats, 4).tolist() == [[0, 0, 1, 1], [0, 0, 0, 0], [1, 1, 0, 0]]


def test_the_mapped_categories_reach_only_a_model_that_reads_them_and_bias_its_destinations():
    sink = Categories(CATEGORIES).index("Sink")
    sink_and_fridge, fridge_only = _batch(2), _batch(2)
    fridge_only["label_cats"] = fridge_only["label_cats"].masked_fill(fridge_only["label_cats"] == sink, -1)
    _reaches_only(_model(mapped=True), _model(search_age=True), sink_and_fridge, fridge_only)
    model = _model(mapped=True, containers=True, navigate=True)
    with torch.no_grad():
        plain = model(sink_and_fridge)["destination"]
        model.destination_mapped.fill_(5.0)
        biased = model(sink_and_fridge)["destination"]
    on_map = mapped_categories(sink_and_fridge["label_cats"], len(Categories(CATEGORIES)))
    assert on_map[:, sink].tolist() == [1.0, 1.0]
    assert torch.allclose(biased - plain, 5.0 * on_map)
    assert "mapped" not in _model(search_age=True).config.to_dict()  # off: the header of before


def test_the_subgoal_memory_is_encoded_per_category_and_reaches_only_a_model_that_reads_it():
    from step_plugins.lite.features import CLOSE, CONTAINER_ACTIONS, OPEN, SubgoalMemory

    vocabulary = Categories(CATEGORIES)
    opening = {"kind": "interaction", "action": CONTAINER_ACTIONS[OPEN], "target": "Fridge"}  # as the planner opens
    memory = SubgoalMemory().after({"kind": "navigate", "target": "Fridge"}).after(opening).after(
        {"kind": "interaction", "action": CONTAINER_ACTIONS[CLOSE], "target": "Sink"}).after(
        {"kind": "marker", "marker_id": 2})
    assert memory == SubgoalMemory(frozenset({"Fridge"}), frozenset({"Fridge"}))
    fridge = vocabulary.index("Fridge")
    assert memory.encode(vocabulary).tolist() == [[int(i == fridge) for i in range(len(vocabulary))]] * 2
    fresh, walked = _batch(2), _batch(2)
    walked["subgoal_memory"] = torch.from_numpy(np.stack([memory.encode(vocabulary)] * 2))
    assert not fresh["subgoal_memory"].any()
    _reaches_only(_model(memory=True), _model(mapped=True), fresh, walked)
    model = _model(memory=True, containers=True, navigate=True)
    with torch.no_grad():
        plain = model(walked)["destination"]
        model.destination_walked.fill_(-5.0)
        biased = model(walked)["destination"]
    assert torch.allclose(biased - plain, -5.0 * walked["subgoal_memory"][:, 0].float())


def test_without_recorded_outcomes_the_last_decision_failed_with_the_failure_code():
    """An on-policy sample that stores meta.failure but no meta.history_outcomes encodes as the
    planner, which learns each outcome from the next call's failure, sees the same moment."""
    batch = _batch(1, failure=FailureCode.NO_ROOM)
    assert [OUTCOMES[i] for i in batch["outcomes"][0, -3:].tolist()] == ["<pad>", "ok", "no_room"]


def test_outcome_tokens_align_with_the_history_and_an_unknown_code_is_other():
    tokens = outcome_tokens(HISTORY + 2, [None] * (HISTORY + 1) + ["no_room"])
    assert tokens[-1] == OUTCOMES.index("no_room") and (tokens[:-1] == OUTCOMES.index("ok")).all()
    assert outcome_tokens(1, ["melted"])[-1] == OUTCOMES.index("other")


def test_weights_without_the_parts_are_written_as_before_and_with_them_load_back(tmp_path):
    old = _model()
    save(old, tmp_path / "old.safetensors")
    saved = header(tmp_path / "old.safetensors")
    assert saved["format"] == FORMAT and set(saved["config"]) == {"categories", "width", "hidden", "use_map", "use_markers"}
    new = _model(where=True, failure_inputs=True, cot_condition=True)
    save(new, tmp_path / "new.safetensors")
    assert header(tmp_path / "new.safetensors")["format"] == FORMAT_EXTENDED
    back = load(tmp_path / "new.safetensors")
    batch = _batch(2)
    with torch.no_grad():
        assert torch.equal(back(batch)["kind"], new(batch)["kind"]) and back.config == new.config
        assert torch.equal(load(tmp_path / "old.safetensors")(batch)["kind"], old(batch)["kind"])


@pytest.mark.parametrize("parts", [{}, {"where": True, "failure_inputs": True, "cot_condition": True, "plan_position": True,
                                             "visits": True, "subgoal_age": True, "containers": True,
                                             "navigate": True}])
def test_the_shipped_size_stays_within_the_weights_budget(parts):
    from step_plugins.lite.weights import SHIPPED_SHA256  # noqa: F401  (the budget is the model card's)

    model = StepLite(LiteConfig(categories=[f"C{i}" for i in range(80)], **parts))
    assert sum(p.numel() for p in model.parameters()) * 4 <= 20 * 1024 * 1024
    assert json.dumps(model.config.to_dict())  # the header stays JSON


def test_a_marker_in_the_direction_of_the_likely_place_reads_more_of_it():
    from step_plugins.lite.model import where_at_markers

    probs = torch.zeros(1, 2, GRID * GRID)
    probs[0, 0, 0 * GRID + GRID // 2] = 1.0  # the target channel: straight ahead, at the window's edge
    ahead, behind, at_it = [0.0, -0.5], [0.0, 0.5], [2 * (GRID // 2 + 0.5) / GRID - 1, 1 / GRID - 1]
    feats = where_at_markers(probs, torch.tensor([[ahead, behind, at_it]]))[0]
    at, toward = feats[:, 0], feats[:, 2]
    assert toward[0] > 0.9 and toward[1] == 0.0 and feats[:, 1].abs().max() == 0  # the receptacle channel is empty
    assert at[2] > at[0] and at[2] > 5.0  # the marker on the likely cell reads its lift


def test_a_model_without_containers_keeps_eight_choices_and_no_container_head(tmp_path):
    from step_plugins.lite.features import CHOICES, CLOSE, OPEN

    assert CHOICES[:8] == ("marker", "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "interact", "stop")
    assert (CHOICES[OPEN], CHOICES[CLOSE]) == ("open", "close")
    old, new = _model(visits=True), _model(visits=True, containers=True)
    assert old.kind.out_features == 8 and not hasattr(old, "container") and "containers" not in old.config.to_dict()
    assert new.kind.out_features == 10 and new.container.out_features == len(CATEGORIES) + 1
    batch = _batch(2)
    with torch.no_grad():
        out_old, out_new = old(batch), new(batch)
    assert out_old["kind"].shape == (2, 8) and "container" not in out_old
    assert out_new["kind"].shape == (2, 10) and out_new["container"].shape == (2, len(CATEGORIES) + 1)
    save(new, tmp_path / "containers.safetensors")
    assert header(tmp_path / "containers.safetensors")["config"]["containers"] is True
    back = load(tmp_path / "containers.safetensors")
    with torch.no_grad():
        assert torch.equal(back(batch)["container"], out_new["container"]) and back.config == new.config


def test_the_shipped_weights_are_the_sight_recipes_network_with_every_choice():
    from step_framework.recipe import merged_data
    from step_plugins.lite.features import CHOICES
    from step_plugins.lite.train_params import LiteTrainRecipe

    model = load()
    recipe = Path(__file__).resolve().parents[3] / "recipes" / "train" / "step-lite-sight.yaml"
    parts = LiteTrainRecipe.model_validate(merged_data(recipe, ["data.dataset=data/none"])).model
    assert model.kind.out_features == len(CHOICES) and model.destination.out_features == len(model.config.categories) + 1
    for part in ("containers", "navigate", "sight", "search_age", "mapped", "memory", "tilt"):
        assert getattr(model.config, part) is getattr(parts, part) is True, part


def test_the_navigate_part_adds_an_eleventh_choice_and_a_destination_head_and_needs_containers(tmp_path):
    from step_plugins.lite.features import CHOICES, NAVIGATE
    from step_plugins.lite.train_params import LiteModelParams

    assert CHOICES[NAVIGATE] == "navigate" and len(CHOICES) == 11
    containers, walking = _model(containers=True), _model(containers=True, navigate=True)
    assert containers.kind.out_features == 10 and not hasattr(containers, "destination")
    assert "navigate" not in containers.config.to_dict()
    assert walking.kind.out_features == 11 and walking.destination.out_features == len(CATEGORIES) + 1
    batch = _batch(2)
    with torch.no_grad():
        out = walking(batch)
    assert out["kind"].shape == (2, 11) and out["destination"].shape == (2, len(CATEGORIES) + 1)
    save(walking, tmp_path / "navigate.safetensors")
    back = load(tmp_path / "navigate.safetensors")
    with torch.no_grad():
        assert torch.equal(back(batch)["destination"], out["destination"]) and back.config == walking.config
    with pytest.raises(ValueError, match="needs the containers part"):
        LiteConfig(categories=CATEGORIES, navigate=True)
    with pytest.raises(ValueError, match="model.navigate needs model.containers"):
        LiteModelParams(navigate=True)


def test_the_camera_tilt_counts_the_looks_that_worked_and_reaches_only_a_model_that_reads_it():
    from step_plugins.lite.features import TILT_RANGE, camera_tilt

    down, up, walk = (Decision(kind="base_action", action="LookDown"), Decision(kind="base_action", action="LookUp"),
                      Decision(kind="marker", marker_id=2))
    assert camera_tilt([]) == 0
    assert camera_tilt([up, walk, up, down]) == -1
    assert camera_tilt([up, up, up], [None, FailureCode.PITCH_LIMIT, None]) == -2  # the failed look left it
    assert camera_tilt([up, up, down], [FailureCode.PITCH_LIMIT]) == -2  # outcomes align with its end: the last failed
    assert camera_tilt([up] * 9) == -TILT_RANGE
    level, tilted = _batch(2), _batch(2)
    assert (level["tilt"] == TILT_RANGE).all()
    tilted["tilt"] = torch.full_like(tilted["tilt"], TILT_RANGE - 3)
    _reaches_only(_model(tilt=True), _model(memory=True), level, tilted)
    assert "tilt" not in _model(memory=True).config.to_dict()  # off: the header of before


def test_reusing_unchanged_map_features_gives_the_same_outputs_and_skips_only_equal_inputs():
    """With reuse_unchanged, a batch whose map equals the last call's skips the map encoder and
    the where head's body, and every output is the one a network without reuse gives; another
    map, or training, runs them again."""
    plain, reusing = _model(where=True, cot_condition=True), _model(where=True, cot_condition=True)
    reusing.reuse_unchanged()
    runs = {"map": 0, "where": 0}
    reusing.map.register_forward_hook(lambda *_: runs.__setitem__("map", runs["map"] + 1))
    reusing.where.body.register_forward_hook(lambda *_: runs.__setitem__("where", runs["where"] + 1))
    first, same_map, other_map = _batch(1), _batch(1), _batch(1)
    same_map["view"] = torch.flip(same_map["view"], dims=[3])
    same_map["tokens"][:, 1] = 2  # another target: the where head's queries change, its body's input does not
    other_map["map_rgb"] = 255 - other_map["map_rgb"]
    with torch.inference_mode():
        for batch, expected in ((first, (1, 1)), (same_map, (1, 1)), (other_map, (2, 2)), (other_map, (2, 2))):
            got, want = reusing(batch), plain(batch)
            assert set(got) == set(want) and all(torch.equal(got[k], want[k]) for k in want)
            assert (runs["map"], runs["where"]) == expected
    reusing.train()
    with torch.inference_mode():
        reusing(other_map)
    assert runs["map"] == 3  # a network in training mode never reuses
