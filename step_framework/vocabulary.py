"""The household facts of a benchmark, as one frozen record the environment supplies.

An environment's :meth:`~step_framework.stages.Environment.vocabulary` is the only source of
what its categories are and what they afford: segmenters, mappers, decomposers and planners
read it from the built environment instead of keeping tables of their own. A third-party
environment fills one in for its own world, and the default stages follow it.

An environment may hold some of its phrases back for evaluation (:attr:`Vocabulary.held_out`,
e.g. the wording only its unseen splits use). The environment returns the whole record; the
runner hands stages that are not privileged its :meth:`Vocabulary.public` copy, which neither
lists those phrases nor says which they were.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from .types import Subgoal

#: Stands for the task's object in :attr:`Vocabulary.expansions` (e.g. the thing to heat).
OBJECT = "<object>"

#: Macro subgoal actions an environment may expand into primitives.
MACROS: tuple[str, ...] = ("heat", "cool", "clean", "slice")


def english_plural(phrase: str, irregular: Mapping[str, str]) -> str:
    """The plural of a phrase: an irregular form if listed, else the English ending."""
    if phrase in irregular:
        return irregular[phrase]
    return phrase + ("es" if phrase.endswith(("s", "x", "ch", "sh", "o")) else "s")


def _frozen_mapping(data: Mapping) -> Mapping:
    return MappingProxyType(dict(data))


@dataclass(frozen=True)
class Vocabulary:
    """Categories and their affordances, plus how macro subgoals break into primitives.

    Attributes:
        categories: every category, in the fixed order segmentations and maps index.
        structural: walls, floors and the like: never interaction targets, no map channel.
        traversable: the structural categories the agent walks on (the paper's ground/carpet).
        pickupable: objects the agent can carry.
        receptacles: categories that can hold objects (movable ones included).
        movable_receptacles: pickupable receptacles (a bowl, a box).
        openable: categories that open and close (an object must be opened to be put in).
        toggleable: categories that switch on and off.
        sliceable: objects a held slicer can slice.
        slicers: objects that slice when held.
        lamps: toggleable light sources (ALFRED's look-in-light tasks).
        large: furniture, appliances and structure: a smaller entity seen on the same map
            cell wins it (the map renderer's goal-aware aggregate).
        usual_places: for each pickupable object, the receptacles it is usually found in or
            put on, most likely first.
        expansions: for each macro action (``heat``, ``cool``, ``clean``, ``slice``), the
            primitive subgoals that achieve it; :data:`OBJECT` stands for the task's object.
        phrases: words people use for a category, beyond its own name (``"fridge"`` for
            ``Fridge``), lower case; instruction parsers match them.
        plurals: plural forms that English rules miss (``"knife": "knives"``).
        held_out: phrases of ``phrases`` that only privileged stages may read (the wording an
            evaluation keeps for itself); :meth:`public` drops them, and their plurals.
    """

    categories: tuple[str, ...]
    structural: frozenset[str] = frozenset()
    traversable: frozenset[str] = frozenset()
    pickupable: frozenset[str] = frozenset()
    receptacles: frozenset[str] = frozenset()
    movable_receptacles: frozenset[str] = frozenset()
    openable: frozenset[str] = frozenset()
    toggleable: frozenset[str] = frozenset()
    sliceable: frozenset[str] = frozenset()
    slicers: frozenset[str] = frozenset()
    lamps: frozenset[str] = frozenset()
    large: frozenset[str] = frozenset()
    usual_places: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    expansions: Mapping[str, tuple[Subgoal, ...]] = field(default_factory=dict)
    phrases: Mapping[str, str] = field(default_factory=dict)
    plurals: Mapping[str, str] = field(default_factory=dict)
    held_out: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "categories", tuple(self.categories))
        for name in ("structural", "traversable", "pickupable", "receptacles", "movable_receptacles",
                     "openable", "toggleable", "sliceable", "slicers", "lamps", "large", "held_out"):
            object.__setattr__(self, name, frozenset(getattr(self, name)))
        object.__setattr__(self, "usual_places",
                           _frozen_mapping({k: tuple(v) for k, v in self.usual_places.items()}))
        object.__setattr__(self, "expansions", _frozen_mapping({k: tuple(v) for k, v in self.expansions.items()}))
        object.__setattr__(self, "phrases", _frozen_mapping(self.phrases))
        object.__setattr__(self, "plurals", _frozen_mapping(self.plurals))
        unknown = sorted(self.named() - set(self.categories))
        if unknown:
            raise ValueError(f"vocabulary names categories it does not list: {', '.join(unknown)}")
        stray = sorted(self.held_out - set(self.phrases))
        if stray:
            raise ValueError(f"vocabulary holds out phrases it does not list: {', '.join(stray)}")

    def public(self) -> Vocabulary:
        """This record as stages that are not privileged see it: without the :attr:`held_out`
        phrases, their plural forms, or the list of which they were."""
        if not self.held_out:
            return self
        hidden = self.held_out
        return dataclasses.replace(
            self,
            phrases={p: c for p, c in self.phrases.items() if p not in hidden},
            plurals={p: s for p, s in self.plurals.items() if p not in hidden and s not in hidden},
            held_out=frozenset(),
        )

    def named(self) -> set[str]:
        """Every category any field names (a subset of :attr:`categories` by construction)."""
        names: set[str] = set()
        for group in (self.structural, self.traversable, self.pickupable, self.receptacles,
                      self.movable_receptacles, self.openable, self.toggleable, self.sliceable,
                      self.slicers, self.lamps, self.large):
            names |= group
        for obj, places in self.usual_places.items():
            names |= {obj, *places}
        names |= set(self.phrases.values())
        for steps in self.expansions.values():
            names |= {name for step in steps for name in (step.target, step.receptacle) if name and name != OBJECT}
        return names

    def expand(self, macro: str, obj: str) -> list[Subgoal]:
        """The primitive subgoals of ``macro`` applied to ``obj`` (empty if this world has none)."""
        return [
            Subgoal(
                step.action,
                obj if step.target == OBJECT else step.target,
                obj if step.receptacle == OBJECT else step.receptacle,
                step.text.replace(OBJECT, obj),
            )
            for step in self.expansions.get(macro, ())
        ]

    def tools(self, macro: str) -> frozenset[str]:
        """The categories a macro's expansion uses besides the object (e.g. Microwave for heat)."""
        return frozenset(
            name
            for step in self.expansions.get(macro, ())
            for name in (step.target, step.receptacle)
            if name and name != OBJECT
        )

    def station(self, macro: str) -> str | None:
        """Where a macro puts the object (the Microwave for heat), None if it puts it nowhere."""
        for step in self.expansions.get(macro, ()):
            if step.action == "put" and step.target == OBJECT:
                return step.receptacle
        return None

    def plural(self, phrase: str) -> str:
        """The plural of one of this world's phrases (its ``plurals`` first)."""
        return english_plural(phrase, self.plurals)

    def interactable(self, category: str) -> bool:
        """Whether an instance of ``category`` can be an interaction's target."""
        return category in self.categories and category not in self.structural

    def containers_for(self, obj: str) -> list[str]:
        """Openable categories that may hide ``obj``: its usual ones first, then the rest."""
        usual = [c for c in self.usual_places.get(obj, ()) if c in self.openable]
        return usual + sorted(self.openable - set(usual))

