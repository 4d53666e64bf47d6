"""Reading instructions: object mentions and the task they describe (no model, no weights).

:func:`read` turns an instruction such as "Rinse a mug and put it in the cabinet" into a
:class:`TaskParse` (task type, object, receptacles, lamp, sliced), or an :class:`Unparsed`
that says why it could not (an :class:`Unread` code). Object phrases come from the
environment's public vocabulary (its phrases and plurals) plus CamelCase splits of every
category; the longest phrase wins. What the task's tools are (the microwave of heat, the sink
and faucet of clean) is read from the vocabulary's expansions, and lamps from its ``lamps``.

The word lists hold the wording of the train splits' instructions and everyday paraphrases of
it, nothing else: the phrasings an environment keeps for its unseen splits are not for a
parser to know (``tests/plugins/test_reserved_phrasings.py`` checks that none is named here).
"""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable
from dataclasses import dataclass

from step_framework.types import SUBGOAL_INTERACTIONS, SUBGOAL_VERBS, Subgoal
from step_framework.vocabulary import Vocabulary

HEAT_WORDS = ("heat", "heated", "warm", "warmed", "hot", "cook", "cooked", "reheat")
COOL_WORDS = ("cool", "cooled", "cold", "chill", "refrigerate", "refrigerated", "freeze", "frozen")
CLEAN_WORDS = ("clean", "cleaned", "rinse", "rinsed", "wash", "washed", "scrub", "scrubbed")
LOOK_WORDS = ("examine", "look at", "study", "check out", "view", "read", "light of", "under the light")
#: Words that, with a lamp named, ask for its light.
LIGHT_WORDS = ("turn on", "switching on", "light", "lamp")
TWO_WORDS = ("two", "both", "pair of", "2", "couple of")
SLICE_WORDS = ("sliced", "slice of", "slices of", "piece of", "pieces of", "chopped")
PUT_WORDS = ("put", "place", "drop", "move", "bring", "carry", "deliver", "leave", "store", "deposit", "take")
#: Taking verbs that, with two categories named, still mean "bring the first to the second".
TAKE_WORDS = ("pick up",)
WITH_WORDS = ("with", "containing", "holding", "that has", "which has", "carrying")


class Unread(str, enum.Enum):
    """Why the rules could not read an instruction: a code to branch on, the words are for people."""

    NO_CATEGORY = "no_category"  # the text names no category of the vocabulary
    ONLY_TOOLS = "only_tools"  # it names only the tools of its state change (the microwave of "heat")
    NO_VERB = "no_verb"  # a step sentence with no verb the rules know
    NO_RECEPTACLE = "no_receptacle"  # a put step that names a single category


@dataclass(frozen=True)
class Unparsed:
    """An instruction (or step sentence) the rules could not read, and why."""

    reason: Unread
    text: str

    def __str__(self) -> str:
        return f"{self.reason.value}: {self.text!r}"


@dataclass(frozen=True)
class Mention:
    """A category named in the text, at character span [start, end)."""

    start: int
    end: int
    category: str
    phrase: str


@dataclass(frozen=True)
class TaskParse:
    """What an instruction asks for: ALFRED's task type and its slots."""

    task_type: str
    obj: str | None = None
    recep: str | None = None
    mrecep: str | None = None
    lamp: str | None = None
    sliced: bool = False
    action: str | None = None  # task_type "single_action": the one primitive asked for


def normalize(text: str) -> str:
    """Lower case, punctuation to spaces, single spaces, padded with one space each side."""
    text = re.sub(r"[^a-z0-9 ]+", " ", text.lower())
    return " " + " ".join(text.split()) + " "


def split_camel(name: str) -> str:
    """``CounterTop`` -> ``counter top``; ``TVStand`` -> ``tv stand``."""
    return re.sub(r"(?<=[a-z])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", name).lower()


def _singular_forms(phrase: str) -> list[str]:
    forms = [phrase]
    if phrase.endswith("knife"):
        forms.append(phrase[:-5] + "knives")
    elif phrase.endswith(("s", "x", "ch", "sh")):
        forms.append(phrase + "es")
    elif phrase.endswith("y") and phrase[-2:-1] not in "aeiou":
        forms.append(phrase[:-1] + "ies")
    elif phrase.endswith("o"):
        forms.extend([phrase + "es", phrase + "s"])
    else:
        forms.append(phrase + "s")
    return forms


class Lexicon:
    """Phrase -> category over an environment's public vocabulary, matched longest phrase first.

    It reads :meth:`Vocabulary.public` whatever it is given: held-out phrases never reach it.
    """

    def __init__(self, vocabulary: Vocabulary) -> None:
        vocabulary = vocabulary.public()
        self.vocabulary = vocabulary
        self.categories = vocabulary.categories
        known = set(self.categories)
        table: dict[str, str] = {}
        for category in self.categories:
            table[split_camel(category)] = category
            table[category.lower()] = category
        for phrase, category in vocabulary.phrases.items():
            if category in known:
                table[phrase.lower()] = category
        self.table: dict[str, str] = {}
        for phrase, category in table.items():
            for form in _singular_forms(phrase) + [vocabulary.plural(phrase)]:
                self.table.setdefault(form, category)
            self.table[phrase] = category
        ordered = sorted(self.table, key=len, reverse=True)
        self._pattern = re.compile(r"(?<= )(" + "|".join(re.escape(p) for p in ordered) + r")(?= )")

    def mentions(self, text: str) -> list[Mention]:
        """Categories named in ``text`` (already normalised), left to right, non-overlapping."""
        found: list[Mention] = []
        position = 0
        while True:
            match = self._pattern.search(text, position)
            if match is None:
                return found
            phrase = match.group(1)
            found.append(Mention(match.start(1), match.end(1), self.table[phrase], phrase))
            position = match.end(1)


def _has(text: str, words: Iterable[str]) -> bool:
    return any(f" {w} " in text for w in words)


def _distinct(mentions: list[Mention]) -> list[Mention]:
    seen: set[str] = set()
    out = []
    for m in mentions:
        if m.category not in seen:
            seen.add(m.category)
            out.append(m)
    return out


#: Step-sentence verbs -> primitive action, checked in this order (the core's table, primitives only).
STEP_VERBS: tuple[tuple[str, tuple[str, ...]], ...] = tuple(
    (action, verbs) for action, verbs in SUBGOAL_VERBS if action in SUBGOAL_INTERACTIONS or action == "navigate"
)


def read(instruction: str, lexicon: Lexicon) -> TaskParse | Unparsed:
    """The task an instruction describes, or why it could not be read."""
    text = normalize(instruction)
    mentions = lexicon.mentions(text)
    if not mentions:
        return Unparsed(Unread.NO_CATEGORY, instruction)
    sliced = _has(text, SLICE_WORDS)
    vocabulary = lexicon.vocabulary
    lamps = [m for m in mentions if m.category in vocabulary.lamps]
    # Words that only name a tool ("in the microwave", "in the sink") are not task objects.
    if lamps and (_has(text, LOOK_WORDS) or _has(text, LIGHT_WORDS)):
        others = _distinct([m for m in mentions if m.category not in vocabulary.lamps])
        if others:
            return TaskParse("look_at_obj_in_light", obj=others[0].category, lamp=lamps[0].category, sliced=sliced)

    modifier = None
    if _has(text, HEAT_WORDS):
        modifier = "heat"
    elif _has(text, COOL_WORDS):
        modifier = "cool"
    elif _has(text, CLEAN_WORDS):
        modifier = "clean"
    if modifier is not None:
        tool = vocabulary.station(modifier)  # where the object goes: the microwave of heat
        objects = _distinct([m for m in mentions if m.category not in vocabulary.tools(modifier)])
        if not objects:
            return Unparsed(Unread.ONLY_TOOLS, instruction)
        if len(objects) > 1:
            recep: str | None = objects[-1].category
        else:  # "clean a mug and put it in the sink": the tool is also where it ends up
            recep = tool if any(m.category == tool and m.start > objects[0].start for m in mentions) else None
        task = {"heat": "pick_heat_then_place_in_recep", "cool": "pick_cool_then_place_in_recep",
                "clean": "pick_clean_then_place_in_recep"}[modifier]
        return TaskParse(task, obj=objects[0].category, recep=recep, sliced=sliced)

    distinct = _distinct(mentions)
    if len(distinct) >= 3:
        first, second, last = distinct[0], distinct[1], distinct[-1]
        between = text[first.end : second.start]
        if _has(between + " ", WITH_WORDS):  # "a bowl with an apple in it", "a mug containing a pen"
            return TaskParse("pick_and_place_with_movable_recep", obj=second.category, mrecep=first.category,
                             recep=last.category, sliced=sliced)
        return TaskParse("pick_and_place_with_movable_recep", obj=first.category, mrecep=second.category,
                         recep=last.category, sliced=sliced)
    if len(distinct) == 2 and _has(text, PUT_WORDS + TAKE_WORDS):
        task = "pick_two_obj_and_place" if _has(text, TWO_WORDS) else "pick_and_place_simple"
        return TaskParse(task, obj=distinct[0].category, recep=distinct[1].category, sliced=sliced)
    if len(distinct) == 1:  # "pick up the apple", "open the fridge": go there and do it
        for action, verbs in STEP_VERBS:
            if action in ("navigate", "put") or (action == "slice" and sliced):
                continue
            if _has(text, verbs):
                return TaskParse("single_action", obj=distinct[0].category, sliced=sliced, action=action)
    # One category (or two without a placing verb): find it.
    return TaskParse("objectnav", obj=distinct[0].category, sliced=sliced)


def parse(instruction: str, lexicon: Lexicon) -> TaskParse | None:
    """The task an instruction describes, or None when :func:`read` cannot read it."""
    task = read(instruction, lexicon)
    return task if isinstance(task, TaskParse) else None


def read_step(sentence: str, lexicon: Lexicon) -> Subgoal | Unparsed:
    """One step-by-step sentence ("Put the apple in the fridge.") as a primitive subgoal, or why not."""
    text = normalize(sentence)
    mentions = _distinct(lexicon.mentions(text))
    if not mentions:
        return Unparsed(Unread.NO_CATEGORY, sentence)
    for action, verbs in STEP_VERBS:
        if _has(text, verbs):
            if action == "put":
                if len(mentions) < 2:
                    return Unparsed(Unread.NO_RECEPTACLE, sentence)
                return Subgoal("put", mentions[0].category, mentions[1].category, sentence.strip())
            return Subgoal(action, mentions[0].category, None, sentence.strip())
    return Unparsed(Unread.NO_VERB, sentence)


def parse_step(sentence: str, lexicon: Lexicon) -> Subgoal | None:
    """One step sentence as a primitive subgoal, or None when :func:`read_step` cannot read it."""
    subgoal = read_step(sentence, lexicon)
    return subgoal if isinstance(subgoal, Subgoal) else None
