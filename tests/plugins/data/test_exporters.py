"""Each exporter's output, read back the way the trainer it targets reads it; bad samples raise."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from step_framework.errors import UserError
from step_plugins.data.exporters import EXPORTERS, check_sample, export_llamafactory, export_parquet, export_qwen
from step_plugins.data.records import DATA_DIR, IMAGE_TAG, Sample, user_content

SYSTEM = "You are the planner. Think, then answer 'Decision: Marker <id>'."


def _png(path: Path, seed: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = (np.arange(6 * 8 * 3).reshape(6, 8, 3) * (seed + 3) + seed) % 256
    Image.fromarray(pixels.astype(np.uint8)).save(path)


def _sample(sid: str, n_images: int, *, stream: str = "A", tags: int | None = None) -> Sample:
    episode, step = sid.split("/")[:2]
    images = [f"images/{episode}/{step}-{kind}.png" for kind in ("view", "map")[:n_images]]
    action = stream == "A"
    messages = [{"role": "system", "content": SYSTEM}] if action else []
    messages += [{"role": "user", "content": user_content(f"Instruction: {sid}", n_images if tags is None else tags)},
                 {"role": "assistant", "content": "Thought: go.\nDecision: Marker 3" if action else "Left."}]
    return Sample(id=sid, stream=stream, type="action" if action else "relative_direction",
                  episode_id=episode, scene_id="scene-0", task_type="pick_and_place", step=int(step[1:]),
                  subgoal_index=0, images=images, messages=messages,
                  label={"kind": "marker", "marker_id": 3} if action else None)


def _write_dataset(root: Path, parts: dict[str, list[Sample]]) -> Path:
    for k, sample in enumerate(s for samples in parts.values() for s in samples):
        for n, image in enumerate(sample.images):
            _png(root / image, 2 * k + n)
    (root / DATA_DIR).mkdir(parents=True)
    for part, samples in parts.items():
        text = "".join(s.to_json() + "\n" for s in samples)
        (root / DATA_DIR / f"{part}-00000-of-00001.jsonl").write_text(text, encoding="utf-8")
    return root


PARTS = {
    "train": [_sample("train-0001/t0003/g00/action", 2), _sample("train-0001/t0007/g01/action", 2),
              _sample("train-0002/t0001/g00/direction", 1, stream="B"),
              _sample("train-0002/t0002/g00/breakdown", 0, stream="B")],
    "heldout": [_sample("train-0009/t0004/g00/action", 2), _sample("train-0009/t0005/g00/direction", 1, stream="B")],
}


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    return _write_dataset(tmp_path / "dataset", PARTS)


def _pixels(image: Image.Image) -> np.ndarray:
    return np.asarray(image.convert("RGB"))


def _same_image(image: Image.Image, original: Path) -> bool:
    with Image.open(original) as expected:
        return np.array_equal(_pixels(image), _pixels(expected))


def test_parquet_loads_with_datasets_and_carries_its_images(dataset, tmp_path):
    datasets = pytest.importorskip("datasets")
    out = tmp_path / "parquet"
    report = export_parquet(dataset, out, shard_size=3)
    assert report.counts == {"train": 4, "heldout": 2} and report.samples == 6
    assert sorted(p.name for p in out.iterdir()) == [
        "heldout-00000-of-00001.parquet", "train-00000-of-00002.parquet", "train-00001-of-00002.parquet"]
    originals = tmp_path / "originals"
    shutil.move(dataset / "images", originals)  # the rows must not need the dataset folder

    for part, samples in PARTS.items():
        files = sorted(str(p) for p in out.glob(f"{part}-*.parquet"))
        rows = datasets.load_dataset("parquet", data_files=files, split="train", cache_dir=str(tmp_path / "cache"))
        assert isinstance(rows.features["images"], datasets.List)
        assert isinstance(rows.features["images"].feature, datasets.Image)
        assert [r["id"] for r in rows] == [s.id for s in samples]
        for row, sample in zip(rows, samples, strict=True):
            assert (row["stream"], row["type"]) == (sample.stream, sample.type)
            assert row["messages"] == sample.messages
            assert json.loads(row["label"]) == sample.label
            assert sum(m["content"].count(IMAGE_TAG) for m in row["messages"]) == len(row["images"])
            assert len(row["images"]) == len(sample.images)
            for image, path in zip(row["images"], sample.images, strict=True):
                assert isinstance(image, Image.Image)
                assert _same_image(image, originals / Path(path).relative_to("images"))


def test_a_second_parquet_export_replaces_the_old_shards(dataset, tmp_path):
    out = tmp_path / "parquet"
    export_parquet(dataset, out, "train", shard_size=1)
    report = export_parquet(dataset, out, "train")
    assert [p.name for p in report.files] == ["train-00000-of-00001.parquet"]
    assert sorted(p.name for p in out.iterdir()) == ["train-00000-of-00001.parquet"]


def _qwen_messages(item: dict, data_path: Path) -> tuple[list[dict], list[Path]]:
    """What qwen-vl-finetune's loader does with one item, restated to check our files.

    Checked against QwenLM/Qwen3-VL, qwen-vl-finetune/qwenvl/data/data_processor.py:
    ``LazySupervisedDataset.__init__`` gives every annotation its dataset's ``data_path``, and
    ``_build_messages`` reads ``item.get("image")`` (a string becomes a one-item list), resolves
    each as ``(Path(data_path) / image).resolve()``, maps ``from == "human"`` to user and any other
    ``from`` to assistant, splits only user values on ``<image>``/``<video>``, gives each tag the
    next image, and raises when tags outnumber images or images are left over. Assistant values
    are kept as plain text (a tag there would reach the model as text).
    """
    images = item.get("image") or []
    images = [images] if isinstance(images, str) else images
    pool = [(data_path / image).resolve() for image in images]
    used, messages = [], []
    for turn in item["conversations"]:
        if turn["from"] != "human":
            messages.append({"role": "assistant", "content": [{"type": "text", "text": turn["value"]}]})
            continue
        content = []
        for seg in re.split(r"(<image>|<video>)", turn["value"]):
            if seg == "<image>":
                if not pool:
                    raise ValueError("Number of <image> placeholders exceeds the number of provided images")
                used.append(pool.pop(0))
                content.append({"type": "image", "image": str(used[-1])})
            elif seg.strip():
                content.append({"type": "text", "text": seg.strip()})
        messages.append({"role": "user", "content": content})
    if pool:
        raise ValueError(f"{len(pool)} image(s) remain unused")
    return messages, used


def test_qwen_json_reads_as_qwen_vl_finetune_reads_it(dataset, tmp_path):
    out = tmp_path / "qwen"
    report = export_qwen(dataset, out)
    assert report.files == (out / "train.json", out / "heldout.json")
    assert report.counts == {"train": 4, "heldout": 2}
    for part, samples in PARTS.items():
        items = json.loads((out / f"{part}.json").read_text(encoding="utf-8"))
        assert [item["id"] for item in items] == [s.id for s in samples]
        for item, sample in zip(items, samples, strict=True):
            assert "images" not in item
            assert ("image" in item) == bool(sample.images)
            if sample.images:
                assert isinstance(item["image"], list)
                assert not any(os.path.isabs(p) for p in item["image"])
            assert [t["from"] for t in item["conversations"]] == ["human", "gpt"]
            assert IMAGE_TAG not in item["conversations"][1]["value"]
            messages, used = _qwen_messages(item, data_path=dataset)
            assert used == [(dataset / p).resolve() for p in sample.images]
            for path, original in zip(used, sample.images, strict=True):
                with Image.open(path) as image:
                    assert _same_image(image, dataset / original)
            # the system text leads the first user text, after the images
            text = [c["text"] for c in messages[0]["content"] if c["type"] == "text"]
            user = sample.turn("user").replace(f"{IMAGE_TAG}\n", "")
            assert text == ([f"{SYSTEM}\n\n{user}"] if sample.turn("system") else [user])
            assert [c["type"] for c in messages[0]["content"]][: len(used)] == ["image"] * len(used)


def _llamafactory_rule(example: dict, attr: dict) -> tuple[str, list[dict], list[str]]:
    """LLaMA-Factory's reading of one sharegpt example, restated to check our files.

    Checked against hiyouga/LLaMA-Factory, src/llamafactory/data/: ``parser.py`` (``DatasetAttr``
    defaults are ``messages="conversations"``, ``role_tag="from"``, ``user_tag="human"``, ...,
    so ``columns`` and ``tags`` must name ours); ``converter.py`` ``SharegptDatasetConverter``
    (a first message whose role is ``system_tag`` becomes the system prompt; then even turns must
    be user/observation and odd ones assistant/function, and their count even, else the example
    is dropped; ``_find_medias`` joins each path to ``media_dir``); and ``mm_plugin.py``
    (the ``<image>`` count over the messages must equal the number of images).
    """
    tags = {"observation_tag": "observation", "function_tag": "function_call", **attr["tags"]}
    messages = example[attr["columns"]["messages"]]
    system = ""
    if messages and messages[0][tags["role_tag"]] == tags["system_tag"]:
        system, messages = messages[0][tags["content_tag"]], messages[1:]
    accept = ((tags["user_tag"], tags["observation_tag"]), (tags["assistant_tag"], tags["function_tag"]))
    assert all(m[tags["role_tag"]] in accept[i % 2] for i, m in enumerate(messages)), messages
    assert len(messages) % 2 == 0, messages
    images = example[attr["columns"]["images"]] or []
    assert sum(m[tags["content_tag"]].count(IMAGE_TAG) for m in messages) == len(images)
    return system, messages, images


def test_llamafactory_files_read_as_its_sharegpt_converter_reads_them(dataset, tmp_path):
    out = tmp_path / "lf"
    out.mkdir()
    (out / "dataset_info.json").write_text(json.dumps({"mine": {"file_name": "mine.json"}}))
    report = export_llamafactory(dataset, out)
    assert report.counts == {"train": 4, "heldout": 2}
    info = json.loads((out / "dataset_info.json").read_text(encoding="utf-8"))
    assert set(info) == {"mine", "step_cot_train", "step_cot_heldout"}
    for part, samples in PARTS.items():
        attr = info[f"step_cot_{part}"]
        assert attr["formatting"] == "sharegpt"
        examples = json.loads((out / attr["file_name"]).read_text(encoding="utf-8"))
        assert len(examples) == len(samples)
        for example, sample in zip(examples, samples, strict=True):
            system, messages, images = _llamafactory_rule(example, attr)
            assert system == (sample.turn("system") or "")
            assert [m["content"] for m in messages] == [sample.turn("user"), sample.turn("assistant")]
            media_dir = str(out)  # LLaMA-Factory's default media_dir is its dataset_dir
            for path, original in zip(images, sample.images, strict=True):
                joined = os.path.join(media_dir, path)
                assert os.path.isabs(path) and joined == path and os.path.isfile(joined)
                with Image.open(joined) as image:
                    assert _same_image(image, dataset / original)


@pytest.mark.parametrize("target", sorted(EXPORTERS))
def test_a_sample_with_the_wrong_tag_count_names_itself(target, tmp_path):
    bad = _sample("train-0005/t0002/g00/action", 2, tags=1)
    root = _write_dataset(tmp_path / "dataset", {"train": [PARTS["train"][0], bad]})
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=re.escape(bad.id)):
        EXPORTERS[target](root, out, None)
    assert not [p for p in out.iterdir() if p.suffix in (".json", ".parquet", ".partial")]


@pytest.mark.parametrize("target", sorted(EXPORTERS))
def test_a_missing_image_names_its_sample(target, tmp_path):
    root = _write_dataset(tmp_path / "dataset", {"train": PARTS["train"][:2]})
    (root / PARTS["train"][1].images[1]).unlink()
    with pytest.raises(ValueError, match=re.escape(PARTS["train"][1].id)):
        EXPORTERS[target](root, tmp_path / "out", None)


def test_check_sample_refuses_tags_outside_the_leading_lines(dataset):
    sample = _sample("train-0001/t0003/g00/action", 2)
    check_sample(sample, dataset)
    sample.messages[-1]["content"] += f" {IMAGE_TAG}"
    with pytest.raises(ValueError, match="3 <image> tag"):
        check_sample(sample, dataset)


def test_one_part_and_unknown_parts(dataset, tmp_path):
    report = export_qwen(dataset, tmp_path / "q", "heldout")
    assert report.counts == {"heldout": 2}
    assert [p.name for p in (tmp_path / "q").iterdir()] == ["heldout.json"]
    with pytest.raises(UserError, match="unknown part"):
        export_qwen(dataset, tmp_path / "q", "test")
    shutil.rmtree(dataset / DATA_DIR)
    with pytest.raises(UserError, match="no canonical shards"):
        export_llamafactory(dataset, tmp_path / "lf")
