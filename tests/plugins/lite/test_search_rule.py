"""The search rule: a label over what the network reads, replacing the search teacher's."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from step_framework.errors import UserError
from step_plugins.lite.dataset import build, dataset_vocabulary
from step_plugins.lite.features import CHOICES, NAVIGATE, Categories, SubgoalMemory
from step_plugins.lite.search_rule import LOOK_AROUND_DECISIONS, SearchPlaces, search_label

from .conftest import rewritten

PLACES = SearchPlaces(usual={"Apple": ("CounterTop", "Fridge"), "Bowl": ("Sink",)},
                      openable=frozenset({"Fridge", "Cabinet"}), pickupable=frozenset({"Apple", "Bowl"}))
CATEGORIES = Categories(["Apple", "Cabinet", "CounterTop", "Fridge", "Microwave"])
MARKER_LABEL = {"kind": "marker", "marker_id": 3}
OLD = LOOK_AROUND_DECISIONS  # a search that has looked around


def _sample(label: dict = MARKER_LABEL, mapped: tuple[str, ...] = ("CounterTop", "Fridge", "Cabinet"),
            source: str = "explorer", failure: str | None = None, where: tuple[float, float] = (1.0, 2.0)):
    return SimpleNamespace(label=label, meta={
        "label_source": source, "failure": failure, "where": {"Apple": [list(where)]},
        "facts": {"target": "Apple", "known": False, "distance_m": where[0]},
        "points": {"map_labels": [[c, 10.0, 20.0] for c in mapped]}})


def _label(sample, walked=(), opened=(), age=OLD, previous=None):
    return search_label(sample, SubgoalMemory(frozenset(walked), frozenset(opened)), age, previous, PLACES, CATEGORIES)


def test_the_places_are_the_usual_ones_first_then_for_an_object_to_pick_up_every_other_container():
    assert PLACES.of("Apple") == ["CounterTop", "Fridge", "Cabinet"]
    assert PLACES.of("Microwave") == []  # not picked up: no container hides it
    vocabulary = SimpleNamespace(usual_places={"Apple": ("Fridge",)}, openable={"Fridge"}, pickupable={"Apple"})
    assert SearchPlaces.from_vocabulary(vocabulary).of("Apple") == ["Fridge"]


def test_after_the_look_around_the_search_walks_to_the_first_mapped_place_not_walked_to_yet():
    from step_plugins.lite.features import search_age

    assert search_age(OLD - 1) != search_age(OLD)  # the network's input tells the look around from the rest
    assert _label(_sample(), age=OLD - 1) is None  # still looking around: the teacher's turn stands
    assert _label(_sample()) == {"kind": "navigate", "target": "CounterTop"}
    assert _label(_sample(), walked=["CounterTop"]) == {"kind": "navigate", "target": "Fridge"}
    assert _label(_sample(mapped=("Cabinet",))) == {"kind": "navigate", "target": "Cabinet"}
    rotate = {"kind": "base_action", "action": "RotateLeft"}
    assert _label(_sample(rotate), walked=["CounterTop", "Fridge"]) == {"kind": "navigate", "target": "Cabinet"}
    assert _label(_sample(), walked=["CounterTop", "Fridge", "Cabinet"]) is None  # all visited: it explores
    assert _label(_sample(mapped=())) is None


def test_the_rule_keeps_the_teachers_local_moves_and_every_label_it_did_not_give():
    assert _label(_sample({"kind": "navigate", "target": "CounterTop"})) is None  # the same walk
    assert _label(_sample({"kind": "interaction", "action": "CloseObject", "target": "Fridge"})) is None
    assert _label(_sample({"kind": "base_action", "action": "LookDown"})) is None
    assert _label(_sample(source="expert")) is None
    assert _label(_sample(), age=None) is None  # the object is known: the expert's path is the label
    unnamed = SearchPlaces(usual={"Apple": ("Shelf", "Fridge")}, openable=frozenset(), pickupable=frozenset())
    assert search_label(_sample(mapped=("Shelf", "Fridge")), SubgoalMemory(), OLD, None, unnamed, CATEGORIES) == \
        {"kind": "navigate", "target": "Fridge"}  # a place the model has no category for is skipped


def test_a_container_walked_to_is_opened_once_when_the_walk_went_fine():
    walk = {"kind": "navigate", "target": "Fridge"}
    opening = {"kind": "interaction", "action": "OpenObject", "target": "Fridge"}
    assert _label(_sample(), walked=["CounterTop", "Fridge"], previous=walk) == opening
    assert _label(_sample(failure="unreachable"), walked=["CounterTop", "Fridge"], previous=walk) == \
        {"kind": "navigate", "target": "Cabinet"}
    assert _label(_sample(), walked=["CounterTop", "Fridge"], opened=["Fridge"], previous=walk) == \
        {"kind": "navigate", "target": "Cabinet"}
    counter = {"kind": "navigate", "target": "CounterTop"}
    assert _label(_sample(), walked=["CounterTop"], previous=counter) == walk  # a counter does not open


def test_the_rules_label_does_not_depend_on_where_the_object_is():
    for walked in ((), ("CounterTop",), ("CounterTop", "Fridge")):
        labels = {json.dumps(_label(_sample(where=where), walked=walked)) for where in ((1.0, 2.0), (7.5, -3.0))}
        assert len(labels) == 1


def _searching(sample: dict) -> dict:
    """From step 1 on the Bowl is not known and the search teacher labels; the map shows a Fridge too."""
    if sample["stream"] == "A" and sample["step"] >= 1:
        sample["meta"]["facts"]["known"] = False
        sample["meta"]["label_source"] = "explorer"
        sample["meta"]["points"]["map_labels"].append(["Fridge", 300.0, 300.0])
    return sample


def test_the_dataset_relabels_the_search_teachers_labels_and_counts_them(navigate_dataset, tmp_path):
    from step_plugins.lite.dataset import _cache_key

    searching = rewritten(navigate_dataset, tmp_path / "search", _searching)
    categories = ["Bowl", "CounterTop", "Fridge", "Sink"]
    plain = build(searching, "train", categories, containers=True, navigate=True)
    ruled = build(searching, "train", categories, containers=True, navigate=True, search=PLACES)
    changed = plain.kind != ruled.kind
    # the Bowl's places the model knows: the Sink (walked to at step 4, the teacher's own label), then
    # the Fridge; steps 5 and 6 are interactions; so step 7's marker becomes the walk to the Fridge
    assert changed.sum() == 8 and ruled.dropped["relabelled/search_rule/navigate"] == 8
    assert (plain.kind[changed] == CHOICES.index("marker")).all() and (ruled.kind[changed] == NAVIGATE).all()
    assert (ruled.container[changed] == Categories(categories).index("Fridge")).all() and (ruled.marker[changed] == -1).all()
    assert np.array_equal(plain.inputs["view"], ruled.inputs["view"])
    assert _cache_key(searching, "train", categories, "all", True, True) != \
        _cache_key(searching, "train", categories, "all", True, True, search=PLACES)


def test_the_recipe_asks_for_the_choices_the_rule_labels():
    from step_plugins.lite.train_params import LiteTrainRecipe

    with pytest.raises(ValueError, match="search_rule needs model.navigate"):
        LiteTrainRecipe.model_validate({"trainer": "step_lite", "name": "t", "model": {"containers": True},
                                        "data": {"dataset": "d", "search_rule": True}})


def test_the_places_come_from_the_vocabulary_of_the_environment_the_dataset_ran_on(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"recipe": {"environment": {"type": "sapien", "params": {}}}}))
    vocabulary = dataset_vocabulary(tmp_path)
    assert "Fridge" in SearchPlaces.from_vocabulary(vocabulary).of("Apple")
    (tmp_path / "manifest.json").write_text(json.dumps({"recipe": {"environment": {"type": "nowhere"}}}))
    with pytest.raises(UserError, match=r"manifest.json: recipe.environment.type: unknown environment 'nowhere'"):
        dataset_vocabulary(tmp_path)
    with pytest.raises(UserError, match="manifest.json: cannot read it"):
        dataset_vocabulary(tmp_path / "elsewhere")
    (tmp_path / "manifest.json").write_text(json.dumps({"recipe": {}}))
    with pytest.raises(UserError, match="names no environment"):
        dataset_vocabulary(tmp_path)
