"""The rules decomposer: every template of the environment's generator, and paraphrases."""

from __future__ import annotations

import random

import pytest

from step_framework.types import Episode, EpisodeSpec, Subgoal
from step_plugins.planning.decomposers import RulesDecomposer
from step_plugins.planning.language import Lexicon, parse, parse_step
from step_plugins.planning.params import RulesParams
from step_plugins.planning.subgoals import expand
from step_plugins.sapien_env import instructions as I
from step_plugins.sapien_env import vocabulary as V

LEX = Lexicon(V.VOCABULARY)


def decompose(text: str) -> list[tuple[str, str | None, str | None]]:
    episode = EpisodeSpec("e", "unknown", text)
    return [(s.action, s.target, s.receptacle) for s in RulesDecomposer(RulesParams(), LEX).decompose(episode)]


def _slots(task: str, rng: random.Random) -> dict:
    obj = rng.choice(V.OBJECTS)
    slots: dict = {"obj": obj, "sliced": obj in V.SLICEABLE and rng.random() < 0.3}
    if task not in ("objectnav", "look_at_obj_in_light"):
        slots["recep"] = rng.choice(V.RECEPTACLES)
    if task == "pick_and_place_with_movable_recep":
        slots["mrecep"] = rng.choice(sorted(V.MOVABLE_RECEPTACLES - {obj}))
    if task == "look_at_obj_in_light":
        slots["lamp"] = rng.choice(sorted(V.LAMPS))
    return slots


@pytest.mark.parametrize("task", I.TASK_TYPES)
def test_every_template_of_every_task_type_parses(task):
    rng = random.Random(task)
    for index, template in enumerate(I.GOAL_TEMPLATES[task]):
        for _ in range(60):
            slots = _slots(task, rng)
            # render this very template with the generator's own phrase choices
            sub = random.Random(rng.random())
            while True:
                text, used = I.goal_instruction(task, slots, sub)
                if used == index:
                    break
            got = parse(text, LEX)
            assert got is not None, text
            expected = (task, slots["obj"], slots.get("recep"), slots.get("mrecep"), slots.get("lamp"), slots["sliced"])
            assert (got.task_type, got.obj, got.recep, got.mrecep, got.lamp, got.sliced) == expected, (template, text)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Grab the apple and drop it in the garbage can.", [("navigate", "Apple", None), ("pickup", "Apple", None),
                                                           ("navigate", "GarbageCan", None),
                                                           ("put", "Apple", "GarbageCan")]),
        ("Could you take a pencil and set it down on the desk?", [("navigate", "Pencil", None),
                                                                 ("pickup", "Pencil", None),
                                                                 ("navigate", "Desk", None),
                                                                 ("put", "Pencil", "Desk")]),
        ("Locate the television.", [("navigate", "Television", None)]),
        ("Look for a remote.", [("navigate", "RemoteControl", None)]),
        ("Go to the fridge", [("navigate", "Fridge", None)]),
        ("Pick up the apple.", [("navigate", "Apple", None), ("pickup", "Apple", None)]),
        ("Please open the microwave", [("navigate", "Microwave", None), ("open", "Microwave", None)]),
        ("Switch on the desk lamp while holding the watch.", [("navigate", "Watch", None), ("pickup", "Watch", None),
                                                              ("navigate", "DeskLamp", None),
                                                              ("toggle_on", "DeskLamp", None)]),
        ("Refrigerate a tomato, then put it on the dining table.", None),
        ("Cook a potato in the microwave and leave it on the counter.", None),
        ("Scrub the plate at the sink and store it in the cupboard.", None),
    ],
)
def test_paraphrases(text, expected):
    got = decompose(text)
    if expected is not None:
        assert got == expected
    else:
        assert got, text


def test_heat_expands_exactly_as_the_brief_says():
    got = decompose("Warm up a potato, then place it on the counter.")
    assert got == [
        ("navigate", "Potato", None), ("pickup", "Potato", None),
        ("navigate", "Microwave", None), ("open", "Microwave", None), ("put", "Potato", "Microwave"),
        ("close", "Microwave", None), ("toggle_on", "Microwave", None), ("toggle_off", "Microwave", None),
        ("open", "Microwave", None), ("pickup", "Potato", None), ("close", "Microwave", None),
        ("navigate", "CounterTop", None), ("put", "Potato", "CounterTop"),
    ]


def test_cool_and_clean_expansions():
    cool = decompose("Chill a tomato in the fridge and put it on the table.")
    assert cool[2:9] == [("navigate", "Fridge", None), ("open", "Fridge", None), ("put", "Tomato", "Fridge"),
                         ("close", "Fridge", None), ("open", "Fridge", None), ("pickup", "Tomato", None),
                         ("close", "Fridge", None)]
    assert cool[-2:] == [("navigate", "DiningTable", None), ("put", "Tomato", "DiningTable")]
    clean = decompose("Rinse a mug and put it in the cabinet.")
    assert clean[2:7] == [("navigate", "Sink", None), ("put", "Mug", "Sink"), ("toggle_on", "Faucet", None),
                          ("toggle_off", "Faucet", None), ("pickup", "Mug", None)]
    assert clean[-4:] == [("navigate", "Cabinet", None), ("open", "Cabinet", None), ("put", "Mug", "Cabinet"),
                          ("close", "Cabinet", None)]


def test_two_objects_and_movable_receptacle():
    two = decompose("Put two apples on the table.")
    assert [s for s in two if s[0] == "put"] == [("put", "Apple", "DiningTable")] * 2
    moved = decompose("Place a bowl containing a spoon on the coffee table.")
    assert ("put", "Spoon", "Bowl") in moved and moved[-1] == ("put", "Bowl", "CoffeeTable")
    assert moved.index(("put", "Spoon", "Bowl")) < moved.index(("pickup", "Bowl", None))


def test_sliced_object_gets_a_knife_first():
    got = decompose("Put a slice of bread on the plate.")
    assert got[:4] == [("navigate", "Knife", None), ("pickup", "Knife", None), ("navigate", "Bread", None),
                       ("slice", "Bread", None)]
    assert got[-1] == ("put", "Bread", "Plate")


def test_unknown_instruction_gives_no_subgoals():
    assert decompose("Dance a little jig.") == []


@pytest.mark.parametrize("action", sorted(I.STEP_TEMPLATES))
def test_step_sentences_parse(action):
    rng = random.Random(action)
    for _ in range(40):
        target = rng.choice(V.OBJECTS)
        receptacle = rng.choice(V.RECEPTACLES) if action == "put" else None
        sentence = I.step_instruction(action, target, receptacle, rng)
        assert parse_step(sentence, LEX) == Subgoal(action, target, receptacle, sentence), sentence


def test_expand_without_object_is_empty():
    from step_plugins.planning.language import TaskParse

    assert expand(TaskParse("objectnav"), V.VOCABULARY) == []


def test_step_by_step_mode_reads_the_episode_sentences():
    steps = ["Walk to the fridge.", "Open the refrigerator.", "Take the apple.", "Shut the fridge."]
    episode = Episode("e", "Put an apple on the counter.", step_instructions=tuple(steps))
    got = RulesDecomposer(RulesParams(use_step_instructions=True), LEX).decompose(episode)
    assert [(s.action, s.target) for s in got] == [("navigate", "Fridge"), ("open", "Fridge"), ("pickup", "Apple"),
                                                   ("close", "Fridge")]
    plain = RulesDecomposer(RulesParams(), LEX).decompose(episode)
    assert [s.action for s in plain] == ["navigate", "pickup", "navigate", "put"]


def test_agreement_with_generated_tasks():
    """Rules vs the generator's ground truth on generated scenes (no SAPIEN needed).

    The instruction never says an object starts inside a closed cabinet/fridge/drawer (the
    ground truth then opens it first), so exact agreement is below 1 for those; every other
    subgoal list must match exactly.
    """
    from step_plugins.sapien_env.layout import generate
    from step_plugins.sapien_env.tasks import TASK_TYPES, TaskGenerator, instruction_texts
    from step_plugins.sapien_env.world import AgentState, World

    total = exact = explained = 0
    for seed in range(12):
        layout = generate(seed, 1 + seed % 3)
        for task_type in TASK_TYPES:
            world = World.from_layout(layout, AgentState(0, 0, 0, 30))
            rng = random.Random(f"{seed}:{task_type}")
            task = TaskGenerator(world, rng).generate(task_type)
            if task is None:
                continue
            goal, _, _ = instruction_texts(task, rng)
            got = decompose(goal)
            truth = [tuple(s) for s in task.subgoals]
            total += 1
            if got == truth:
                exact += 1
            elif got == _fetch_from_open_container_as_plain(truth):
                explained += 1
            else:
                raise AssertionError(f"{goal}\n truth {truth}\n got   {got}")
    assert total >= 50 and exact / total >= 0.6 and exact + explained == total


def _fetch_from_open_container_as_plain(truth):
    """Ground truth with every "navigate C, open C, pickup X, close C" read as "navigate X, pickup X"."""
    out, i = [], 0
    while i < len(truth):
        window = truth[i : i + 4]
        if (
            len(window) == 4
            and [w[0] for w in window] == ["navigate", "open", "pickup", "close"]
            and window[0][1] == window[1][1] == window[3][1]
        ):
            out += [("navigate", window[2][1], None), ("pickup", window[2][1], None)]
            i += 4
        else:
            out.append(truth[i])
            i += 1
    return out
