"""Procedural shapes: every category as a few coloured primitives in its own local frame.

Pure Python (no SAPIEN). A model's local frame has z up with the base at z = 0, x along its
width and its front facing local -y. Parts carry the name of the link they move with:
``body`` (static), ``door`` / ``drawer`` (an articulation's moving link), ``on`` (shown only
while toggled on), ``whole`` / ``sliced`` (shown before / after slicing).
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass, field

Color = tuple[float, float, float]


@dataclass(frozen=True)
class Part:
    """One primitive. ``size`` is the full box extent (x, y, z), (radius, length) for a cylinder
    or capsule along ``axis``, or (radius,) for a sphere; ``pos`` its centre; ``rpy`` extra
    rotation in degrees."""

    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    color: Color
    axis: str = "z"
    link: str = "body"
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roughness: float = 0.7
    metallic: float = 0.0
    emission: float = 0.0


@dataclass(frozen=True)
class Slot:
    """A spot that holds one object: local position of the object's base, and its link."""

    pos: tuple[float, float, float]
    link: str = "body"
    max_height: float = 1.0  # tallest object that fits
    max_width: float = 0.6  # widest object footprint that fits

    def fits(self, extent: tuple[float, float, float]) -> bool:
        """Whether an object of ``extent`` (width, depth, height) fits in this slot."""
        return extent[2] <= self.max_height and max(extent[0], extent[1]) <= self.max_width


@dataclass(frozen=True)
class Joint:
    """The moving link of an openable: ``revolute`` about a vertical hinge at ``origin`` or
    ``prismatic`` along local -y; ``open_q`` is the joint value when fully open."""

    kind: str
    origin: tuple[float, float, float]
    open_q: float
    link: str


@dataclass
class Model:
    """A category's shape: parts, bounding extent (x, y, z), slots, optional joint."""

    parts: list[Part]
    extent: tuple[float, float, float]
    slots: list[Slot] = field(default_factory=list)
    joint: Joint | None = None


# --------------------------------------------------------------------------- helpers


def jitter(rng: random.Random, color: Color, amount: float = 0.08) -> Color:
    return tuple(min(1.0, max(0.0, c + rng.uniform(-amount, amount))) for c in color)  # type: ignore[return-value]


def box(x: float, y: float, z: float, sx: float, sy: float, sz: float, color: Color, **kw) -> Part:
    """A box by centre (x, y) and base z (the box spans z .. z + sz)."""
    return Part("box", (sx, sy, sz), (x, y, z + sz / 2), color, **kw)


def cyl(x: float, y: float, z: float, r: float, h: float, color: Color, axis: str = "z", **kw) -> Part:
    """A cylinder; for axis z ``z`` is its base, otherwise its centre height."""
    cz = z + h / 2 if axis == "z" else z
    return Part("cylinder", (r, h), (x, y, cz), color, axis=axis, **kw)


def sph(x: float, y: float, z: float, r: float, color: Color, **kw) -> Part:
    return Part("sphere", (r,), (x, y, z), color, **kw)


def cap(x: float, y: float, z: float, r: float, length: float, color: Color, axis: str = "x", **kw) -> Part:
    return Part("capsule", (r, length), (x, y, z), color, axis=axis, **kw)


def grid_slots(w: float, d: float, z: float, spacing: float = 0.28, margin: float = 0.12,
               cx: float = 0.0, cy: float = 0.0, link: str = "body") -> list[Slot]:
    """Slots on a w × d surface at height z, centred on (cx, cy)."""
    nx = max(1, int((w - 2 * margin) / spacing) + 1)
    ny = max(1, int((d - 2 * margin) / spacing) + 1)
    xs = [cx + (i - (nx - 1) / 2) * spacing for i in range(nx)] if nx > 1 else [cx]
    ys = [cy + (j - (ny - 1) / 2) * spacing for j in range(ny)] if ny > 1 else [cy]
    return [Slot((round(x, 4), round(y, 4), round(z, 4)), link) for y in ys for x in xs]


WHITE = (0.92, 0.92, 0.9)
METAL = (0.75, 0.76, 0.78)
DARK = (0.12, 0.12, 0.13)
WOODS = ((0.55, 0.36, 0.2), (0.4, 0.26, 0.15), (0.72, 0.55, 0.36), (0.3, 0.2, 0.12))
FABRICS = ((0.35, 0.4, 0.55), (0.55, 0.3, 0.3), (0.4, 0.5, 0.35), (0.6, 0.58, 0.52), (0.3, 0.3, 0.32))

# --------------------------------------------------------------------------- objects


def _apple(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.75, 0.08, 0.08), (0.5, 0.75, 0.15)]), 0.06)
    r = rng.uniform(0.036, 0.044)
    parts = [sph(0, 0, r, r, c, link="whole"), cyl(0, 0, 2 * r - 0.004, 0.004, 0.02, (0.35, 0.22, 0.1), link="whole")]
    flesh = (0.95, 0.9, 0.7)
    parts += [box(dx, 0, 0, 0.025, 0.06, 0.05, flesh, link="sliced") for dx in (-0.03, 0.0, 0.03)]
    return Model(parts, (2 * r, 2 * r, 2 * r + 0.015))


def _round_veg(color: Color, r0: float, flesh: Color, top: Color) -> Callable[[random.Random], Model]:
    def make(rng: random.Random) -> Model:
        r = r0 * rng.uniform(0.9, 1.1)
        c = jitter(rng, color, 0.05)
        parts = [sph(0, 0, r, r, c, link="whole"), cyl(0, 0, 2 * r - 0.006, r * 0.35, 0.008, top, link="whole")]
        parts += [cyl(dx, 0, 0, r * 0.9, 0.015, flesh, link="sliced") for dx in (-0.025, 0.025)]
        return Model(parts, (2 * r, 2 * r, 2 * r))

    return make


def _potato(rng: random.Random) -> Model:
    c = jitter(rng, (0.6, 0.45, 0.28), 0.05)
    parts = [cap(0, 0, 0.032, 0.032, 0.05, c, link="whole")]
    parts += [cyl(dx, 0, 0, 0.03, 0.012, (0.93, 0.88, 0.65), link="sliced") for dx in (-0.04, 0.0, 0.04)]
    return Model(parts, (0.12, 0.065, 0.065))


def _bread(rng: random.Random) -> Model:
    c = jitter(rng, (0.72, 0.5, 0.25), 0.05)
    parts = [box(0, 0, 0, 0.24, 0.11, 0.08, c, link="whole"), cap(0, 0, 0.08, 0.05, 0.14, jitter(rng, c, 0.03), link="whole")]
    parts += [box(dx, 0, 0, 0.02, 0.11, 0.1, (0.95, 0.88, 0.7), link="sliced") for dx in (-0.09, -0.06, -0.03, 0, 0.03, 0.06, 0.09)]
    return Model(parts, (0.24, 0.11, 0.13))


def _egg(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.95, 0.93, 0.88), (0.85, 0.7, 0.5)]), 0.03)
    return Model([sph(0, 0, 0.025, 0.025, c), sph(0, 0, 0.042, 0.019, c)], (0.05, 0.05, 0.062))


def _lettuce(rng: random.Random) -> Model:
    c = jitter(rng, (0.45, 0.75, 0.3), 0.06)
    parts = [sph(0, 0, 0.07, 0.07, c, link="whole")]
    parts += [sph(dx, dy, 0.08, 0.045, jitter(rng, c, 0.06), link="whole") for dx, dy in ((0.04, 0), (-0.04, 0), (0, 0.04), (0, -0.04))]
    parts += [box(dx, 0, 0, 0.03, 0.12, 0.1, (0.6, 0.85, 0.45), link="sliced") for dx in (-0.04, 0, 0.04)]
    return Model(parts, (0.17, 0.17, 0.14))


def _container(r: float, h: float, inner: float) -> Callable[[random.Random], Model]:
    """A cylindrical open container (mug, cup, bowl, pot) with an inner slot."""

    def make(rng: random.Random) -> Model:
        c = jitter(rng, rng.choice([WHITE, (0.3, 0.45, 0.7), (0.7, 0.3, 0.25), (0.85, 0.75, 0.4), (0.4, 0.6, 0.45)]))
        parts = [cyl(0, 0, 0, r, h, c), cyl(0, 0, h - 0.002, r * inner, 0.004, jitter(rng, c, 0.15))]
        # contents rest near the rim (the body is a solid cylinder), so they show above it
        return Model(parts, (2 * r, 2 * r, h), [Slot((0.0, 0.0, round(max(0.01, h - 0.03), 4)), max_width=2.2 * r)])

    return make


def _mug(rng: random.Random) -> Model:
    m = _container(0.04, 0.095, 0.8)(rng)
    m.parts.append(box(0.05, 0, 0.02, 0.02, 0.012, 0.055, m.parts[0].color))
    return Model(m.parts, (0.11, 0.08, 0.095), m.slots)


def _plate(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([WHITE, (0.8, 0.85, 0.9), (0.9, 0.8, 0.6)]), 0.04)
    return Model([cyl(0, 0, 0, 0.11, 0.015, c), cyl(0, 0, 0.015, 0.075, 0.003, jitter(rng, c, 0.05))],
                 (0.22, 0.22, 0.02), [Slot((0.0, 0.0, 0.017), max_width=0.26)])


def _pan(rng: random.Random) -> Model:
    c = jitter(rng, DARK, 0.05)
    parts = [cyl(0, 0, 0, 0.12, 0.04, c, metallic=0.5), cyl(0, 0, 0.039, 0.11, 0.003, (0.2, 0.2, 0.22)),
             box(0.19, 0, 0.025, 0.16, 0.03, 0.02, (0.15, 0.1, 0.08))]
    return Model(parts, (0.5, 0.24, 0.045), [Slot((0.0, 0.0, 0.01), max_width=0.26)])


def _pot(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([METAL, (0.6, 0.2, 0.15), DARK]), 0.05)
    parts = [cyl(0, 0, 0, 0.11, 0.13, c, metallic=0.6), cyl(0, 0, 0.128, 0.1, 0.003, DARK),
             box(0.125, 0, 0.1, 0.04, 0.03, 0.015, DARK), box(-0.125, 0, 0.1, 0.04, 0.03, 0.015, DARK)]
    return Model(parts, (0.29, 0.22, 0.13), [Slot((0.0, 0.0, 0.1), max_width=0.24)])


def _kettle(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([METAL, (0.8, 0.2, 0.2), WHITE]), 0.05)
    parts = [cyl(0, 0, 0, 0.08, 0.14, c, metallic=0.5), cap(0.1, 0, 0.08, 0.012, 0.06, c),
             box(-0.06, 0, 0.14, 0.1, 0.02, 0.03, DARK), sph(0, 0, 0.145, 0.02, DARK)]
    return Model(parts, (0.26, 0.16, 0.17))


def _utensil(head: str, length: float, color: Color) -> Callable[[random.Random], Model]:
    def make(rng: random.Random) -> Model:
        handle = jitter(rng, rng.choice([color, DARK, (0.5, 0.35, 0.2)]), 0.04)
        parts = [box(-length * 0.3, 0, 0, length * 0.45, 0.02, 0.012, handle)]
        tip = length * 0.25
        if head == "blade":
            parts.append(box(tip, 0, 0, length * 0.55, 0.03, 0.004, METAL, metallic=0.8))
        elif head == "spoon":
            parts.append(box(tip, 0, 0, length * 0.4, 0.008, 0.006, METAL, metallic=0.8))
            parts.append(sph(length * 0.48, 0, 0.012, 0.02, METAL, metallic=0.8))
        elif head == "fork":
            parts.append(box(tip, 0, 0, length * 0.35, 0.01, 0.006, METAL, metallic=0.8))
            parts += [box(length * 0.47, dy, 0, 0.05, 0.005, 0.005, METAL, metallic=0.8) for dy in (-0.01, 0, 0.01)]
        elif head == "spatula":
            parts.append(box(tip, 0, 0, length * 0.2, 0.01, 0.008, DARK))
            parts.append(box(length * 0.42, 0, 0, 0.1, 0.08, 0.006, DARK))
        else:  # ladle
            parts.append(box(tip, 0, 0, length * 0.4, 0.012, 0.008, METAL, metallic=0.8))
            parts.append(cyl(length * 0.5, 0, 0, 0.04, 0.04, METAL, metallic=0.8))
        return Model(parts, (length * 1.1, 0.09, 0.045))

    return make


def _shaker(cap_color: Color, body: Color) -> Callable[[random.Random], Model]:
    def make(rng: random.Random) -> Model:
        return Model([cyl(0, 0, 0, 0.022, 0.07, jitter(rng, body, 0.04)), cyl(0, 0, 0.07, 0.02, 0.018, cap_color, metallic=0.8)],
                     (0.045, 0.045, 0.09))

    return make


def _bottle(r: float, h: float, neck: float, colors: tuple[Color, ...]) -> Callable[[random.Random], Model]:
    def make(rng: random.Random) -> Model:
        c = jitter(rng, rng.choice(colors), 0.05)
        return Model([cyl(0, 0, 0, r, h, c, roughness=0.2), cyl(0, 0, h, r * 0.35, neck, c, roughness=0.2),
                      cyl(0, 0, h + neck, r * 0.4, 0.015, DARK)], (2 * r, 2 * r, h + neck + 0.015))

    return make


def _slab(sx: float, sy: float, sz: float, colors: tuple[Color, ...], top: Color | None = None,
          inset: float = 0.0) -> Callable[[random.Random], Model]:
    """A flat box object (book, phone, card, towel...), optionally with a different top face."""

    def make(rng: random.Random) -> Model:
        c = jitter(rng, rng.choice(colors), 0.06)
        parts = [box(0, 0, 0, sx, sy, sz, c)]
        if top is not None:
            parts.append(box(0, 0, sz, sx - 2 * inset, sy - 2 * inset, 0.002, top, roughness=0.2))
        return Model(parts, (sx, sy, sz + (0.002 if top else 0)))

    return make


def _book(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.6, 0.1, 0.1), (0.1, 0.3, 0.6), (0.15, 0.45, 0.2), (0.8, 0.6, 0.1), (0.3, 0.2, 0.4)]))
    t = rng.uniform(0.03, 0.05)
    return Model([box(0, 0, 0, 0.2, 0.15, t, c), box(0.005, 0, 0.003, 0.195, 0.14, t - 0.006, (0.95, 0.93, 0.85))],
                 (0.2, 0.15, t))


def _keychain(rng: random.Random) -> Model:
    ring = cyl(0, 0, 0, 0.02, 0.005, METAL, metallic=0.9)
    keys = [box(0.04, dy, 0, 0.05, 0.015, 0.004, jitter(rng, (0.8, 0.7, 0.3), 0.1), metallic=0.8) for dy in (-0.012, 0.012)]
    return Model([ring, *keys], (0.11, 0.05, 0.006))


def _stick(r: float, length: float, colors: tuple[Color, ...], tip: Color) -> Callable[[random.Random], Model]:
    def make(rng: random.Random) -> Model:
        c = jitter(rng, rng.choice(colors), 0.05)
        return Model([cyl(0, 0, r, r, length, c, axis="x"), cyl(length / 2 + 0.008, 0, r, r * 0.6, 0.016, tip, axis="x")],
                     (length + 0.016, 2 * r, 2 * r))

    return make


def _alarm_clock(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.7, 0.2, 0.2), DARK, (0.2, 0.4, 0.7)]))
    return Model([box(0, 0, 0, 0.12, 0.07, 0.1, c), cyl(0, -0.036, 0.05, 0.04, 0.004, WHITE, axis="y"),
                  sph(-0.035, 0, 0.105, 0.015, METAL), sph(0.035, 0, 0.105, 0.015, METAL)], (0.12, 0.075, 0.12))


def _pillow(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice(FABRICS + (WHITE,)), 0.06)
    return Model([box(0, 0, 0, 0.34, 0.24, 0.08, c), cap(0, 0.1, 0.045, 0.04, 0.26, c), cap(0, -0.1, 0.045, 0.04, 0.26, c)],
                 (0.36, 0.28, 0.09))


def _vase(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.2, 0.4, 0.7), (0.8, 0.8, 0.75), (0.6, 0.25, 0.2), (0.2, 0.55, 0.5)]))
    h = rng.uniform(0.16, 0.24)
    return Model([cyl(0, 0, 0, 0.06, h * 0.7, c, roughness=0.3), sph(0, 0, h * 0.7, 0.06, c, roughness=0.3),
                  cyl(0, 0, h * 0.75, 0.03, h * 0.25, c, roughness=0.3)], (0.12, 0.12, h))


def _statue(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.8, 0.75, 0.65), (0.55, 0.45, 0.25), (0.3, 0.3, 0.32)]), 0.05)
    return Model([box(0, 0, 0, 0.08, 0.08, 0.03, DARK), cap(0, 0, 0.1, 0.03, 0.08, c, axis="z", metallic=0.4),
                  sph(0, 0, 0.19, 0.03, c, metallic=0.4)], (0.08, 0.08, 0.22))


def _candle(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.95, 0.92, 0.8), (0.8, 0.2, 0.2), (0.6, 0.7, 0.9)]), 0.04)
    h = rng.uniform(0.08, 0.14)
    return Model([cyl(0, 0, 0, 0.03, h, c), cyl(0, 0, h, 0.003, 0.015, DARK)], (0.06, 0.06, h + 0.015))


def _watch(rng: random.Random) -> Model:
    strap = jitter(rng, rng.choice([DARK, (0.45, 0.3, 0.15), METAL]))
    return Model([box(0, 0, 0, 0.025, 0.2, 0.005, strap), cyl(0, 0, 0.005, 0.02, 0.01, METAL, metallic=0.9),
                  cyl(0, 0, 0.015, 0.016, 0.002, WHITE)], (0.04, 0.2, 0.017))


def _laptop(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([METAL, DARK, (0.35, 0.35, 0.38)]), 0.04)
    return Model([box(0, 0, 0, 0.33, 0.23, 0.02, c, metallic=0.4), box(0, -0.01, 0.02, 0.28, 0.12, 0.002, DARK),
                  Part("box", (0.33, 0.012, 0.22), (0, 0.12, 0.125), c, rpy=(-12.0, 0.0, 0.0), metallic=0.4),
                  Part("box", (0.3, 0.002, 0.19), (0, 0.112, 0.125), (0.1, 0.15, 0.25), rpy=(-12.0, 0.0, 0.0), roughness=0.1)],
                 (0.33, 0.26, 0.24))


def _box(rng: random.Random) -> Model:
    c = jitter(rng, (0.7, 0.55, 0.35), 0.06)
    w, d, h, t = 0.3, 0.24, 0.18, 0.01
    parts = [box(0, 0, 0, w, d, t, c), box(0, d / 2 - t / 2, 0, w, t, h, c), box(0, -d / 2 + t / 2, 0, w, t, h, c),
             box(w / 2 - t / 2, 0, 0, t, d, h, c), box(-w / 2 + t / 2, 0, 0, t, d, h, c),
             box(0, -d / 2, h * 0.45, w * 1.001, 0.002, 0.04, (0.85, 0.8, 0.6))]
    return Model(parts, (w, d, h), [Slot((0.0, 0.0, t), max_width=0.3)])


def _soap_bar(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.95, 0.85, 0.9), (0.7, 0.9, 0.8), (0.95, 0.95, 0.8)]), 0.04)
    return Model([box(0, 0, 0, 0.08, 0.05, 0.025, c, roughness=0.3), cap(0, 0, 0.02, 0.012, 0.05, c)], (0.08, 0.05, 0.032))


def _toilet_paper(rng: random.Random) -> Model:
    return Model([cyl(0, 0, 0, 0.05, 0.1, jitter(rng, WHITE, 0.03)), cyl(0, 0, 0.1, 0.02, 0.002, (0.6, 0.5, 0.4))],
                 (0.1, 0.1, 0.102))


def _spray_bottle(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.2, 0.5, 0.9), (0.9, 0.9, 0.3), (0.3, 0.8, 0.4)]))
    return Model([cyl(0, 0, 0, 0.035, 0.17, c, roughness=0.3), box(0, 0, 0.17, 0.03, 0.05, 0.05, WHITE),
                  box(0, -0.035, 0.2, 0.015, 0.03, 0.015, WHITE)], (0.07, 0.1, 0.22))


def _tissue_box(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([(0.5, 0.7, 0.9), (0.9, 0.7, 0.8), (0.85, 0.85, 0.75)]))
    return Model([box(0, 0, 0, 0.22, 0.12, 0.1, c), sph(0, 0, 0.1, 0.03, WHITE)], (0.22, 0.12, 0.13))


OBJECT_SHAPES: dict[str, Callable[[random.Random], Model]] = {
    "Apple": _apple,
    "Tomato": _round_veg((0.85, 0.15, 0.1), 0.037, (0.95, 0.4, 0.3), (0.2, 0.5, 0.15)),
    "Potato": _potato,
    "Bread": _bread,
    "Egg": _egg,
    "Lettuce": _lettuce,
    "Mug": _mug,
    "Cup": _container(0.035, 0.1, 0.85),
    "Bowl": _container(0.08, 0.055, 0.85),
    "Plate": _plate,
    "Pan": _pan,
    "Pot": _pot,
    "Kettle": _kettle,
    "Knife": _utensil("blade", 0.3, DARK),
    "ButterKnife": _utensil("blade", 0.2, METAL),
    "Spoon": _utensil("spoon", 0.17, METAL),
    "Fork": _utensil("fork", 0.18, METAL),
    "Spatula": _utensil("spatula", 0.3, DARK),
    "Ladle": _utensil("ladle", 0.3, METAL),
    "SaltShaker": _shaker(METAL, WHITE),
    "PepperShaker": _shaker(METAL, DARK),
    "DishSponge": _slab(0.09, 0.06, 0.03, ((0.95, 0.85, 0.2), (0.3, 0.6, 0.9)), top=(0.2, 0.55, 0.25)),
    "SoapBottle": _bottle(0.032, 0.13, 0.04, ((0.9, 0.5, 0.7), (0.4, 0.7, 0.9), (0.9, 0.9, 0.5))),
    "WineBottle": _bottle(0.036, 0.2, 0.09, ((0.1, 0.3, 0.12), (0.25, 0.05, 0.1), (0.6, 0.5, 0.2))),
    "Book": _book,
    "CellPhone": _slab(0.075, 0.15, 0.01, (DARK, (0.85, 0.85, 0.9), (0.8, 0.6, 0.5)), top=(0.05, 0.08, 0.15), inset=0.005),
    "RemoteControl": _slab(0.05, 0.18, 0.02, (DARK, (0.35, 0.35, 0.38)), top=(0.6, 0.2, 0.2), inset=0.015),
    "KeyChain": _keychain,
    "CreditCard": _slab(0.085, 0.054, 0.004, ((0.1, 0.3, 0.7), (0.8, 0.65, 0.2), (0.2, 0.2, 0.22)), top=(0.9, 0.8, 0.3), inset=0.02),
    "Pen": _stick(0.006, 0.14, ((0.1, 0.2, 0.7), DARK, (0.8, 0.1, 0.1)), METAL),
    "Pencil": _stick(0.006, 0.17, ((0.95, 0.8, 0.1),), (0.9, 0.75, 0.6)),
    "Newspaper": _slab(0.3, 0.22, 0.015, ((0.85, 0.85, 0.82),), top=(0.3, 0.3, 0.3), inset=0.04),
    "AlarmClock": _alarm_clock,
    "Pillow": _pillow,
    "Vase": _vase,
    "Statue": _statue,
    "Candle": _candle,
    "Watch": _watch,
    "Laptop": _laptop,
    "Box": _box,
    "SoapBar": _soap_bar,
    "Towel": _slab(0.3, 0.2, 0.045, ((0.9, 0.9, 0.9), (0.5, 0.7, 0.9), (0.9, 0.6, 0.6), (0.6, 0.8, 0.6))),
    "Cloth": _slab(0.2, 0.2, 0.01, ((0.9, 0.4, 0.3), (0.3, 0.5, 0.8), (0.9, 0.85, 0.4))),
    "ToiletPaper": _toilet_paper,
    "SprayBottle": _spray_bottle,
    "TissueBox": _tissue_box,
}

# --------------------------------------------------------------------------- furniture


def fridge(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([WHITE, METAL, (0.25, 0.25, 0.27)]), 0.03)
    w, d, h, t = 0.72, 0.68, 1.8, 0.04
    inner = (0.85, 0.88, 0.9)
    parts = [box(0, d / 2 - t / 2, 0, w, t, h, c), box(-w / 2 + t / 2, 0, 0, t, d, h, c), box(w / 2 - t / 2, 0, 0, t, d, h, c),
             box(0, 0, h - t, w, d, t, c), box(0, 0, 0, w, d, 0.08, c)]
    slots = []
    for z in (0.62, 1.12):  # the bottom level cannot be seen from where one stands: no slots there
        parts.append(box(0, 0.02, z - 0.015, w - 2 * t, d - t - 0.04, 0.015, inner, roughness=0.2))
        slots += [Slot((-0.15, 0.0, z), max_height=0.42, max_width=0.32), Slot((0.15, 0.0, z), max_height=0.42, max_width=0.32)]
    parts += [box(0, -d / 2 - 0.02, 0, w, 0.04, h, c, link="door"), box(w / 2 - 0.06, -d / 2 - 0.06, 0.9, 0.03, 0.03, 0.4, METAL, link="door")]
    joint = Joint("revolute", (-w / 2, -d / 2 - 0.02, 0.0), -1.75, "door")
    return Model(parts, (w, d + 0.04, h), slots, joint)


def base_cabinet(rng: random.Random, color: Color, w: float = 0.6, d: float = 0.6, h: float = 0.86) -> Model:
    t = 0.02
    inner = (0.8, 0.78, 0.72)
    parts = [box(0, d / 2 - t / 2, 0, w, t, h, color), box(-w / 2 + t / 2, 0, 0, t, d, h, color), box(w / 2 - t / 2, 0, 0, t, d, h, color),
             box(0, 0, 0, w, d, 0.08, color), box(0, 0.01, 0.08, w - 2 * t, d - 0.04, 0.005, inner)]
    hinge_left = rng.random() < 0.5
    sx = 1 if hinge_left else -1
    parts += [box(0, -d / 2 + t / 2, 0.08, w, t, h - 0.08, color, link="door"),
              box(sx * (w / 2 - 0.06), -d / 2 - 0.01, h - 0.25, 0.02, 0.02, 0.12, METAL, link="door", metallic=0.8)]
    joint = Joint("revolute", (-sx * w / 2, -d / 2, 0.0), -sx * 1.6, "door")
    return Model(parts, (w, d, h), [Slot((-0.13, 0.03, 0.085), max_height=0.6, max_width=0.3), Slot((0.13, 0.03, 0.085), max_height=0.6, max_width=0.3)], joint)


def drawer_unit(rng: random.Random, color: Color, w: float = 0.6, d: float = 0.6, h: float = 0.86) -> Model:
    t = 0.02
    dz, dh = h - 0.24, 0.2
    parts = [box(0, d / 2 - t / 2, 0, w, t, h, color), box(-w / 2 + t / 2, 0, 0, t, d, h, color), box(w / 2 - t / 2, 0, 0, t, d, h, color),
             box(0, -d / 2 + t / 2, 0, w, t, dz - 0.01, color), box(0, 0, 0, w, d, 0.08, color)]
    tray = (0.78, 0.74, 0.66)
    parts += [box(0, -d / 2 + t / 2, dz, w - 0.01, t, dh, color, link="drawer"),
              box(0, 0, dz, w - 2 * t - 0.01, d - 0.06, 0.01, tray, link="drawer"),
              box(-w / 2 + 0.035, 0, dz, 0.01, d - 0.06, 0.12, tray, link="drawer"),
              box(w / 2 - 0.035, 0, dz, 0.01, d - 0.06, 0.12, tray, link="drawer"),
              box(0, d / 2 - 0.04, dz, w - 2 * t - 0.01, 0.01, 0.12, tray, link="drawer"),
              box(0, -d / 2 - 0.01, dz + dh / 2 - 0.01, 0.15, 0.02, 0.02, METAL, link="drawer", metallic=0.8)]
    joint = Joint("prismatic", (0.0, 0.0, 0.0), 0.4, "drawer")
    return Model(parts, (w, d, h), [Slot((-0.12, -0.05, dz + 0.01), "drawer", 0.1, 0.32), Slot((0.12, -0.05, dz + 0.01), "drawer", 0.1, 0.32)], joint)


def microwave(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([WHITE, DARK, METAL]), 0.03)
    w, d, h, t = 0.52, 0.38, 0.3, 0.02
    parts = [box(0, d / 2 - t / 2, 0, w, t, h, c), box(-w / 2 + t / 2, 0, 0, t, d, h, c), box(w / 2 - t / 2, 0, 0, t, d, h, c),
             box(0, 0, h - t, w, d, t, c), box(0, 0, 0, w, d, t, c), box(w / 2 - 0.06, -d / 2 + 0.01, t, 0.1, 0.02, h - 2 * t, c),
             box(w / 2 - 0.06, -d / 2 - 0.001, 0.2, 0.06, 0.004, 0.03, (0.1, 0.1, 0.1)),
             box(w / 2 - 0.06, -d / 2 - 0.004, 0.2, 0.06, 0.004, 0.03, (0.2, 1.0, 0.3), link="on", emission=2.0),
             box(-0.05, -d / 2 - 0.01, 0, w - 0.1, 0.02, h, (0.15, 0.15, 0.15), link="door", roughness=0.2),
             box(-0.05, -d / 2 - 0.021, 0.04, w - 0.2, 0.002, h - 0.08, (0.05, 0.05, 0.06), link="door", roughness=0.1)]
    joint = Joint("revolute", (-w / 2, -d / 2 - 0.01, 0.0), -1.6, "door")
    return Model(parts, (w, d + 0.02, h), [Slot((-0.05, 0.0, t), max_height=0.22, max_width=0.3)], joint)


def sink_basin(rng: random.Random, kitchen: bool = True) -> Model:
    c = METAL if kitchen else jitter(rng, WHITE, 0.03)
    w, d, h, t = 0.46, 0.36, 0.16, 0.015
    parts = [box(0, 0, 0, w, d, t, c, metallic=0.5 if kitchen else 0), box(0, d / 2 - t / 2, 0, w, t, h, c),
             box(0, -d / 2 + t / 2, 0, w, t, h, c), box(w / 2 - t / 2, 0, 0, t, d, h, c), box(-w / 2 + t / 2, 0, 0, t, d, h, c)]
    return Model(parts, (w, d, h), [Slot((-0.1, 0.0, t), max_width=0.3), Slot((0.1, 0.0, t), max_width=0.3)])


def faucet(rng: random.Random) -> Model:
    parts = [cyl(0, 0, 0, 0.02, 0.25, METAL, metallic=0.9), box(0, -0.08, 0.22, 0.025, 0.18, 0.025, METAL, metallic=0.9),
             cyl(0.05, 0.0, 0.0, 0.012, 0.06, METAL), cyl(0, -0.16, 0.055, 0.008, 0.165, (0.55, 0.75, 1.0), link="on", roughness=0.1)]
    return Model(parts, (0.12, 0.2, 0.25))


def burner(rng: random.Random) -> Model:
    return Model([cyl(0, 0, 0, 0.1, 0.012, (0.1, 0.1, 0.1), metallic=0.5), cyl(0, 0, 0.012, 0.07, 0.004, (0.25, 0.25, 0.25)),
                  cyl(0, 0, 0.012, 0.075, 0.005, (1.0, 0.25, 0.05), link="on", emission=2.0)],
                 (0.2, 0.2, 0.017), [Slot((0.0, 0.0, 0.017), max_width=0.5)])


def toaster(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([METAL, (0.8, 0.2, 0.2), WHITE]), 0.03)
    return Model([box(0, 0, 0, 0.28, 0.17, 0.19, c, metallic=0.5), box(0, -0.035, 0.19, 0.2, 0.03, 0.002, DARK),
                  box(0, 0.035, 0.19, 0.2, 0.03, 0.002, DARK), box(0.15, 0, 0.12, 0.02, 0.02, 0.02, DARK),
                  box(0.15, -0.03, 0.05, 0.02, 0.01, 0.01, (1.0, 0.5, 0.1), link="on", emission=2.0)],
                 (0.3, 0.17, 0.19), [Slot((0.0, 0.0, 0.192), max_width=0.25)])


def coffee_machine(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([DARK, METAL, (0.6, 0.1, 0.1)]), 0.03)
    return Model([box(0, 0.05, 0, 0.24, 0.2, 0.38, c), box(0, -0.07, 0, 0.24, 0.1, 0.03, c), box(0, -0.07, 0.27, 0.24, 0.1, 0.1, c),
                  box(0.07, -0.125, 0.3, 0.03, 0.004, 0.02, (0.2, 0.9, 1.0), link="on", emission=2.0)],
                 (0.24, 0.3, 0.38), [Slot((0.0, -0.07, 0.03), max_height=0.2, max_width=0.12)])


def _table(w: float, d: float, h: float, color: Color, top_t: float = 0.04, leg: float = 0.05) -> list[Part]:
    parts = [box(0, 0, h - top_t, w, d, top_t, color)]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(box(sx * (w / 2 - leg), sy * (d / 2 - leg), 0, leg, leg, h - top_t, color))
    return parts


def dining_table(rng: random.Random) -> Model:
    w, d, h = rng.choice([1.2, 1.4, 1.6]), rng.choice([0.8, 0.9]), 0.76
    c = jitter(rng, rng.choice(WOODS), 0.05)
    return Model(_table(w, d, h, c), (w, d, h), grid_slots(w, d, h))


def coffee_table(rng: random.Random) -> Model:
    w, d, h = rng.choice([0.9, 1.0, 1.1]), 0.55, 0.44
    c = jitter(rng, rng.choice(WOODS + ((0.2, 0.2, 0.22),)), 0.05)
    return Model(_table(w, d, h, c, top_t=0.05), (w, d, h), grid_slots(w, d, h))


def side_table(rng: random.Random) -> Model:
    w, d, h = 0.5, 0.45, rng.choice([0.55, 0.6, 0.65])
    c = jitter(rng, rng.choice(WOODS + (WHITE,)), 0.05)
    parts = _table(w, d, h, c) + [box(0, 0, 0.12, w - 0.06, d - 0.06, 0.02, c)]
    return Model(parts, (w, d, h), grid_slots(w, d, h, spacing=0.22, margin=0.13))


def desk(rng: random.Random) -> Model:
    w, d, h = rng.choice([1.1, 1.2, 1.4]), 0.6, 0.76
    c = jitter(rng, rng.choice(WOODS + (WHITE, (0.3, 0.3, 0.32))), 0.05)
    parts = [box(0, 0, h - 0.04, w, d, 0.04, c), box(-w / 2 + 0.02, 0, 0, 0.04, d, h - 0.04, c),
             box(w / 2 - 0.02, 0, 0, 0.04, d, h - 0.04, c), box(0, d / 2 - 0.02, 0.35, w - 0.08, 0.02, 0.35, c)]
    return Model(parts, (w, d, h), grid_slots(w, d, h))


def shelf(rng: random.Random) -> Model:
    w, d, h = rng.choice([0.8, 1.0, 1.2]), 0.38, 1.0
    c = jitter(rng, rng.choice(WOODS + (WHITE,)), 0.05)
    t = 0.025
    parts = [box(-w / 2 + t / 2, 0, 0, t, d, h, c), box(w / 2 - t / 2, 0, 0, t, d, h, c), box(0, d / 2 - t / 2, 0, w, t, h, c),
             box(0, 0, 0, w, d, 0.06, c), box(0, 0, 0.45 - t, w, d, t, c), box(0, 0, h - t, w, d, t, c)]
    slots = grid_slots(w - 0.05, d, 0.45, margin=0.14) + grid_slots(w, d, h, margin=0.14)
    return Model(parts, (w, d, h), slots)


def tv_stand(rng: random.Random) -> Model:
    w, d, h = rng.choice([1.2, 1.4]), 0.45, 0.5
    c = jitter(rng, rng.choice(WOODS + (DARK,)), 0.05)
    parts = [box(0, 0, 0, w, d, h, c), box(0, -d / 2, 0.06, w - 0.1, 0.005, h - 0.12, jitter(rng, c, 0.1))]
    slots = [Slot((x, -0.08, h)) for x in (-w / 2 + 0.15, w / 2 - 0.15)]
    return Model(parts, (w, d, h), slots)


def television(rng: random.Random) -> Model:
    w = rng.choice([0.8, 0.9, 1.0])
    parts = [box(0, 0.05, 0, 0.3, 0.15, 0.03, DARK), box(0, 0.05, 0.03, 0.05, 0.03, 0.08, DARK),
             box(0, 0.05, 0.1, w, 0.05, w * 0.58, DARK, roughness=0.2),
             box(0, 0.024, 0.12, w - 0.04, 0.002, w * 0.58 - 0.04, (0.35, 0.6, 0.95), link="on", emission=1.5)]
    return Model(parts, (w, 0.2, 0.1 + w * 0.58))


def sofa(rng: random.Random) -> Model:
    w, d = rng.choice([1.8, 2.0, 2.2]), 0.9
    c = jitter(rng, rng.choice(FABRICS), 0.05)
    parts = [box(0, 0, 0, w, d, 0.42, c), box(0, d / 2 - 0.1, 0.42, w, 0.2, 0.42, jitter(rng, c, 0.03)),
             box(-w / 2 + 0.1, 0, 0.42, 0.2, d, 0.2, c), box(w / 2 - 0.1, 0, 0.42, 0.2, d, 0.2, c)]
    slots = [Slot((x, -0.12, 0.42)) for x in (-w / 2 + 0.45, 0.0, w / 2 - 0.45)]
    return Model(parts, (w, d, 0.84), slots)


def armchair(rng: random.Random) -> Model:
    w, d = 0.85, 0.85
    c = jitter(rng, rng.choice(FABRICS), 0.05)
    parts = [box(0, 0, 0, w, d, 0.42, c), box(0, d / 2 - 0.1, 0.42, w, 0.2, 0.45, c),
             box(-w / 2 + 0.09, 0, 0.42, 0.18, d, 0.2, c), box(w / 2 - 0.09, 0, 0.42, 0.18, d, 0.2, c)]
    return Model(parts, (w, d, 0.87), [Slot((0.0, -0.12, 0.42))])


def bed(rng: random.Random) -> Model:
    w, d = rng.choice([1.4, 1.6]), 2.0
    frame = jitter(rng, rng.choice(WOODS), 0.05)
    sheet = jitter(rng, rng.choice(FABRICS + (WHITE,)), 0.05)
    parts = [box(0, 0, 0, w, d, 0.3, frame), box(0, -0.02, 0.3, w - 0.06, d - 0.08, 0.22, (0.93, 0.93, 0.9)),
             box(0, -0.25, 0.52, w - 0.04, d * 0.6, 0.03, sheet), box(0, d / 2 - 0.04, 0, w, 0.08, 1.0, frame)]
    slots = [Slot((x, y, 0.55)) for y in (-0.65, -0.2, 0.35) for x in (-w / 4, w / 4)]
    return Model(parts, (w, d, 1.0), slots)


def dresser(rng: random.Random) -> Model:
    w, d, h = rng.choice([1.0, 1.2]), 0.5, 0.85
    c = jitter(rng, rng.choice(WOODS + (WHITE,)), 0.05)
    parts = [box(0, 0, 0, w, d, h, c)]
    for k in range(3):
        z = 0.08 + k * 0.25
        parts += [box(0, -d / 2 - 0.005, z, w - 0.06, 0.01, 0.22, jitter(rng, c, 0.04)),
                  box(0, -d / 2 - 0.015, z + 0.1, 0.12, 0.01, 0.02, METAL, metallic=0.8)]
    return Model(parts, (w, d + 0.02, h), grid_slots(w, d, h))


def toilet(rng: random.Random) -> Model:
    c = jitter(rng, WHITE, 0.02)
    parts = [box(0, 0.05, 0, 0.26, 0.4, 0.38, c), cyl(0, -0.12, 0.3, 0.2, 0.1, c), cyl(0, -0.12, 0.4, 0.16, 0.005, (0.7, 0.8, 0.85)),
             box(0, 0.27, 0.38, 0.45, 0.2, 0.4, c)]
    return Model(parts, (0.45, 0.74, 0.78), [Slot((-0.1, 0.27, 0.78)), Slot((0.1, 0.27, 0.78))])


def bathtub(rng: random.Random) -> Model:
    w, d, h, t = 1.6, 0.75, 0.55, 0.08
    c = jitter(rng, WHITE, 0.02)
    parts = [box(0, 0, 0, w, d, 0.1, c), box(0, d / 2 - t / 2, 0, w, t, h, c), box(0, -d / 2 + t / 2, 0, w, t, h, c),
             box(w / 2 - t / 2, 0, 0, t, d, h, c), box(-w / 2 + t / 2, 0, 0, t, d, h, c),
             box(0, 0, 0.1, w - 2 * t, d - 2 * t, 0.005, (0.85, 0.9, 0.95))]
    return Model(parts, (w, d, h), [Slot((x, 0.0, 0.105)) for x in (-0.45, 0.0, 0.45)])


def garbage_can(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([METAL, DARK, (0.3, 0.5, 0.3), WHITE]), 0.04)
    r, h = 0.16, 0.38
    parts = [cyl(0, 0, 0, r, 0.02, c)] + [box(sx * (r - 0.01), 0, 0, 0.02, 2 * r, h, c) for sx in (-1, 1)]
    parts += [box(0, sy * (r - 0.01), 0, 2 * r, 0.02, h, c) for sy in (-1, 1)]
    return Model(parts, (2 * r, 2 * r, h), [Slot((0.0, 0.0, 0.02), max_width=0.3)])


def floor_lamp(rng: random.Random) -> Model:
    shade = jitter(rng, rng.choice([(0.95, 0.9, 0.8), (0.85, 0.8, 0.7), (0.7, 0.75, 0.8)]), 0.03)
    parts = [cyl(0, 0, 0, 0.15, 0.03, DARK), cyl(0, 0, 0.03, 0.015, 1.35, METAL, metallic=0.8), cyl(0, 0, 1.3, 0.2, 0.28, shade),
             cyl(0, 0, 1.31, 0.18, 0.26, (1.0, 0.95, 0.6), link="on", emission=3.0), sph(0, 0, 1.39, 0.06, (1.0, 1.0, 0.7), link="on", emission=4.0)]
    return Model(parts, (0.4, 0.4, 1.58))


def desk_lamp(rng: random.Random) -> Model:
    c = jitter(rng, rng.choice([DARK, (0.2, 0.4, 0.7), (0.8, 0.2, 0.2), WHITE]), 0.04)
    parts = [cyl(0, 0, 0, 0.08, 0.025, c), cyl(0, 0, 0.025, 0.012, 0.3, METAL, metallic=0.8), cyl(0, 0, 0.3, 0.11, 0.14, c),
             cyl(0, 0, 0.295, 0.095, 0.13, (1.0, 0.95, 0.6), link="on", emission=3.0)]
    return Model(parts, (0.22, 0.22, 0.44))


FURNITURE_SHAPES: dict[str, Callable[[random.Random], Model]] = {
    "Fridge": fridge,
    "Microwave": microwave,
    "Toaster": toaster,
    "CoffeeMachine": coffee_machine,
    "DiningTable": dining_table,
    "CoffeeTable": coffee_table,
    "SideTable": side_table,
    "Desk": desk,
    "Shelf": shelf,
    "TVStand": tv_stand,
    "Television": television,
    "Sofa": sofa,
    "ArmChair": armchair,
    "Bed": bed,
    "Dresser": dresser,
    "Toilet": toilet,
    "Bathtub": bathtub,
    "GarbageCan": garbage_can,
    "FloorLamp": floor_lamp,
    "DeskLamp": desk_lamp,
    "StoveBurner": burner,
    "Faucet": faucet,
}
