"""The canonical STEP-CoT sample and the dataset folder that holds them.

One sample is one JSON line::

    {"id": "train-0003/t0012/g01/action", "stream": "A", "type": "action",
     "episode_id": "train-0003", "scene_id": "...", "task_type": "...", "step": 12, "subgoal_index": 1,
     "images": ["images/train-0003/t0012-g01-view.png", "images/train-0003/t0012-g01-map.png"],
     "messages": [{"role": "system", "content": "..."},
                  {"role": "user", "content": "<image>\\n<image>\\nInstruction: ..."},
                  {"role": "assistant", "content": "Thought: ...\\nDecision: Marker 3"}],
     "label": {"kind": "marker", "marker_id": 3, ...},
     "meta": {"history": [{"kind": "base_action", "action": "RotateLeft", ...}, ...], ...},
     "image_roles": ["view", "map"]}

* ``images`` are paths relative to the dataset folder, in the order of the ``<image>`` tags;
  the user turn starts with one ``<image>`` tag per image, each on its own line, and no other
  turn holds a tag. ``image_roles`` says what each image is (:data:`IMAGE_ROLES`); readers ask
  :meth:`Sample.roles` or :meth:`Sample.image`, never the file name.
* The keyframe a sample comes from is its ``episode_id``, ``step`` and ``subgoal_index``
  (:meth:`Sample.keyframe`); the ``id`` is an opaque unique name, never parsed. In an on-policy
  round ``episode_id`` names the trajectory, one run of the episode (``<episode id>@r<round>``;
  ``meta.split_episode_id`` is the episode), so rounds never share a keyframe.
* Stream A's ``meta.history`` holds the earlier decisions as records (``Decision.to_dict()``,
  oldest first); :meth:`Sample.history` gives them back as :class:`~step_framework.types.Decision`.
* Stream A (``type: action``) samples carry the planner's system prompt and ``label`` (the
  :class:`~step_framework.types.Decision` the answer must parse to); Stream B samples have
  no system turn and ``label: null``.

Layout of a dataset folder (it is also an ordinary run folder)::

    <dataset>/
      recipe.yaml, provenance.json, results.jsonl, metrics.json, run.log
      episodes/<episode id>/samples.jsonl    one episode's kept samples (written atomically)
      images/<episode id>/*.png              the images they refer to
      data/<part>-<k>-of-<n>.jsonl           canonical shards, part = train | heldout
      manifest.json                          counts, shards, recipe, versions and commit
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from step_framework.types import BaseAction, Decision

IMAGE_TAG = "<image>"
SAMPLES_FILE = "samples.jsonl"
MANIFEST_FILE = "manifest.json"
DATA_DIR = "data"
IMAGES_DIR = "images"
PARTS = ("train", "heldout")
STREAM_A_TYPE = "action"
#: What a sample's image can be: the prompt's view, its map, the same map drawn north-up.
VIEW, MAP, NORTH_MAP = "view", "map", "north_map"
IMAGE_ROLES = (VIEW, MAP, NORTH_MAP)


def user_content(text: str, n_images: int) -> str:
    """The user turn: one ``<image>`` line per image, then the text."""
    return f"{IMAGE_TAG}\n" * n_images + text


def strip_image_tags(content: str) -> tuple[str, int]:
    """(text, number of leading image tags) of a user turn made by :func:`user_content`."""
    n = 0
    prefix = f"{IMAGE_TAG}\n"
    while content.startswith(prefix):
        content = content[len(prefix):]
        n += 1
    return content, n


@dataclass
class Sample:
    """One canonical sample (see the module docstring)."""

    id: str
    stream: str
    type: str
    episode_id: str
    scene_id: str
    task_type: str
    step: int
    subgoal_index: int
    images: list[str]
    messages: list[dict[str, str]]
    label: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    image_roles: list[str] | None = None  # one of IMAGE_ROLES per image (None: a step-cot/1 sample)

    def to_json(self) -> str:
        """One line, keys in field order (the same sample always gives the same bytes)."""
        return json.dumps(self.__dict__, ensure_ascii=False, separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Sample:
        return cls(**data)

    def roles(self) -> list[str]:
        """The role of each image (:data:`IMAGE_ROLES`), in ``images`` order."""
        if self.image_roles is None:
            return [_v1_image_role(path) for path in self.images]
        if len(self.image_roles) != len(self.images):
            raise ValueError(f"sample {self.id}: {len(self.image_roles)} image roles for {len(self.images)} images")
        return list(self.image_roles)

    def image(self, role: str) -> str | None:
        """The path of the image playing ``role`` (None if the sample has none)."""
        return next((path for path, r in zip(self.images, self.roles()) if r == role), None)

    def keyframe(self) -> tuple[str, int, int]:
        """(episode id, step, subgoal index) of the keyframe the sample was made from."""
        return self.episode_id, self.step, self.subgoal_index

    def history(self) -> list[Decision]:
        """The decisions before this Stream A sample's, oldest first (``meta.history``)."""
        return [_v1_decision(d) if isinstance(d, str) else Decision.from_dict(d) for d in self.meta.get("history", [])]

    def turn(self, role: str) -> str | None:
        """The content of the first turn with ``role`` (None if there is none)."""
        return next((m["content"] for m in self.messages if m["role"] == role), None)

    def tag_count(self) -> int:
        return sum(m["content"].count(IMAGE_TAG) for m in self.messages)


# Reading step-cot/1 samples, which named their images' roles by file-name suffix and kept the
# history as ``Decision.describe()`` text. This is the one place that knows that format.
_V1_IMAGE_SUFFIXES = {"-view.png": VIEW, "-map.png": MAP, "-north.png": NORTH_MAP}
_BASE_ACTIONS = frozenset(a.value for a in BaseAction)


def _v1_image_role(path: str) -> str:
    for suffix, role in _V1_IMAGE_SUFFIXES.items():
        if path.endswith(suffix):
            return role
    raise ValueError(f"image '{path}': the sample has no image_roles and the name ends in none of "
                     f"{', '.join(_V1_IMAGE_SUFFIXES)}")


def _v1_decision(text: str) -> Decision:
    """The decision whose ``describe()`` is ``text`` (``marker 7``, ``MoveAhead``, ``PickupObject
    Apple``, ``navigate Fridge``, ``stop``); a word it cannot place is a base action of that name."""
    word, _, rest = text.partition(" ")
    if word == "marker":
        return Decision(kind="marker", marker_id=int(rest) if rest.isdigit() else None)
    if word == "stop":
        return Decision(kind="stop")
    if word == "navigate":
        return Decision(kind="navigate", target=rest or None)
    if word in _BASE_ACTIONS:
        return Decision(kind="base_action", action=word)
    if word[:1].isupper():
        return Decision(kind="interaction", action=word, target=rest or None)
    return Decision(kind="base_action", action=text)


def read_jsonl(path: Path) -> Iterator[Sample]:
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.strip():
                yield Sample.from_dict(json.loads(line))


def shard_paths(dataset: Path, part: str | None = None) -> list[Path]:
    """The canonical shards of a dataset folder (of one part, or all), in order."""
    parts = [part] if part else list(PARTS)
    return [p for name in parts for p in sorted((dataset / DATA_DIR).glob(f"{name}-*-of-*.jsonl"))]


def read_samples(dataset: Path, part: str | None = None) -> Iterator[Sample]:
    """Every canonical sample of a dataset folder (of one part, or all), in shard order."""
    for path in shard_paths(Path(dataset), part):
        yield from read_jsonl(path)


def read_manifest(dataset: Path) -> dict[str, Any]:
    return json.loads((Path(dataset) / MANIFEST_FILE).read_text(encoding="utf-8"))
