"""The canonical STEP-CoT sample and the dataset folder that holds them.

One sample is one JSON line::

    {"id": "train-0003/t0012/g01/action", "stream": "A", "type": "action",
     "episode_id": "train-0003", "scene_id": "...", "task_type": "...", "step": 12, "subgoal_index": 1,
     "images": ["images/train-0003/t0012-g01-view.png", "images/train-0003/t0012-g01-map.png"],
     "messages": [{"role": "system", "content": "..."},
                  {"role": "user", "content": "<image>\\n<image>\\nInstruction: ..."},
                  {"role": "assistant", "content": "Thought: ...\\nDecision: Marker 3"}],
     "label": {"kind": "marker", "marker_id": 3, ...},
     "meta": {...}}

* ``images`` are paths relative to the dataset folder, in the order of the ``<image>`` tags;
  the user turn starts with one ``<image>`` tag per image, each on its own line, and no other
  turn holds a tag.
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

IMAGE_TAG = "<image>"
SAMPLES_FILE = "samples.jsonl"
MANIFEST_FILE = "manifest.json"
DATA_DIR = "data"
IMAGES_DIR = "images"
PARTS = ("train", "heldout")
STREAM_A_TYPE = "action"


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

    def to_json(self) -> str:
        """One line, keys in field order (the same sample always gives the same bytes)."""
        return json.dumps(self.__dict__, ensure_ascii=False, separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Sample:
        return cls(**data)

    def turn(self, role: str) -> str | None:
        """The content of the first turn with ``role`` (None if there is none)."""
        return next((m["content"] for m in self.messages if m["role"] == role), None)

    def tag_count(self) -> int:
        return sum(m["content"].count(IMAGE_TAG) for m in self.messages)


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
