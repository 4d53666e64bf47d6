"""Assembling a dataset folder: the train/held-out split by episode, canonical shards, manifest.

Run after the episodes (and again after a resume): it reads every finished episode's
``episodes/<id>/samples.jsonl`` in split order and rewrites the shards and the manifest, each
file atomically. The shards hold the episodes' lines byte for byte, so the same recipe and
seed give byte-identical shards whatever the number of workers.

A folder of on-policy rounds (``round-NN`` dataset folders) gets the same shards and manifest
for all its rounds together (:func:`aggregate_rounds`): the lines of every round, their image
paths led by the round's folder, the parts drawn by episode over all rounds.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from PIL import Image

from step_framework.errors import UserError
from step_framework.run_folder import PROVENANCE_FILE, RunFolder, write_atomic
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


@dataclass(frozen=True)
class Member:
    """A dataset folder whose finished episodes go into an assembled dataset: its path relative
    to the assembled folder (``""``: the folder itself), the episodes in order, their results."""

    prefix: str
    episode_ids: tuple[str, ...]
    results: dict[str, EpisodeResult]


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
    member = Member("", tuple(e for e in episode_ids if e in results), results)
    return _write(Path(dataset), [member], heldout_fraction=heldout_fraction, seed=seed, shard_samples=shard_samples,
                  extra={"complete": complete, "recipe": recipe})


def _rewrite_images(line: str, prefix: str) -> str:
    """A member's sample line with its image paths made relative to the assembled folder."""
    if not prefix:
        return line
    sample = json.loads(line)
    sample["images"] = [f"{prefix}/{image}" for image in sample["images"]]
    return json.dumps(sample, ensure_ascii=False, separators=(",", ":"))


def _write(
    dataset: Path, members: Sequence[Member], *, heldout_fraction: float, seed: int, shard_samples: int,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """Shards and manifest of ``dataset`` from the finished episodes of ``members``: an episode
    is in one part whichever members hold it (the split is by episode id over all of them)."""
    parts = assign_parts(sorted({e for m in members for e in m.episode_ids}), heldout_fraction, seed)
    lines: dict[str, list[str]] = {part: [] for part in PARTS}
    counts: dict[str, Counter[str]] = {part: Counter() for part in PARTS}
    labels: dict[str, Counter[str]] = {part: Counter() for part in PARTS}
    episodes: Counter[str] = Counter()
    candidates: Counter[str] = Counter()
    rejections: Counter[str] = Counter()
    onpolicy: Counter[str] = Counter()
    image_sizes: dict[str, list[int]] = {}
    for member in members:
        folder = dataset / member.prefix if member.prefix else dataset
        for episode_id in member.episode_ids:
            result = member.results[episode_id]
            data = result.extra.get("data")
            if result.error or data is None:
                episodes["errors"] += 1
                continue
            if not result.success:
                episodes["expert_failed" if "onpolicy" not in data else "not_finished"] += 1
            part = parts[episode_id]
            episodes[part] += 1
            candidates.update(data.get("candidates", {}))
            rejections.update(data.get("rejections", {}))
            onpolicy.update(data.get("onpolicy", {}))
            for line in _episode_lines(folder, episode_id):
                line = _rewrite_images(line, member.prefix)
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
        "complete": extra["complete"],
        "episodes": dict(sorted(episodes.items())),
        "counts": {part: dict(sorted(counts[part].items())) for part in PARTS},
        "samples": {part: len(lines[part]) for part in PARTS},
        "candidates": dict(sorted(candidates.items())),
        "rejections": dict(sorted(rejections.items())),
        "labels": {part: dict(sorted(labels[part].items())) for part in PARTS},
        "image_sizes": image_sizes,
        "shards": shards,
        "heldout_episodes": sorted(e for e, p in parts.items() if p == "heldout"),
        "recipe": extra["recipe"],
        "provenance": json.loads(provenance_path.read_text(encoding="utf-8")) if provenance_path.exists() else {},
    }
    if onpolicy:
        manifest["onpolicy"] = dict(sorted(onpolicy.items()))
    if "rounds" in extra:
        manifest["rounds"] = extra["rounds"]
    write_atomic(dataset / MANIFEST_FILE, json.dumps(manifest, indent=2) + "\n")
    return manifest


def round_folders(rounds_dir: Path) -> list[Path]:
    """The round folders (``round-NN``, made by step-data) of a folder of rounds, in round order."""
    return sorted(p for p in Path(rounds_dir).glob("round-[0-9][0-9]") if (p / MANIFEST_FILE).is_file())


def aggregate_rounds(rounds_dir: Path) -> dict[str, Any]:
    """Write ``rounds_dir``'s aggregate of its rounds (``data/`` shards and ``manifest.json``, the
    images staying in the rounds' folders) and return its manifest.

    Every round must share the seed and held-out share (an episode is then in one part in all
    rounds); the newest round's shard size is used."""
    rounds_dir = Path(rounds_dir)
    folders = round_folders(rounds_dir)
    if not folders:
        raise UserError(f"{rounds_dir} holds no round folders (round-NN with a manifest.json)",
                        hint="make a round first: step-data recipes/data/dagger.yaml")
    members, rounds, settings = [], [], {}
    for folder in folders:
        manifest = json.loads((folder / MANIFEST_FILE).read_text(encoding="utf-8"))
        recipe = manifest.get("recipe", {})
        data = recipe.get("data", {})
        settings[folder.name] = (recipe.get("seed"), data.get("heldout_fraction"))
        finished = RunFolder(folder).finished()
        ids = tuple(sorted(finished))
        members.append(Member(folder.name, ids, finished))
        onpolicy = data.get("onpolicy") or {}
        rounds.append({"folder": folder.name, "onpolicy": bool(onpolicy), "episodes": len(ids),
                       "samples": sum(manifest.get("samples", {}).values()), "complete": manifest.get("complete"),
                       "planner": recipe.get("planner", {}).get("type"), "mix": onpolicy.get("mix")})
    if len(set(settings.values())) > 1:
        listed = ", ".join(f"{name}: seed {s}, heldout_fraction {f}" for name, (s, f) in settings.items())
        raise UserError(f"{rounds_dir}: the rounds do not share the seed and held-out share ({listed})",
                        hint="make every round with the same seed and data.heldout_fraction")
    seed, fraction = next(iter(settings.values()))
    newest = json.loads((folders[-1] / MANIFEST_FILE).read_text(encoding="utf-8"))["recipe"]
    return _write(rounds_dir, members, heldout_fraction=float(fraction), seed=int(seed),
                  shard_samples=int(newest["data"]["shard_samples"]),
                  extra={"complete": all(r["complete"] for r in rounds), "recipe": newest, "rounds": rounds})
