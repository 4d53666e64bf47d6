"""Assembling a dataset folder: the train/held-out split by episode, canonical shards, manifest.

Run after the episodes (and again after a resume): it reads every finished episode's
``episodes/<id>/samples.jsonl`` in split order and rewrites the shards and the manifest, each
file atomically. The shards hold the episodes' lines byte for byte, so the same recipe and
seed give byte-identical shards whatever the number of workers.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from PIL import Image

from step_framework.run_folder import PROVENANCE_FILE, write_atomic
from step_framework.types import EpisodeResult

from .records import DATA_DIR, MANIFEST_FILE, MAP, PARTS, SAMPLES_FILE, STREAM_A_TYPE, VIEW, Sample

#: The sample format (docs/data.md, "Format versions"): 2 names each image's role and keeps the
#: history as decision records; readers still read 1.
FORMAT = "step-cot/2"


def assign_parts(episode_ids: Sequence[str], heldout_fraction: float, seed: int) -> dict[str, str]:
    """``train`` or ``heldout`` per episode: the ``round(fraction · n)`` episodes whose hash of
    (seed, id) is lowest are held out — a fixed share, independent of the episodes' order."""
    ranked = sorted(episode_ids, key=lambda e: hashlib.sha256(f"{seed}:{e}".encode()).hexdigest())
    n_heldout = round(heldout_fraction * len(ranked))
    held = set(ranked[:n_heldout])
    return {e: "heldout" if e in held else "train" for e in episode_ids}


def _episode_lines(dataset: Path, episode_id: str) -> list[str]:
    path = dataset / "episodes" / episode_id / SAMPLES_FILE
    if not path.exists():
        return []
    return [line for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def _write_shards(dataset: Path, part: str, lines: list[str], per_shard: int) -> list[str]:
    folder = dataset / DATA_DIR
    folder.mkdir(parents=True, exist_ok=True)
    n = math.ceil(len(lines) / per_shard) if lines else 0
    names = [f"{part}-{k:05d}-of-{n:05d}.jsonl" for k in range(n)]
    for k, name in enumerate(names):
        chunk = lines[k * per_shard:(k + 1) * per_shard]
        write_atomic(folder / name, "".join(line + "\n" for line in chunk))
    for stale in folder.glob(f"{part}-*-of-*.jsonl"):
        if stale.name not in names:
            stale.unlink()
    return [f"{DATA_DIR}/{name}" for name in names]


def _image_size(dataset: Path, relative: str) -> list[int]:
    with Image.open(dataset / relative) as image:
        return list(image.size)


def assemble(
    dataset: Path,
    episode_ids: Sequence[str],
    results: dict[str, EpisodeResult],
    *,
    heldout_fraction: float,
    seed: int,
    shard_samples: int,
    recipe: dict[str, Any],
    complete: bool,
) -> dict[str, Any]:
    """Write the canonical shards and ``manifest.json`` of ``dataset``; returns the manifest.

    ``episode_ids`` is the split's order; only episodes in ``results`` (finished) contribute."""
    dataset = Path(dataset)
    finished = [e for e in episode_ids if e in results]
    parts = assign_parts(finished, heldout_fraction, seed)
    lines: dict[str, list[str]] = {part: [] for part in PARTS}
    counts: dict[str, Counter[str]] = {part: Counter() for part in PARTS}
    labels: dict[str, Counter[str]] = {part: Counter() for part in PARTS}
    episodes: Counter[str] = Counter()
    candidates: Counter[str] = Counter()
    rejections: Counter[str] = Counter()
    image_sizes: dict[str, list[int]] = {}
    for episode_id in finished:
        result = results[episode_id]
        data = result.extra.get("data")
        if result.error or data is None:
            episodes["errors"] += 1
            continue
        if not result.success:
            episodes["expert_failed"] += 1
        part = parts[episode_id]
        episodes[part] += 1
        candidates.update(data.get("candidates", {}))
        rejections.update(data.get("rejections", {}))
        for line in _episode_lines(dataset, episode_id):
            sample = json.loads(line)
            counts[part][f"{sample['stream']}/{sample['type']}"] += 1
            if sample["type"] == STREAM_A_TYPE and sample["label"]:
                labels[part][sample["label"]["kind"]] += 1
                record = Sample.from_dict(sample)
                view, world = record.image(VIEW), record.image(MAP)
                if not image_sizes and view and world:
                    image_sizes = {"view": _image_size(dataset, view), "map": _image_size(dataset, world)}
            lines[part].append(line)
    shards = {part: _write_shards(dataset, part, lines[part], shard_samples) for part in PARTS}
    provenance_path = dataset / PROVENANCE_FILE
    manifest = {
        "format": FORMAT,
        "complete": complete,
        "episodes": dict(sorted(episodes.items())),
        "counts": {part: dict(sorted(counts[part].items())) for part in PARTS},
        "samples": {part: len(lines[part]) for part in PARTS},
        "candidates": dict(sorted(candidates.items())),
        "rejections": dict(sorted(rejections.items())),
        "labels": {part: dict(sorted(labels[part].items())) for part in PARTS},
        "image_sizes": image_sizes,
        "shards": shards,
        "heldout_episodes": sorted(e for e, p in parts.items() if p == "heldout"),
        "recipe": recipe,
        "provenance": json.loads(provenance_path.read_text(encoding="utf-8")) if provenance_path.exists() else {},
    }
    write_atomic(dataset / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")
    return manifest
