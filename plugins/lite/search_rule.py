"""A search label that is a function of what STEP-lite reads (``data.search_rule``).

The on-policy rounds label a state whose object is not known with the search teacher's decision
(:mod:`step_plugins.data.labeller`). That teacher, the heuristic planner, picks where to walk from
its private lists of places already checked and from which instance is nearest, so the same
network input carries a walk in one sample and a marker in the next, and the network learns the
average: it almost never walks to a container during a long search (docs/step-lite.md).

:func:`search_label` relabels those states with a rule over the inputs the network has: the
subgoal's object, the categories the map labels (``model.mapped``), the categories walked to and
opened for the subgoal (``model.memory``) and how long the search has gone on (``search_age``):

1. the first :data:`LOOK_AROUND_DECISIONS` decisions of a search keep the teacher's label (it
   turns on the spot to look around);
2. the teacher's interactions (opening, closing a container) and camera tilts are kept: they are
   the local moves of looking into a place the agent stands at;
3. right after a walk to a container of the object's places that went fine, that container is
   opened, once per subgoal;
4. else the agent walks to the first of the object's places (:class:`SearchPlaces`) that the map
   labels and that the subgoal has not walked to yet;
5. else (every mapped place visited) the teacher's label stands: it explores.

The rule reads nothing the network does not: neither where the object is nor the teacher's memory.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from step_framework.types import Interaction
from step_framework.vocabulary import Vocabulary
from step_plugins.data.records import Sample

from .features import Categories, SubgoalMemory

#: Decisions of a search (``search_age``) during which the teacher's look around is kept; a
#: boundary of the ``search_age`` buckets, so the network reads the rule's condition as it is.
LOOK_AROUND_DECISIONS: int = 4

#: Base actions the rule keeps: camera tilts look at or into what is in front of the agent.
KEPT_BASE_ACTIONS: frozenset[str] = frozenset({"LookDown", "LookUp"})


@dataclass(frozen=True)
class SearchPlaces:
    """Where each object may be, in the order the rule visits them: the places it usually is
    (the vocabulary's ``usual_places``), then for an object that can be picked up every other
    container, and which of those open."""

    usual: Mapping[str, tuple[str, ...]]
    openable: frozenset[str]
    pickupable: frozenset[str]

    @classmethod
    def from_vocabulary(cls, vocabulary: Vocabulary) -> SearchPlaces:
        return cls(dict(vocabulary.usual_places), frozenset(vocabulary.openable), frozenset(vocabulary.pickupable))

    def of(self, target: str) -> list[str]:
        """The places to look for ``target`` in, first first."""
        usual = list(self.usual.get(target, ()))
        rest = sorted(self.openable - set(usual)) if target in self.pickupable else []
        return usual + rest


def mapped_categories(sample: Sample) -> set[str]:
    """The categories the sample's map labels (its prompt's ``map_labels``)."""
    return {str(label[0]) for label in (sample.meta.get("points") or {}).get("map_labels", [])}


def search_label(sample: Sample, memory: SubgoalMemory, search_age: int | None, previous: Mapping[str, Any] | None,
                 places: SearchPlaces, categories: Categories) -> dict[str, Any] | None:
    """The rule's label for ``sample`` (a decision record), or None to keep the sample's own.

    ``memory`` and ``search_age`` are the sample's replayed inputs; ``previous`` the decision
    taken at the subgoal's sample before (None at its first); only categories the model knows
    (``categories``) are walked to or opened."""
    label, facts = sample.label or {}, sample.meta.get("facts") or {}
    target = facts.get("target")
    if sample.meta.get("label_source") != "explorer" or search_age is None or not target:
        return None
    if search_age < LOOK_AROUND_DECISIONS or label.get("kind") == "interaction":
        return None
    if label.get("kind") == "base_action" and label.get("action") in KEPT_BASE_ACTIONS:
        return None
    ordered = [p for p in places.of(str(target)) if categories.index(p)]
    previous = previous or {}
    walked_to = previous.get("target") if previous.get("kind") == "navigate" else None
    if (walked_to in ordered and walked_to in places.openable and walked_to not in memory.opened
            and sample.meta.get("failure") is None):
        return {"kind": "interaction", "action": Interaction.OPEN.value, "target": walked_to}
    shown = mapped_categories(sample)
    for place in ordered:
        if place in shown and place not in memory.walked:
            same = label.get("kind") == "navigate" and label.get("target") == place
            return None if same else {"kind": "navigate", "target": place}
    return None
