"""The rules decomposer: every train template of the environment's generator, paraphrases, and a
clean failure (a reason code, no crash) on the phrasings the unseen splits keep for themselves."""

from __future__ import annotations

import random

import pytest

from step_framework.types import Episode, EpisodeSpec, Subgoal
from step_plugins.planning.decomposers import Decomposition, RulesDecomposer
from step_plugins.planning.language import Lexicon, Unread, parse, parse_step, read, read_step, split_camel
from step_plugins.planning.params import RulesParams
from step_plugins.planning.subgoals import expand
from step_plugins.sapien_env import instructions as I
from step_plugins.sapien_env import vocabulary as V

PUBLIC = V.VOCABULARY.public()  # what the runner hands the rules decomposer
LEX = Lexicon(PUBLIC)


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


def _drawn(task: str, index: int, slots: dict, rng: random.Random, allow_reserved: bool) -> str:
    """A goal sentence of template ``index``, with the generator's own phrase choices."""
    while True:
        text, used = I.goal_instruction(task, slots, rng, allow_reserved)
        if used == index:
            return text


@pytest.mark.parametrize("task", I.TASK_TYPES)
def test_every_train_template_of_every_task_type_parses(task):
    rng = random.Random(task)
    for index in I.template_choices(I.GOAL_TEMPLATES[task], allow_reserved=False):
        for _ in range(60):
            slots = _slots(task, rng)
            text = _drawn(task, index, slots, random.Random(rng.random()), allow_reserved=False)
            got = parse(text, LEX)
            assert got is not None, text
            expected = (task, slots["obj"], slots.get("recep"), slots.get("mrecep"), slots.get("lamp"), slots["sliced"])
            assert (got.task_type, got.obj, got.recep, got.mrecep, got.lamp, got.sliced) == expected, text


def _attempt(text: str, steps: tuple[str, ...] = ()) -> Decomposition:
    params = RulesParams(use_step_instructions=bool(steps))
    return RulesDecomposer(params, LEX).attempt(Episode("e", text, step_instructions=steps))


def _clean(outcome: Decomposition, text: str) -> None:
    """Subgoals of the vocabulary's categories, or none and a reason code that names the text."""
    if outcome.subgoals:
        assert outcome.failure is None, text
        assert all(isinstance(s, Subgoal) and s.target in V.CATEGORIES for s in outcome.subgoals), text
    else:
        assert outcome.failure is not None and isinstance(outcome.failure.reason, Unread), text
        assert outcome.failure.text == text and outcome.failure.reason.value in str(outcome.failure)


@pytest.mark.parametrize("task", I.TASK_TYPES)
def test_reserved_goal_templates_fail_cleanly(task):
    rng = random.Random(f"reserved:{task}")
    reserved = [i for i, t in enumerate(I.GOAL_TEMPLATES[task]) if t in I.RESERVED_TEMPLATES]
    for index in reserved:
        for _ in range(60):
            text = _drawn(task, index, _slots(task, rng), random.Random(rng.random()), allow_reserved=True)
            _clean(_attempt(text), text)


@pytest.mark.parametrize("action", sorted(I.STEP_TEMPLATES))
def test_reserved_step_templates_fail_cleanly(action):
    rng = random.Random(f"reserved:{action}")
    for template in (t for t in I.STEP_TEMPLATES[action] if t in I.RESERVED_TEMPLATES):
        for _ in range(20):
            target = rng.choice(V.OBJECTS)
            receptacle = rng.choice(V.RECEPTACLES) if action == "put" else None
            sentence = I.render_step(template, receptacle, I.phrase(target, rng),
                                     I.phrase(receptacle, rng) if receptacle else "")
            got = read_step(sentence, LEX)
            assert isinstance(got, Subgoal) or isinstance(got.reason, Unread), sentence
            _clean(_attempt("Dance a little jig.", (sentence,)), "Dance a little jig.")  # steps fail: the goal's reason


@pytest.mark.parametrize(
    ("text", "reason"),
    [("Dance a little jig.", Unread.NO_CATEGORY), ("Heat it up in the microwave.", Unread.ONLY_TOOLS)],
)
def test_an_unreadable_goal_says_why(text, reason):
    outcome = _attempt(text)
    assert outcome.subgoals == () and outcome.failure.reason is reason
    assert read(text, LEX).reason is reason and parse(text, LEX) is None


@pytest.mark.parametrize(
    ("sentence", "reason"),
    [("Frobnicate the apple.", Unread.NO_VERB), ("Put the apple.", Unread.NO_RECEPTACLE),
     ("Walk to the doorway.", Unread.NO_CATEGORY)],
)
def test_an_unreadable_step_says_why(sentence, reason):
    assert read_step(sentence, LEX).reason is reason and parse_step(sentence, LEX) is None
    steps = ("Walk to the apple.", sentence)
    outcome = _attempt("Find the apple.", steps)  # a step it cannot read: the goal instead
    assert [(s.action, s.target) for s in outcome.subgoals] == [("navigate", "Apple")]


def test_the_lexicon_knows_no_held_out_phrase():
    assert V.VOCABULARY.held_out and not PUBLIC.held_out
    from_names = {form for c in V.CATEGORIES for form in (split_camel(c), c.lower())}
    for lexicon in (LEX, Lexicon(V.VOCABULARY)):  # it reads the public record whatever it is given
        assert not (set(lexicon.table) & V.VOCABULARY.held_out) - from_names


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
        ("Turn on the desk lamp while holding the watch.", [("navigate", "Watch", None), ("pickup", "Watch", None),
                                                              ("navigate", "DeskLamp", None),
                                                              ("toggle_on", "DeskLamp", None)]),
        ("Refrigerate a tomato, then put it on the dining table.", None),
        ("Cook a potato in the microwave and leave it on the counter.", None),
        ("Scrub the plate at the sink and store it in the cabinet.", None),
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
def test_train_step_sentences_parse(action):
    rng = random.Random(action)
    for _ in range(40):
        target = rng.choice(V.OBJECTS)
        receptacle = rng.choice(V.RECEPTACLES) if action == "put" else None
        sentence = I.step_instruction(action, target, receptacle, rng, allow_reserved=False)
        assert parse_step(sentence, LEX) == Subgoal(action, target, receptacle, sentence), sentence


def test_expand_without_object_is_empty():
    from step_plugins.planning.language import TaskParse

    assert expand(TaskParse("objectnav"), V.VOCABULARY) == []


def test_step_by_step_mode_reads_the_episode_sentences():
    steps = ["Walk to the fridge.", "Open the fridge.", "Take the apple.", "Close the fridge."]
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
            goal, _, _ = instruction_texts(task, rng, allow_reserved=False)  # the train wording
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
