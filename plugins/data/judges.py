"""The ``rules`` judge: checks the claims a chain of thought makes against the ground truth.

The text is split into sentences; sentences with a negation (``not``, ``no``, ``neither``) make
no claim. Then, per sentence:

* ``wrong_visible`` — a sentence that says what the view shows (``I see``, ``in the view``,
  ``visible``) names an object category the view does not show;
* ``wrong_direction`` — a sentence naming exactly one object category and one egocentric
  direction (``to my left``, ``behind me``, ``front-right``, ...) places it more than
  ``tolerance_deg`` from the true bearing of that category's nearest instance;
* ``wrong_marker_direction`` — the same for ``Marker N``, against the marker's floor point;
* ``unknown_marker`` — the text names a marker the view does not show.

Directions count from the agent's own heading, which is what a heading-normalised map also
shows (up = ahead).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from step_framework.stages import BuildContext
from step_framework.types import Decision

from .components import PASS, Verdict
from .keyframe import Keyframe, bearing_deg, sector_centre

_SENTENCE = re.compile(r"(?<=[.!?;])\s+|\n+")
_NEGATION = re.compile(r"\b(?:not|no|neither|nor|never|cannot|can't|haven't|hasn't|isn't|aren't)\b", re.IGNORECASE)
_SEEING = re.compile(r"\b(?:i see|i can see|in the view|in view|the view shows|visible)\b", re.IGNORECASE)
_MARKER = re.compile(r"\bmarker\s*#?\s*(\d{1,6})\b", re.IGNORECASE)
_WORD = re.compile(r"[A-Za-z][A-Za-z0-9]*")

#: Direction phrases and their sector, longest first (``front-left`` before ``left``).
_DIRECTIONS: tuple[tuple[str, str], ...] = (
    (r"front[\s-]+left|ahead[\s-]+(?:and\s+)?(?:to\s+the\s+)?left", "front-left"),
    (r"front[\s-]+right|ahead[\s-]+(?:and\s+)?(?:to\s+the\s+)?right", "front-right"),
    (r"back[\s-]+left|behind[\s-]+(?:and\s+)?(?:to\s+the\s+)?left", "back-left"),
    (r"back[\s-]+right|behind[\s-]+(?:and\s+)?(?:to\s+the\s+)?right", "back-right"),
    (r"straight\s+ahead|ahead\s+of\s+me|in\s+front\s+of\s+me|directly\s+ahead", "front"),
    (r"behind\s+me|at\s+my\s+back", "back"),
    (r"to\s+my\s+left|on\s+my\s+left", "left"),
    (r"to\s+my\s+right|on\s+my\s+right", "right"),
)
_DIRECTION = re.compile("|".join(f"(?P<d{i}>\\b(?:{p})\\b)" for i, (p, _) in enumerate(_DIRECTIONS)), re.IGNORECASE)


class RulesJudgeParams(BaseModel):
    """Parameters of the `rules` judge."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tolerance_deg: float = Field(
        45.0, ge=0.0, le=180.0,
        description="how far a claimed direction's sector centre may be from the true bearing (45: the sector or, "
        "near its edge, the next one)",
    )


def _norm(text: str) -> str:
    return re.sub(r"[^a-z0-9]", "", text.lower())


def mentioned(sentence: str, categories: Iterable[str]) -> list[str]:
    """Categories a sentence names (``Fridge``, ``counter top``, ``CounterTop``), in order."""
    index = {_norm(c): c for c in categories}
    words = _WORD.findall(sentence)
    found: list[str] = []
    i = 0
    while i < len(words):
        for span in (3, 2, 1):
            key = _norm("".join(words[i:i + span]))
            if len(words) - i >= span and key in index:
                if index[key] not in found:
                    found.append(index[key])
                i += span
                break
        else:
            i += 1
    return found


def directions(sentence: str) -> list[str]:
    """The egocentric sectors a sentence claims, in order."""
    out = []
    for match in _DIRECTION.finditer(sentence):
        index = int(next(k for k, v in match.groupdict().items() if v)[1:])
        out.append(_DIRECTIONS[index][1])
    return out


def _off(bearing: float, claimed: str) -> float:
    diff = abs((bearing - sector_centre(claimed) + 180.0) % 360.0 - 180.0)
    return diff


class RulesJudge:
    """Rejects a text whose claims about the view, objects or markers are false."""

    def __init__(self, params: RulesJudgeParams) -> None:
        self.params = params

    def judge(self, keyframe: Keyframe, label: Decision, text: str, prompt: Any = None) -> Verdict:
        truth = keyframe.truth
        categories = keyframe.vocabulary.categories
        visible = truth.visible_categories()
        markers = keyframe.planner_input.markers
        for sentence in _SENTENCE.split(text):
            sentence = re.sub(r"^\s*(?:thought|decision)\s*:\s*", "", sentence, flags=re.IGNORECASE)
            if not sentence.strip() or _NEGATION.search(sentence):
                continue
            named = mentioned(sentence, categories)
            ids = [int(m) for m in _MARKER.findall(sentence)]
            for marker_id in ids:
                if marker_id not in markers:
                    return Verdict("unknown_marker", f"marker {marker_id} is not in the view: {sentence!r}")
            if _SEEING.search(sentence):
                wrong = [c for c in named if c not in visible]
                if wrong:
                    return Verdict("wrong_visible", f"{', '.join(wrong)} not in view: {sentence!r}")
            claimed = directions(sentence)
            if len(claimed) != 1:
                continue
            if len(ids) == 1 and not named:
                x, y, _ = markers[ids[0]].world
                bearing = bearing_deg(truth.pose, x, y)
                if _off(bearing, claimed[0]) > self.params.tolerance_deg:
                    return Verdict("wrong_marker_direction", f"marker {ids[0]} is at {bearing:.0f}°: {sentence!r}")
            elif len(named) == 1 and not ids:
                obj = truth.nearest(named[0])
                if obj is None:
                    return Verdict("wrong_direction", f"there is no {named[0]} in the scene: {sentence!r}")
                bearing = bearing_deg(truth.pose, *obj.center[:2])
                if _off(bearing, claimed[0]) > self.params.tolerance_deg:
                    return Verdict("wrong_direction", f"the {named[0]} is at {bearing:.0f}°: {sentence!r}")
        return PASS


def build_rules(params: RulesJudgeParams, context: BuildContext) -> RulesJudge:
    """Factory of the ``rules`` judge."""
    return RulesJudge(params)
