"""The words people use for each category: synonyms, and plurals the English rules miss.

Importable without SAPIEN and free of other modules of this package: the vocabulary record
and the instruction templates both read it. ``RESERVED_PHRASES`` are the synonyms only the
unseen splits use in their instructions. They are the environment's secret: the vocabulary
lists them as ``held_out``, so only privileged stages read them, and no module outside this one
and :mod:`.instructions` names them (``tests/plugins/test_reserved_phrasings.py``).
"""

from __future__ import annotations

from step_framework.vocabulary import english_plural

SYNONYMS: dict[str, tuple[str, ...]] = {
    "Floor": ("floor",),
    "Carpet": ("carpet", "rug"),
    "Wall": ("wall",),
    "CounterTop": ("counter", "countertop", "kitchen counter"),
    "Fridge": ("fridge", "refrigerator"),
    "Cabinet": ("cabinet", "cupboard"),
    "Drawer": ("drawer",),
    "Microwave": ("microwave", "microwave oven"),
    "Sink": ("sink", "sink basin", "basin"),
    "StoveBurner": ("stove burner", "stove", "burner"),
    "Toaster": ("toaster",),
    "CoffeeMachine": ("coffee machine", "coffee maker"),
    "DiningTable": ("dining table", "table", "kitchen table"),
    "CoffeeTable": ("coffee table",),
    "SideTable": ("side table", "nightstand", "end table"),
    "Desk": ("desk", "writing desk"),
    "Shelf": ("shelf", "bookshelf", "shelves"),
    "TVStand": ("tv stand", "television stand"),
    "Sofa": ("sofa", "couch"),
    "ArmChair": ("armchair", "arm chair", "chair"),
    "Bed": ("bed",),
    "Dresser": ("dresser", "chest of drawers"),
    "Toilet": ("toilet",),
    "Bathtub": ("bathtub", "tub", "bath"),
    "GarbageCan": ("garbage can", "trash can", "bin", "wastebasket"),
    "Faucet": ("faucet", "tap", "water"),
    "FloorLamp": ("floor lamp", "standing lamp", "lamp"),
    "DeskLamp": ("desk lamp", "table lamp", "reading lamp"),
    "Television": ("television", "tv"),
    "Apple": ("apple", "red apple"),
    "Tomato": ("tomato",),
    "Potato": ("potato",),
    "Bread": ("bread", "loaf of bread", "loaf"),
    "Egg": ("egg",),
    "Lettuce": ("lettuce", "head of lettuce"),
    "Mug": ("mug", "coffee mug"),
    "Cup": ("cup", "glass"),
    "Bowl": ("bowl",),
    "Plate": ("plate", "dish"),
    "Pan": ("pan", "frying pan", "skillet"),
    "Pot": ("pot", "cooking pot"),
    "Kettle": ("kettle", "tea kettle"),
    "Knife": ("knife", "kitchen knife", "large knife"),
    "ButterKnife": ("butter knife", "table knife"),
    "Spoon": ("spoon",),
    "Fork": ("fork",),
    "Spatula": ("spatula",),
    "Ladle": ("ladle",),
    "SaltShaker": ("salt shaker", "salt cellar"),
    "PepperShaker": ("pepper shaker", "pepper mill"),
    "DishSponge": ("sponge", "dish sponge"),
    "SoapBottle": ("soap bottle", "bottle of soap"),
    "WineBottle": ("wine bottle", "bottle of wine"),
    "Book": ("book", "novel"),
    "CellPhone": ("cell phone", "phone", "smartphone"),
    "RemoteControl": ("remote control", "remote", "tv remote"),
    "KeyChain": ("keychain", "key ring", "set of keys"),
    "CreditCard": ("credit card", "card"),
    "Pen": ("pen",),
    "Pencil": ("pencil",),
    "Newspaper": ("newspaper", "paper"),
    "AlarmClock": ("alarm clock", "clock"),
    "Pillow": ("pillow", "cushion"),
    "Vase": ("vase",),
    "Statue": ("statue", "figurine", "sculpture"),
    "Candle": ("candle",),
    "Watch": ("watch", "wristwatch"),
    "Laptop": ("laptop", "notebook computer"),
    "Box": ("box", "cardboard box"),
    "SoapBar": ("soap bar", "bar of soap", "soap"),
    "Towel": ("towel", "bath towel"),
    "Cloth": ("cloth", "rag"),
    "ToiletPaper": ("toilet paper", "roll of toilet paper"),
    "SprayBottle": ("spray bottle", "spray"),
    "TissueBox": ("tissue box", "box of tissues"),
}

#: Phrase (lower case) -> category.
PHRASES: dict[str, str] = {phrase: cat for cat, phrases in SYNONYMS.items() for phrase in phrases}

#: Words people use that the instruction templates never write (a parser should know them).
PARAPHRASES: dict[str, str] = {
    "icebox": "Fridge",
    "ice box": "Fridge",
    "kitchen sink": "Sink",
    "bathroom sink": "Sink",
    "coffeemaker": "CoffeeMachine",
    "cellphone": "CellPhone",
    "mobile phone": "CellPhone",
    "telephone": "CellPhone",
    "keys": "KeyChain",
    "key chain": "KeyChain",
    "trash": "GarbageCan",
    "garbage": "GarbageCan",
    "recycling bin": "GarbageCan",
    "night stand": "SideTable",
    "bedside table": "SideTable",
    "counter top": "CounterTop",
    "kitchen island": "CounterTop",
    "bookcase": "Shelf",
    "book shelf": "Shelf",
    "settee": "Sofa",
    "tv set": "Television",
    "computer": "Laptop",
    "spuds": "Potato",
    "spud": "Potato",
    "frypan": "Pan",
    "saucepan": "Pot",
}


def _within(phrase: str, other: str) -> bool:
    """Whether ``phrase`` occurs in ``other`` as whole words ("basin" in "sink basin")."""
    return f" {phrase} " in f" {other} " and phrase != other


def _reserved() -> frozenset[str]:
    """The last phrase of every category that has two or more (never the canonical first one),
    unless its words occur inside a phrase the seen splits keep: then they would reach train."""
    reserved = {options[-1] for options in SYNONYMS.values() if len(options) >= 2}
    while True:
        kept = set(PHRASES) - reserved
        leaking = {p for p in reserved if any(_within(p, k) for k in kept)}
        if not leaking:
            return frozenset(reserved)
        reserved -= leaking


#: Synonyms kept for the unseen splits (see :func:`_reserved`). Instructions of train,
#: valid_seen and test_seen never use them, not even as part of a longer phrase.
RESERVED_PHRASES: frozenset[str] = _reserved()


def synonyms(category: str, allow_reserved: bool = True) -> tuple[str, ...]:
    """The phrases for ``category``, without the reserved one unless ``allow_reserved``."""
    options = SYNONYMS[category]
    return options if allow_reserved else tuple(p for p in options if p not in RESERVED_PHRASES)


#: Plural forms the English rules in :func:`plural` miss.
IRREGULAR_PLURALS: dict[str, str] = {
    "knife": "knives", "kitchen knife": "kitchen knives", "large knife": "large knives",
    "butter knife": "butter knives", "table knife": "table knives", "loaf": "loaves",
    "loaf of bread": "loaves of bread", "shelf": "shelves", "head of lettuce": "heads of lettuce",
    "bread": "loaves of bread", "lettuce": "heads of lettuce",
    "set of keys": "sets of keys", "box of tissues": "boxes of tissues",
    "bar of soap": "bars of soap", "bottle of soap": "bottles of soap", "bottle of wine": "bottles of wine",
    "roll of toilet paper": "rolls of toilet paper", "toilet paper": "rolls of toilet paper", "glass": "glasses",
}


def plural(words: str) -> str:
    """The plural of a phrase (irregular forms first, then English endings)."""
    return english_plural(words, IRREGULAR_PLURALS)


assert len(PHRASES) == sum(len(v) for v in SYNONYMS.values()), "phrases must be unique"
