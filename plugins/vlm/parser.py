"""Turns any model answer into a :class:`PlannerReply` (decision and reasoning); never raises.

The prompt asks for ``Thought: ...`` then ``Decision: <action>``. The parser looks for the last
``Decision:`` (or ``Action:`` / ``Answer:``) line and reads the first action in it; without such
a line it takes the *last* action mentioned anywhere in the text (a chain of thought mentions
candidates before it settles). Actions it understands:

* ``Marker 5`` (also ``marker #5``) -> walk to marker 5;
* ``forward`` / ``move ahead``, ``left`` / ``turn left``, ``right`` / ``turn right``,
  ``look_up`` / ``look down`` (also ``tilt up``/``tilt down``);
* ``pickup Apple``, ``put Apple in Fridge``, ``open Fridge``, ``close Fridge``,
  ``toggle_on Lamp`` (``turn on``), ``toggle_off Lamp``, ``slice Bread`` -> an interaction whose
  target is the object (the receptacle for ``put``); the loop ends the subgoal when it is
  the subgoal's own interaction and succeeds;
* ``stop`` / ``done`` -> the subgoal is achieved;
* ``navigate CounterTop`` -> walk to a category on the map, only with ``allow_navigate`` (the
  prompts do not offer it; the data engine's labels for a learner with that choice).

Anything else yields the fallback base action (``RotateLeft`` unless told otherwise: it
changes the view, so the next call sees something new) with ``parse_failed=True``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from step_framework.types import BaseAction, Decision, Interaction, PlannerReply

_DECISION_LINE = re.compile(r"(?:^|\n)[ \t*#>_-]*(?:final\s+)?(?:decision|action|answer)\s*[:：]", re.IGNORECASE)
_LEAD = re.compile(r"^\s*(?:thought|thoughts|reasoning|think)\s*[:：]\s*", re.IGNORECASE)

_MARKER = r"(?P<marker>\bmarker\s*(?:#|no\.?|number|id)?\s*(?P<marker_id>\d{1,6}))"
_INTERACT = (
    r"(?P<verb>\b(?:pick[\s_-]*up|put|place|open|close|toggle[\s_-]*on|toggle[\s_-]*off|"
    r"turn[\s_-]+on|turn[\s_-]+off|slice)\b)"
)
_BASE = (
    r"(?P<base>\b(?:look[\s_-]*up|look[\s_-]*down|tilt[\s_-]+up|tilt[\s_-]+down|"
    r"move[\s_-]*ahead|move[\s_-]+forward|go[\s_-]+forward|forward|"
    r"(?:turn|rotate)[\s_-]*left|(?:turn|rotate)[\s_-]*right|left|right)\b)"
)
_STOP = r"(?P<stop>\b(?:stop|done|finish|finished)\b)"
_NAVIGATE = r"(?P<walk>\bnavigate(?:\s+to)?\b)"
_ACTION = re.compile("|".join((_MARKER, _INTERACT, _BASE, _STOP, _NAVIGATE)), re.IGNORECASE)

_VERBS: dict[str, str] = {
    "pickup": Interaction.PICKUP.value,
    "put": Interaction.PUT.value,
    "place": Interaction.PUT.value,
    "open": Interaction.OPEN.value,
    "close": Interaction.CLOSE.value,
    "toggleon": Interaction.TOGGLE_ON.value,
    "turnon": Interaction.TOGGLE_ON.value,
    "toggleoff": Interaction.TOGGLE_OFF.value,
    "turnoff": Interaction.TOGGLE_OFF.value,
    "slice": Interaction.SLICE.value,
}
_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_STOPWORDS = frozenset({"the", "a", "an", "of", "to", "up", "object"})
_PREPOSITIONS = frozenset({"in", "on", "into", "onto", "inside", "at", "with"})
_END = re.compile(r"[.,;:!?\n()\[\]]")

DEFAULT_FALLBACK = BaseAction.ROTATE_LEFT.value


@dataclass(frozen=True)
class _Found:
    decision: Decision
    start: int


def _norm(word: str) -> str:
    return re.sub(r"[^a-z0-9]", "", word.lower())


def category_index(names: Iterable[str]) -> dict[str, str]:
    """Known category names keyed by their normalised spelling (lower case, letters and digits)."""
    return {_norm(name): name for name in names if _norm(name)}


def _resolve_object(words: list[str], categories: dict[str, str]) -> tuple[str | None, int]:
    """The category named at the start of ``words`` and how many words it used."""
    for span in (3, 2, 1):
        if len(words) >= span:
            key = _norm("".join(words[:span]))
            if key in categories:
                return categories[key], span
    if not words:
        return None, 0
    word = words[0]
    return (word[0].upper() + word[1:]), 1


def object_phrase(text: str, categories: dict[str, str]) -> tuple[str | None, str | None]:
    """(object, receptacle) named at the start of ``text`` (``apple in the fridge``).

    ``categories`` comes from :func:`category_index`; unknown words are capitalised as given.
    """
    clause = _END.split(text, maxsplit=1)[0]
    words = [w for w in _WORD.findall(clause)[:12] if w.lower() not in _STOPWORDS]
    receptacle_words: list[str] = []
    for i, word in enumerate(words):
        if word.lower() in _PREPOSITIONS:
            receptacle_words = [w for w in words[i + 1 :] if w.lower() not in _PREPOSITIONS]
            words = words[:i]
            break
    obj, _ = _resolve_object(words, categories)
    receptacle, _ = _resolve_object(receptacle_words, categories)
    return obj, receptacle


def _decision_for(match: re.Match[str], text: str, categories: dict[str, str], allow_markers: bool,
                  allow_navigate: bool = False) -> Decision | None:
    if match.group("walk"):
        obj = object_phrase(text[match.end() :], categories)[0] if allow_navigate else None
        return Decision(kind="navigate", target=obj) if obj else None
    if match.group("marker"):
        if not allow_markers:
            return None
        return Decision(kind="marker", marker_id=int(match.group("marker_id")))
    if match.group("verb"):
        action = _VERBS[_norm(match.group("verb"))]
        obj, receptacle = object_phrase(text[match.end() :], categories)
        if obj is None and receptacle is None:
            return None
        target = receptacle if action == Interaction.PUT.value and receptacle else obj
        return Decision(kind="interaction", action=action, target=target)
    if match.group("base"):
        word = _norm(match.group("base"))
        if word.endswith("up"):
            action = BaseAction.LOOK_UP.value
        elif word.endswith("down"):
            action = BaseAction.LOOK_DOWN.value
        elif word.endswith("left"):
            action = BaseAction.ROTATE_LEFT.value
        elif word.endswith("right"):
            action = BaseAction.ROTATE_RIGHT.value
        else:
            action = BaseAction.MOVE_AHEAD.value
        return Decision(kind="base_action", action=action)
    return Decision(kind="stop")


def _actions(text: str, categories: dict[str, str], allow_markers: bool, allow_navigate: bool = False) -> list[_Found]:
    found = []
    for match in _ACTION.finditer(text):
        decision = _decision_for(match, text, categories, allow_markers, allow_navigate)
        if decision is not None:
            found.append(_Found(decision, match.start()))
    return found


def parse_decision(
    text: object,
    categories: Iterable[str] = (),
    fallback_action: str = DEFAULT_FALLBACK,
    allow_markers: bool = True,
    allow_navigate: bool = False,
) -> PlannerReply:
    """The decision in a model's answer, with the reasoning before it.

    Args:
        text: the model's full output (anything; non-strings are converted with ``str``).
        categories: known category names, used to spell objects canonically
            (``counter top`` -> ``CounterTop``).
        fallback_action: base action used when nothing can be parsed.
        allow_markers: whether ``Marker N`` is a valid answer (False without markers).
        allow_navigate: whether ``navigate <category>`` is (no prompt offers it).

    Returns:
        A :class:`PlannerReply` with ``raw_text`` and ``reasoning`` set (no cost: the caller
        knows it); ``parse_failed`` is True when the fallback was used.
    """
    raw = text if isinstance(text, str) else str(text)
    by_key = category_index(categories)
    heads = list(_DECISION_LINE.finditer(raw))
    decision: Decision | None = None
    reasoning = raw
    for head in reversed(heads):
        found = _actions(raw[head.end() :], by_key, allow_markers, allow_navigate)
        if found:
            decision = found[0].decision
            reasoning = raw[: head.start()]
            break
    if decision is None:
        found = _actions(raw, by_key, allow_markers, allow_navigate)
        if found:
            decision = found[-1].decision
    failed = decision is None
    if decision is None:
        decision = Decision(kind="base_action", action=fallback_action)
    return PlannerReply(
        decision, reasoning=_LEAD.sub("", reasoning.strip(), count=1).strip(), raw_text=raw, parse_failed=failed
    )
