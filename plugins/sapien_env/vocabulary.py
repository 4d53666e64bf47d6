"""The benchmark's category vocabulary and object affordances (ALFRED names).

Importable without SAPIEN: segmenters, mappers and instruction parsers read it cheaply.
``CATEGORIES`` is the fixed order :meth:`Environment.categories` returns.
"""

from __future__ import annotations

from dataclasses import dataclass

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
