"""Category groups the perception stages need: structure, traversable surfaces, coarse receptacles.

Kept free of heavy imports so stage params can use them as defaults at registration time.
"""

from __future__ import annotations

#: Surfaces the agent can walk on (the paper's prompts {ground, carpet}).
TRAVERSABLE: tuple[str, ...] = ("Floor", "Carpet")

#: Structural categories; the mapper gives them no channel of their own (walls are obstacles).
STRUCTURAL: tuple[str, ...] = ("Floor", "Carpet", "Wall", "Door")

#: Large receptacles and furniture of ALFRED: "coarse" for the renderer's aggregate, so a small
#: object lying on one of them wins the cell.
COARSE: tuple[str, ...] = (
    "ArmChair", "Bathtub", "BathtubBasin", "Bed", "Cabinet", "CoffeeTable", "CounterTop",
    "Desk", "DiningTable", "Drawer", "Dresser", "Fridge", "GarbageCan", "HandTowelHolder",
    "LaundryHamper", "Microwave", "Ottoman", "Safe", "Shelf", "SideTable", "Sink", "SinkBasin",
    "Sofa", "StoveBurner", "Stove", "TVStand", "Toilet", "ToiletPaperHanger", "TowelHolder",
    "Television", "Toaster", "CoffeeMachine", "FloorLamp", "Floor", "Carpet", "Wall", "Door",
    "Window",
)
