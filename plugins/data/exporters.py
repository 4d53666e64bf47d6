"""Exporters: a dataset folder's canonical samples, in the formats trainers read.

Each exporter is ``export_<target>(dataset, out, part=None) -> ExportReport``; with ``part``
None it writes every part that has shards (``train``, ``heldout``), each into its own file(s).
Path conventions differ per target, because each trainer resolves image paths its own way:

* ``qwen`` (``qwen-vl-finetune``): paths relative to the dataset folder; set the trainer's
  ``data_path`` to the dataset folder and ``annotation_path`` to ``<out>/<part>.json``.
* ``llamafactory``: absolute paths (LLaMA-Factory joins them to ``media_dir``, and an absolute
  path survives the join); point ``dataset_dir`` at ``out``, which holds ``dataset_info.json``.
* ``parquet`` (Hugging Face ``datasets``): no paths, the image bytes are in the files.

Every sample is checked first (:func:`check_sample`); a bad one is an engine bug and raises
``ValueError`` naming the sample. Files appear only when complete (written, then renamed).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from step_framework.errors import UserError

from .records import PARTS, Sample, read_samples, shard_paths, strip_image_tags, user_content

#: The most samples, and about the most image bytes, one Parquet shard holds.
PARQUET_SHARD_SAMPLES = 2000
PARQUET_SHARD_BYTES = 256 * 2**20
#: The name a part is registered under in LLaMA-Factory's ``dataset_info.json``.
LLAMAFACTORY_NAME = "step_cot_{part}"
DATASET_INFO = "dataset_info.json"
_PARTIAL = ".partial"


@dataclass(frozen=True)
class ExportReport:
    """What one export wrote: its files, how many samples per part, and how to use them."""

    target: str
    out: Path
    files: tuple[Path, ...]
    counts: dict[str, int] = field(default_factory=dict)
    note: str = ""

    @property
    def samples(self) -> int:
        return sum(self.counts.values())


def check_sample(sample: Sample, dataset: Path) -> None:
    """Raise ``ValueError`` unless ``sample`` keeps the contract of :mod:`.records`.

    Turns are an optional system turn, then user and assistant in turn, ending with the
    assistant; the first user turn starts with one ``<image>`` line per image and no other
    text holds a tag; every image is a relative path to a file in ``dataset``.
    """
    roles = [m["role"] for m in sample.messages]
    if roles[:1] == ["system"]:
        roles = roles[1:]
    if not roles or len(roles) % 2 or any(r != ("user", "assistant")[i % 2] for i, r in enumerate(roles)):
        raise ValueError(f"sample {sample.id!r}: turns {[m['role'] for m in sample.messages]} "
                         "are not [system,] user, assistant, ...")
    leading = strip_image_tags(sample.turn("user") or "")[1]
    n = len(sample.images)
    if leading != n or sample.tag_count() != n:
        raise ValueError(f"sample {sample.id!r}: {sample.tag_count()} <image> tag(s) "
                         f"({leading} leading the user turn) for {n} image(s)")
    for image in sample.images:
        if Path(image).is_absolute() or not (dataset / image).is_file():
            raise ValueError(f"sample {sample.id!r}: image {image!r} is not a file in {dataset}")


def export_qwen(dataset: Path, out: Path, part: str | None = None) -> ExportReport:
    """``<out>/<part>.json`` for Qwen's ``qwen-vl-finetune``: a JSON list of
    ``{"id", "image": [paths], "conversations": [{"from": "human"|"gpt", "value"}]}``.

    ``image`` is always a list (the loader reads only that key, not ``images``) and is left out
    for text-only samples. The format has no system turn, so the system text goes into the first
    human value, after its ``<image>`` lines and before the rest, separated by a blank line.
    Paths are relative to the dataset folder: the trainer's ``data_path`` must be that folder.
    """
    dataset, out = _folders(dataset, out)
    files, counts = [], {}
    for name in _parts(dataset, part):
        path = out / f"{name}.json"
        counts[name] = _write_json_list(path, (_qwen_item(s) for s in _checked(dataset, name)))
        files.append(path)
    note = f"qwen-vl-finetune: annotation_path = {out}/<part>.json, data_path = {dataset}"
    return ExportReport("qwen", out, tuple(files), counts, note)


def export_llamafactory(dataset: Path, out: Path, part: str | None = None) -> ExportReport:
    """``<out>/<part>.json`` in LLaMA-Factory's sharegpt format, registered in
    ``<out>/dataset_info.json`` as ``step_cot_<part>`` (other entries there are kept).

    Items are ``{"messages": [{"role", "content"}], "images": [absolute paths]}``. The system
    turn stays first in ``messages``: with ``system_tag`` set, LLaMA-Factory's sharegpt converter
    takes a leading system message as the system prompt.
    """
    dataset, out = _folders(dataset, out)
    files, counts, entries = [], {}, {}
    for name in _parts(dataset, part):
        path = out / f"{name}.json"
        counts[name] = _write_json_list(path, (_llamafactory_item(s, dataset) for s in _checked(dataset, name)))
        files.append(path)
        entries[LLAMAFACTORY_NAME.format(part=name)] = _llamafactory_entry(path.name)
    info_path = out / DATASET_INFO
    info = json.loads(info_path.read_text(encoding="utf-8")) if info_path.is_file() else {}
    _write_text(info_path, json.dumps({**info, **entries}, indent=2, ensure_ascii=False) + "\n")
    note = f"LLaMA-Factory: dataset_dir = {out}, dataset = {', '.join(entries)}"
    return ExportReport("llamafactory", out, (*files, info_path), counts, note)


def export_parquet(dataset: Path, out: Path, part: str | None = None, *,
                   shard_size: int = PARQUET_SHARD_SAMPLES) -> ExportReport:
    """``<out>/<part>-<k>-of-<n>.parquet`` for Hugging Face ``datasets``, written through
    ``datasets.Dataset``: columns ``id``, ``stream``, ``type``, ``messages`` (role, content),
    ``images`` (``Sequence(Image())``, which ``datasets`` 4+ calls ``List(Image())``, with the
    bytes embedded) and ``label`` (a JSON string, ``"null"`` for Stream B).

    A shard holds at most ``shard_size`` samples and about 256 MiB of images, so memory stays
    bounded. A part's shards from an earlier export into ``out`` are replaced.
    """
    try:
        import datasets as hf  # heavy and optional: imported only when a Parquet export runs
    except ImportError as exc:
        raise UserError(f"the parquet export needs Hugging Face datasets ({exc})",
                        hint="pip install 'step-framework[data]'") from exc
    dataset, out = _folders(dataset, out)
    files: list[Path] = []
    counts = {}
    quiet = hf.are_progress_bars_disabled()
    hf.disable_progress_bars()  # a bar per small shard says nothing; the report has the counts
    try:
        for name in _parts(dataset, part):
            shards, counts[name] = _write_parquet_part(hf, dataset, out, name, shard_size)
            files += shards
    finally:
        if not quiet:
            hf.enable_progress_bars()
    data_files = {name: f"{out}/{name}-*.parquet" for name in counts}
    note = f"datasets: load_dataset('parquet', data_files={data_files})"
    return ExportReport("parquet", out, tuple(files), counts, note)


Exporter = Callable[[Path, Path, str | None], ExportReport]
EXPORTERS: dict[str, Exporter] = {
    "qwen": export_qwen,
    "llamafactory": export_llamafactory,
    "parquet": export_parquet,
}


def _folders(dataset: Path, out: Path) -> tuple[Path, Path]:
    dataset, out = Path(dataset).resolve(), Path(out).resolve()
    if not dataset.is_dir():
        raise UserError(f"{dataset}: no such dataset folder")
    out.mkdir(parents=True, exist_ok=True)
    return dataset, out


def _parts(dataset: Path, part: str | None) -> list[str]:
    """The parts to export: ``part`` (which must have shards) or every part that has them."""
    if part is not None and part not in PARTS:
        raise UserError(f"unknown part {part!r}", hint=f"choose one of {', '.join(PARTS)}")
    names = [name for name in ([part] if part else PARTS) if shard_paths(dataset, name)]
    if not names:
        raise UserError(f"{dataset}: no canonical shards for {part or 'any part'} under data/",
                        hint="run the data engine to the end (it writes data/<part>-*.jsonl)")
    return names


def _checked(dataset: Path, part: str) -> Iterator[Sample]:
    for sample in read_samples(dataset, part):
        check_sample(sample, dataset)
        yield sample


def _qwen_item(sample: Sample) -> dict[str, Any]:
    system = sample.turn("system")
    conversations = []
    for m in sample.messages:
        if m["role"] == "system":
            continue
        value = m["content"]
        if m["role"] == "user" and system:
            text, n = strip_image_tags(value)
            value, system = user_content(f"{system}\n\n{text}", n), None
        conversations.append({"from": "human" if m["role"] == "user" else "gpt", "value": value})
    item: dict[str, Any] = {"id": sample.id}
    if sample.images:
        item["image"] = list(sample.images)
    item["conversations"] = conversations
    return item


def _llamafactory_item(sample: Sample, dataset: Path) -> dict[str, Any]:
    return {"messages": [{"role": m["role"], "content": m["content"]} for m in sample.messages],
            "images": [str(dataset / image) for image in sample.images]}


def _llamafactory_entry(file_name: str) -> dict[str, Any]:
    return {
        "file_name": file_name,
        "formatting": "sharegpt",
        "columns": {"messages": "messages", "images": "images"},
        "tags": {"role_tag": "role", "content_tag": "content", "user_tag": "user",
                 "assistant_tag": "assistant", "system_tag": "system"},
    }


def _parquet_chunks(samples: Iterable[Sample], dataset: Path, shard_size: int) -> Iterator[list[dict[str, Any]]]:
    """Parquet rows, images read in, in chunks of at most ``shard_size`` rows and about
    :data:`PARQUET_SHARD_BYTES` of image bytes."""
    rows: list[dict[str, Any]] = []
    size = 0
    for s in samples:
        images = [{"bytes": (dataset / image).read_bytes(), "path": image} for image in s.images]
        rows.append({"id": s.id, "stream": s.stream, "type": s.type,
                     "messages": [{"role": m["role"], "content": m["content"]} for m in s.messages],
                     "images": images, "label": json.dumps(s.label, ensure_ascii=False)})
        size += sum(len(image["bytes"]) for image in images)
        if len(rows) >= shard_size or size >= PARQUET_SHARD_BYTES:
            yield rows
            rows, size = [], 0
    if rows:
        yield rows


def _write_parquet_part(hf: Any, dataset: Path, out: Path, part: str, shard_size: int) -> tuple[list[Path], int]:
    """Write one part's shards (all of them, or none); their paths and the sample count."""
    features = hf.Features({
        "id": hf.Value("string"), "stream": hf.Value("string"), "type": hf.Value("string"),
        "messages": hf.List({"role": hf.Value("string"), "content": hf.Value("string")}),
        "images": hf.List(hf.Image()), "label": hf.Value("string"),
    })
    partial: list[Path] = []
    count = 0
    try:
        for rows in _parquet_chunks(_checked(dataset, part), dataset, shard_size):
            partial.append(out / f"{part}-{len(partial):05d}.parquet{_PARTIAL}")
            hf.Dataset.from_list(rows, features=features).to_parquet(str(partial[-1]))
            count += len(rows)
    except BaseException:
        for path in partial:
            path.unlink(missing_ok=True)
        raise
    for old in out.glob(f"{part}-*-of-*.parquet"):
        old.unlink()
    n = len(partial)
    return [path.replace(out / f"{part}-{k:05d}-of-{n:05d}.parquet") for k, path in enumerate(partial)], count


def _write_json_list(path: Path, items: Iterable[dict[str, Any]]) -> int:
    """Stream ``items`` into a JSON list at ``path`` (complete or absent); the item count."""
    partial = path.with_name(path.name + _PARTIAL)
    n = 0
    try:
        with open(partial, "w", encoding="utf-8") as fh:
            fh.write("[")
            for item in items:
                fh.write(("," if n else "") + "\n" + json.dumps(item, ensure_ascii=False))
                n += 1
            fh.write("\n]\n")
        os.replace(partial, path)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return n


def _write_text(path: Path, text: str) -> None:
    partial = path.with_name(path.name + _PARTIAL)
    partial.write_text(text, encoding="utf-8")
    os.replace(partial, path)
