"""The benchmark's category vocabulary and object affordances (ALFRED names).

Importable without SAPIEN: segmenters, mappers and instruction parsers read it cheaply.
``VOCABULARY`` is what :meth:`SapienEnvironment.vocabulary` returns; the tables it is built
from are this environment's own (other stages read the record, never these tables). It holds
the reserved synonyms of :mod:`.phrases` out (``held_out``): stages that are not privileged get
``VOCABULARY.public()``, which does not list them.
"""

from __future__ import annotations

from dataclasses import dataclass

from step_framework.types import Subgoal
from step_framework.vocabulary import OBJECT, Vocabulary

from .phrases import IRREGULAR_PLURALS, PARAPHRASES, PHRASES, RESERVED_PHRASES

#: Structural categories (traversable: Floor and Carpet).
STRUCTURE: tuple[str, ...] = ("Floor", "Carpet", "Wall")
TRAVERSABLE: frozenset[str] = frozenset({"Floor", "Carpet"})

#: Pickupable objects.
OBJECTS: tuple[str, ...] = (
    "Apple", "Tomato", "Potato", "Bread", "Egg", "Lettuce",
    "Mug", "Cup", "Bowl", "Plate", "Pan", "Pot", "Kettle",
    "Knife", "ButterKnife", "Spoon", "Fork", "Spatula", "Ladle",
    "SaltShaker", "PepperShaker", "DishSponge", "SoapBottle", "WineBottle",
    "Book", "CellPhone", "RemoteControl", "KeyChain", "CreditCard", "Pen", "Pencil",
    "Newspaper", "AlarmClock", "Pillow", "Vase", "Statue", "Candle", "Watch", "Laptop", "Box",
    "SoapBar", "Towel", "Cloth", "ToiletPaper", "SprayBottle", "TissueBox",
)

#: Furniture and appliances that hold objects (not pickupable).
RECEPTACLES: tuple[str, ...] = (
    "CounterTop", "Fridge", "Cabinet", "Drawer", "Microwave", "Sink", "StoveBurner",
    "Toaster", "CoffeeMachine", "DiningTable", "CoffeeTable", "SideTable", "Desk", "Shelf",
    "TVStand", "Sofa", "ArmChair", "Bed", "Dresser", "Toilet", "Bathtub", "GarbageCan",
)

#: Fixtures that are interactable but hold nothing.
FIXTURES: tuple[str, ...] = ("Faucet", "FloorLamp", "DeskLamp", "Television")

#: The full vocabulary in its fixed order.
CATEGORIES: tuple[str, ...] = STRUCTURE + RECEPTACLES + FIXTURES + OBJECTS

#: Objects that are also receptacles (ALFRED's movable receptacles).
MOVABLE_RECEPTACLES: frozenset[str] = frozenset({"Bowl", "Plate", "Pot", "Pan", "Mug", "Cup", "Box"})
OPENABLE: frozenset[str] = frozenset({"Fridge", "Cabinet", "Drawer", "Microwave"})
TOGGLEABLE: frozenset[str] = frozenset(
    {"Faucet", "FloorLamp", "DeskLamp", "Television", "Microwave", "StoveBurner", "Toaster", "CoffeeMachine"}
)
SLICEABLE: frozenset[str] = frozenset({"Apple", "Tomato", "Potato", "Bread", "Lettuce"})
#: What can slice (held while slicing).
SLICERS: frozenset[str] = frozenset({"Knife", "ButterKnife"})
LAMPS: frozenset[str] = frozenset({"FloorLamp", "DeskLamp"})

#: ALFRED's state-change targets: what may be cleaned in a sink, heated in a microwave,
#: cooled in a fridge.
CLEANABLE: frozenset[str] = frozenset(
    {"Apple", "Tomato", "Potato", "Lettuce", "Egg", "Mug", "Cup", "Bowl", "Plate", "Pan", "Pot",
     "Knife", "ButterKnife", "Spoon", "Fork", "Spatula", "Ladle", "DishSponge", "Cloth", "SoapBar"}
)
HEATABLE: frozenset[str] = frozenset({"Apple", "Tomato", "Potato", "Bread", "Egg", "Mug", "Cup", "Bowl", "Plate"})
COOLABLE: frozenset[str] = frozenset(
    {"Apple", "Tomato", "Potato", "Bread", "Egg", "Lettuce", "Mug", "Cup", "Bowl", "Plate", "Pan", "Pot",
     "WineBottle"}
)

ROOM_TYPES: tuple[str, ...] = ("Kitchen", "LivingRoom", "Bedroom", "Bathroom")

#: Where each object may start (and may be put): receptacle categories, in preference order.
OBJECT_RECEPTACLES: dict[str, tuple[str, ...]] = {
    "Apple": ("CounterTop", "DiningTable", "Fridge", "Bowl", "Plate", "GarbageCan", "CoffeeTable"),
    "Tomato": ("CounterTop", "DiningTable", "Fridge", "Bowl", "Plate", "Sink"),
    "Potato": ("CounterTop", "DiningTable", "Fridge", "Bowl", "Plate", "Pot", "Pan"),
    "Bread": ("CounterTop", "DiningTable", "Fridge", "Plate", "Toaster"),
    "Egg": ("CounterTop", "DiningTable", "Fridge", "Bowl", "Pan", "Pot"),
    "Lettuce": ("CounterTop", "DiningTable", "Fridge", "Bowl", "Plate"),
    "Mug": ("CounterTop", "DiningTable", "Cabinet", "CoffeeMachine", "Sink", "Desk", "Shelf", "Fridge"),
    "Cup": ("CounterTop", "DiningTable", "Cabinet", "Sink", "Shelf", "Fridge"),
    "Bowl": ("CounterTop", "DiningTable", "Cabinet", "Shelf", "Fridge", "CoffeeTable"),
    "Plate": ("CounterTop", "DiningTable", "Cabinet", "Shelf", "Fridge"),
    "Pan": ("StoveBurner", "CounterTop", "Cabinet", "Sink"),
    "Pot": ("StoveBurner", "CounterTop", "Cabinet", "Sink"),
    "Kettle": ("StoveBurner", "CounterTop", "Shelf"),
    "Knife": ("CounterTop", "DiningTable", "Drawer"),
    "ButterKnife": ("CounterTop", "DiningTable", "Drawer"),
    "Spoon": ("CounterTop", "DiningTable", "Drawer", "Cup", "Mug"),
    "Fork": ("CounterTop", "DiningTable", "Drawer"),
    "Spatula": ("CounterTop", "Drawer", "Pan"),
    "Ladle": ("CounterTop", "Drawer", "Pot"),
    "SaltShaker": ("CounterTop", "DiningTable", "Cabinet", "Shelf"),
    "PepperShaker": ("CounterTop", "DiningTable", "Cabinet", "Shelf"),
    "DishSponge": ("CounterTop", "Sink", "Plate"),
    "SoapBottle": ("CounterTop", "Sink", "Shelf", "Cabinet", "Toilet"),
    "WineBottle": ("CounterTop", "DiningTable", "Fridge", "Shelf", "Cabinet"),
    "Book": ("Desk", "SideTable", "Shelf", "Bed", "Sofa", "CoffeeTable", "Dresser", "DiningTable"),
    "CellPhone": ("Desk", "SideTable", "Bed", "Sofa", "Dresser", "CoffeeTable", "Drawer", "Box"),
    "RemoteControl": ("Sofa", "CoffeeTable", "TVStand", "ArmChair", "SideTable", "Drawer", "Box"),
    "KeyChain": ("SideTable", "Dresser", "Desk", "CoffeeTable", "Drawer", "Shelf", "Box"),
    "CreditCard": ("SideTable", "Desk", "Dresser", "CoffeeTable", "Drawer", "CounterTop", "Box"),
    "Pen": ("Desk", "SideTable", "Drawer", "Shelf", "Mug", "Box"),
    "Pencil": ("Desk", "SideTable", "Drawer", "Shelf", "Mug", "Box"),
    "Newspaper": ("CoffeeTable", "Sofa", "ArmChair", "SideTable", "DiningTable"),
    "AlarmClock": ("SideTable", "Desk", "Dresser", "Shelf"),
    "Pillow": ("Bed", "Sofa", "ArmChair"),
    "Vase": ("Shelf", "SideTable", "CoffeeTable", "DiningTable", "Dresser", "TVStand"),
    "Statue": ("Shelf", "SideTable", "CoffeeTable", "Dresser", "TVStand", "Desk"),
    "Candle": ("Shelf", "DiningTable", "Bathtub", "Toilet", "SideTable", "CounterTop"),
    "Watch": ("SideTable", "Dresser", "Desk", "Drawer", "Box"),
    "Laptop": ("Desk", "Bed", "Sofa", "CoffeeTable", "DiningTable"),
    "Box": ("Shelf", "Desk", "CoffeeTable", "Sofa", "Dresser", "SideTable"),
    "SoapBar": ("Sink", "Bathtub", "Toilet", "CounterTop", "Shelf"),
    "Towel": ("Bathtub", "CounterTop", "Shelf", "Toilet"),
    "Cloth": ("Bathtub", "CounterTop", "Sink", "Shelf", "Cabinet"),
    "ToiletPaper": ("Toilet", "Shelf", "Cabinet", "CounterTop"),
    "SprayBottle": ("Toilet", "Shelf", "Cabinet", "CounterTop"),
    "TissueBox": ("SideTable", "Dresser", "Toilet", "Shelf", "Desk", "CoffeeTable"),
}


@dataclass(frozen=True)
class CategoryInfo:
    """Affordances of one category."""

    name: str
    kind: str  # "structure" | "receptacle" | "fixture" | "object"
    pickupable: bool
    receptacle: bool
    openable: bool
    toggleable: bool
    sliceable: bool


def _kind(name: str) -> str:
    if name in STRUCTURE:
        return "structure"
    if name in RECEPTACLES:
        return "receptacle"
    if name in FIXTURES:
        return "fixture"
    return "object"


INFO: dict[str, CategoryInfo] = {
    name: CategoryInfo(
        name=name,
        kind=_kind(name),
        pickupable=name in OBJECTS,
        receptacle=name in RECEPTACLES or name in MOVABLE_RECEPTACLES,
        openable=name in OPENABLE,
        toggleable=name in TOGGLEABLE,
        sliceable=name in SLICEABLE,
    )
    for name in CATEGORIES
}


def is_interactable(name: str) -> bool:
    """Whether an instance of ``name`` can be the target of an interaction."""
    return _kind(name) != "structure"


assert len(set(CATEGORIES)) == len(CATEGORIES), "duplicate category"
assert set(OBJECT_RECEPTACLES) == set(OBJECTS), "every object needs its receptacles"


def _steps(*steps: tuple[str, str | None, str | None]) -> tuple[Subgoal, ...]:
    return tuple(Subgoal(action, target, receptacle) for action, target, receptacle in steps)


#: ALFRED's state changes as primitive subgoals (heated = toggled on in a closed microwave,
#: cooled = closed in a fridge, cleaned = a running faucet over it in a sink), and slicing
#: with a knife fetched first and put down beside the sliced object.
EXPANSIONS: dict[str, tuple[Subgoal, ...]] = {
    "heat": _steps(
        ("navigate", "Microwave", None), ("open", "Microwave", None), ("put", OBJECT, "Microwave"),
        ("close", "Microwave", None), ("toggle_on", "Microwave", None), ("toggle_off", "Microwave", None),
        ("open", "Microwave", None), ("pickup", OBJECT, None), ("close", "Microwave", None),
    ),
    "cool": _steps(
        ("navigate", "Fridge", None), ("open", "Fridge", None), ("put", OBJECT, "Fridge"),
        ("close", "Fridge", None), ("open", "Fridge", None), ("pickup", OBJECT, None), ("close", "Fridge", None),
    ),
    "clean": _steps(
        ("navigate", "Sink", None), ("put", OBJECT, "Sink"), ("toggle_on", "Faucet", None),
        ("toggle_off", "Faucet", None), ("pickup", OBJECT, None),
    ),
    "slice": _steps(
        ("navigate", "Knife", None), ("pickup", "Knife", None), ("navigate", OBJECT, None),
        ("slice", OBJECT, None), ("put", "Knife", None), ("pickup", OBJECT, None),
    ),
}

#: This benchmark's household facts, as :meth:`SapienEnvironment.vocabulary` returns them.
VOCABULARY = Vocabulary(
    categories=CATEGORIES,
    structural=frozenset(STRUCTURE),
    traversable=TRAVERSABLE,
    pickupable=frozenset(OBJECTS),
    receptacles=frozenset(RECEPTACLES) | MOVABLE_RECEPTACLES,
    movable_receptacles=MOVABLE_RECEPTACLES,
    openable=OPENABLE,
    toggleable=TOGGLEABLE,
    sliceable=SLICEABLE,
    slicers=SLICERS,
    lamps=LAMPS,
    large=frozenset(STRUCTURE + RECEPTACLES + FIXTURES) - {"Faucet", "DeskLamp"},
    usual_places=OBJECT_RECEPTACLES,
    expansions=EXPANSIONS,
    phrases={**PARAPHRASES, **PHRASES},
    plurals=IRREGULAR_PLURALS,
    held_out=RESERVED_PHRASES,  # the unseen splits' synonyms: stages that are not privileged never see them
)
