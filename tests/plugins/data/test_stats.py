"""The statistics report: image and text token counts, and a synthetic dataset's numbers by hand."""

from __future__ import annotations

import json

import pytest
from PIL import Image

from step_framework.errors import UserError
from step_plugins.data import records
from step_plugins.data.stats import PAPER_TOTAL, TokenCounter, compute_stats, image_tokens, render_markdown, write_report

# --------------------------------------------------------------------------- image tokens


def test_image_tokens_of_the_engine_sizes():
    # 320x240: smart_resize rounds to 308x252 (11 x 9 cells of 28 px) -> 99 pads + vision start/end
    assert image_tokens(320, 240) == 11 * 9 + 2 == 101
    # 630x480: 630/28 = 22.5 rounds half to even (22), 480/28 = 17.1 -> 17; 616x476 -> 374 + 2
    assert image_tokens(630, 480) == 22 * 17 + 2 == 376


def test_image_tokens_clamped_to_max_and_min_pixels():
    # 5000x3000 rounds to 5012x2996 > 12,845,056 px: beta = sqrt(15e6 / 12845056) = 1.0806,
    # floor(5000 / beta / 28) = 165, floor(3000 / beta / 28) = 99 (4620x2772 = 12,806,640 px)
    assert image_tokens(5000, 3000) == 165 * 99 + 2
    # 40x20 rounds to 28x28 < 3,136 px: beta = sqrt(3136 / 800) = 1.98, ceil(79.2 / 28) = 3, ceil(39.6 / 28) = 2
    assert image_tokens(40, 20) == 3 * 2 + 2
    # a smaller max_pixels clamps the engine's map too: 616x476 > 200,704 px, beta = sqrt(302400 / 200704)
    # = 1.2275, floor(630 / beta / 28) = 18, floor(480 / beta / 28) = 13
    assert image_tokens(630, 480, max_pixels=200_704) == 18 * 13 + 2


# --------------------------------------------------------------------------- text tokens

# Qwen2's pre-tokenizer pieces, by hand: a word with the space before it is one piece, so are a
# run of punctuation, a run of newlines and each digit.
PIECES = {
    "You plan the next step.": 6,  # You| plan| the| next| step|.
    "\n\nInstruction: put the apple in the sink": 9,  # \n\n|Instruction|:| put| the| apple| in| the| sink
    "1. go\n2. take": 7,  # 1|.| go|\n|2|.| take
    "It's 2024!": 8,  # It|'s| |2|0|2|4|!  (the space before a digit is a piece of its own)
}


@pytest.fixture(scope="module")
def estimate() -> TokenCounter:
    return TokenCounter()


@pytest.mark.parametrize("text", list(PIECES))
def test_estimate_counts_qwen2_pre_tokens(estimate, text):
    assert not estimate.exact
    assert estimate.count(text) == PIECES[text]


WORDS = "apple bowl cabinet counter drawer fridge knife lettuce microwave mug pan plate sink sofa table towel".split()
VERBS = "put take open close slice heat cool clean find walk".split()


def _sentences(start: int, n: int) -> list[str]:
    return [
        f"{VERBS[i % len(VERBS)].title()} the {WORDS[i % len(WORDS)]} {'in' if i % 2 else 'on'} the "
        f"{WORDS[(3 * i + 1) % len(WORDS)]}, then go to marker {i % 9}."
        for i in range(start, start + n)
    ]


def _byte_level_bpe(corpus: list[str], vocab_size: int):
    """A byte-level BPE made the way Qwen2's is (NFC, its split regex, byte-level), trained here."""
    from tokenizers import Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, trainers
    from transformers.models.qwen2.tokenization_qwen2 import PRETOKENIZE_REGEX

    tok = Tokenizer(models.BPE())
    tok.normalizer = normalizers.NFC()
    tok.pre_tokenizer = pre_tokenizers.Sequence(
        [
            pre_tokenizers.Split(Regex(PRETOKENIZE_REGEX), behavior="isolated", invert=False),
            pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False),
        ]
    )
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=vocab_size, initial_alphabet=pre_tokenizers.ByteLevel.alphabet(), show_progress=False
    )
    tok.train_from_iterator(corpus, trainer)
    return tok


def test_estimate_is_a_lower_bound_and_close_when_the_vocabulary_knows_the_words(estimate):
    corpus, held_out = _sentences(0, 60), _sentences(60, 20)
    small, large = _byte_level_bpe(corpus, 300), _byte_level_bpe(corpus, 2000)
    for text in held_out:
        pieces = estimate.count(text)
        # BPE merges never cross pieces: any such tokenizer gives at least one token per piece
        assert pieces <= len(small.encode(text).ids)
        assert pieces <= len(large.encode(text).ids) <= 1.1 * pieces
    # a small vocabulary splits words: the estimate is then well below (the stated lower bound)
    assert sum(estimate.count(t) for t in held_out) < 0.8 * sum(len(small.encode(t).ids) for t in held_out)


def test_a_tokenizer_that_cannot_load_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="cannot load tokenizer") as info:
        TokenCounter(str(tmp_path / "no-such-tokenizer"))
    assert "estimate" in info.value.hint


# --------------------------------------------------------------------------- a synthetic dataset

SYSTEM = "You plan the next step."  # 6 pieces
A_USER = records.user_content("Instruction: put the apple in the sink", 2)  # 9 pieces without tags
POSE_USER = records.user_content("Which way do you face", 2)  # \n\n|Which| way| do| you| face: 6
VIEW, MAP = (320, 240), (630, 480)  # 101 and 376 image tokens


def _sample(part, i, stream, type_, messages, images, label=None) -> records.Sample:
    episode = f"{part}-0000"
    return records.Sample(
        id=f"{episode}/t{i:04d}/{type_}", stream=stream, type=type_, episode_id=episode, scene_id="s",
        task_type="pick_and_place_simple", step=i, subgoal_index=0,
        images=[f"{records.IMAGES_DIR}/{episode}/{name}.png" for name in images],
        messages=messages, label=label,
    )  # fmt: skip


def _action(part, i, kind, k):
    # assistant "Decision:" + k x " x": Decision|:| x ... -> 2 + k pieces; text = 6 + 9 + 2 + k
    messages = [
        {"role": "system", "content": SYSTEM},
        {"role": "user", "content": A_USER},
        {"role": "assistant", "content": "Decision:" + " x" * k},
    ]
    return _sample(part, i, "A", "action", messages, ["view", "map"], {"kind": kind})


def _pose(part, i):
    messages = [{"role": "user", "content": POSE_USER}, {"role": "assistant", "content": "north"}]  # 6 + 1
    return _sample(part, i, "B", "pose", messages, ["view", "map"])


def _breakdown(part, i):
    messages = [{"role": "user", "content": "Split the task"}, {"role": "assistant", "content": "1. go\n2. take"}]
    return _sample(part, i, "B", "breakdown", messages, [])  # 3 + 7 pieces, no image


PARTS = {
    "train": [
        _action("train", 1, "marker", 1),
        _action("train", 2, "marker", 2),
        _action("train", 3, "base_action", 3),
        _action("train", 4, "stop", 4),
        _pose("train", 5),
        _pose("train", 6),
        _breakdown("train", 7),
    ],
    "heldout": [_action("heldout", 1, "interaction", 5), _action("heldout", 2, "marker", 10), _pose("heldout", 3)],
}
MANIFEST = {
    "format": "step-cot/1",
    "counts": {"train": {"A/action": 4, "B/pose": 2, "B/breakdown": 1}, "heldout": {"A/action": 2, "B/pose": 1}},
    "candidates": {"A/action": 10, "B/pose": 3, "B/breakdown": 1},
    "rejections": {"consistency": 2, "judge/wrong_visible": 1, "judge/wrong_direction": 1},
    "labels": {"train": {"marker": 2, "base_action": 1, "stop": 1}, "heldout": {"interaction": 1, "marker": 1}},
    "episodes": {"train": 1, "heldout": 1, "failed": 0},
    "image_sizes": {"view": list(VIEW), "map": list(MAP)},
}


def _write_dataset(root, manifest=MANIFEST):
    for part, samples in PARTS.items():
        folder = root / records.IMAGES_DIR / f"{part}-0000"
        folder.mkdir(parents=True)
        Image.new("RGB", VIEW, "gray").save(folder / "view.png")
        Image.new("RGB", MAP, "white").save(folder / "map.png")
        shard = root / records.DATA_DIR / f"{part}-0-of-1.jsonl"
        shard.parent.mkdir(exist_ok=True)
        shard.write_text("".join(s.to_json() + "\n" for s in samples), encoding="utf-8")
    (root / records.MANIFEST_FILE).write_text(json.dumps(manifest), encoding="utf-8")
    return root


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return _write_dataset(tmp_path_factory.mktemp("dataset"))


@pytest.fixture(scope="module")
def stats(dataset):
    return compute_stats(dataset)


def test_counts_and_shares(stats):
    rows = {t.key: (t.train, t.heldout, t.candidates) for t in stats.tasks}
    assert rows == {"A/action": (4, 2, 10), "B/pose": (2, 1, 3), "B/breakdown": (1, 0, 1)}
    assert [t.key for t in stats.tasks] == ["A/action", "B/pose", "B/breakdown"]  # Tab. 1's order
    assert stats.total == 10 and stats.part_total("train") == 7 and stats.part_total("heldout") == 3
    assert [stats.share(t) for t in stats.tasks] == pytest.approx([0.6, 0.3, 0.1])
    assert stats.warnings == ()


def test_rejection_rates_are_of_stream_a_candidates(stats):
    assert stats.stream_a_candidates == 10
    assert [(r.reason, r.count) for r in stats.rejections] == [
        ("consistency", 2), ("judge/wrong_direction", 1), ("judge/wrong_visible", 1)
    ]  # fmt: skip
    assert [r.rate for r in stats.rejections] == pytest.approx([0.2, 0.1, 0.1])
    assert stats.rejected == 4


def test_label_distribution(stats):
    assert stats.labels == {
        "train": {"marker": 2, "base_action": 1, "stop": 1},
        "heldout": {"interaction": 1, "marker": 1},
    }
    shares = {kind: stats.label_share(kind) for kind in stats.label_kinds}
    assert shares == pytest.approx({"marker": 0.5, "base_action": 1 / 6, "interaction": 1 / 6, "navigate": 0, "stop": 1 / 6})


def test_tokens_per_sample(stats):
    action, pose, breakdown = stats.tasks
    # Stream A: text 17 + k for k = 1, 2, 3, 4, 5, 10; images 101 + 376 = 477
    assert action.text_tokens.mean == pytest.approx((18 + 19 + 20 + 21 + 22 + 27) / 6)
    assert action.image_tokens.mean == 477
    t = action.tokens
    assert (t.n, t.p50, t.p95, t.max) == (6, 497, 504, 504)  # nearest rank: 3rd and 6th of 6
    assert t.mean == pytest.approx(2989 / 6)
    assert (pose.tokens.mean, pose.tokens.p50, pose.tokens.max) == (484, 484, 484)  # 7 + 477
    assert (breakdown.tokens.mean, breakdown.image_tokens.max) == (10, 0)
    assert not stats.tokens_exact


def test_report_markdown_and_chart(stats, tmp_path):
    md, png = write_report(stats, tmp_path / "report")
    text = md.read_text(encoding="utf-8")
    assert "| Stream | Task | Samples (train/held-out) | share | tokens/sample (≈) | paper (Tab. 1) | paper share |" in text
    for row in [
        "| A | Action-Grounded Trace (`action`) | 4 / 2 (6) | 60.0 % | ≈ 498 | 229,544 | 54.6 % |",
        "| B | Pose Estimation (`pose`) | 2 / 1 (3) | 30.0 % | ≈ 484 | 45,623 | 10.9 % |",
        "| B | Task Breakdown (`breakdown`) | 1 / 0 (1) | 10.0 % | ≈ 10 | 45,321 | 10.8 % |",
        "| B | Relative Direction (`direction`) | 0 / 0 (0) | — | — | 18,172 | 4.3 % |",
        "| | **Total** | 7 / 3 (10) | 100.0 % | ≈ 445 | 420,281 | 100.0 % |",
        "| A | Action-Grounded Trace | 6 | ≈ 498.2 | ≈ 497 | ≈ 504 | ≈ 504 | ≈ 21.2 | 477.0 |",
        "| `consistency` | 2 | 20.0 % |",
        "| `judge/wrong_visible` | 1 | 10.0 % |",
        "| **all rejections** | 4 | 40.0 % |",
        "| **kept** | 6 | 60.0 % |",
        "| `marker` | 2 | 1 | 3 | 50.0 % |",
        "| `interaction` | 0 | 1 | 1 | 16.7 % |",
        "| `stop` | 1 | 0 | 1 | 16.7 % |",
    ]:
        assert row in text, row
    assert "Warnings" not in text
    order = [text.index(f"(`{type_}`)") for type_ in ("action", "pose", "direction", "semantic", "topology", "breakdown")]
    assert order == sorted(order)  # Tab. 1's rows in its order
    assert png.stat().st_size < 200_000
    with Image.open(png) as img:
        assert img.format == "PNG" and img.size == (900, 342)
        img.verify()


def test_paper_counts_add_up_to_its_total():
    assert PAPER_TOTAL == 420_281


def test_manifest_disagreeing_with_the_shards_is_reported(tmp_path):
    manifest = json.loads(json.dumps(MANIFEST))
    manifest["counts"]["train"]["A/action"] = 5
    manifest["labels"]["heldout"]["stop"] = 1
    manifest["image_sizes"]["map"] = [640, 480]
    stats = compute_stats(_write_dataset(tmp_path, manifest))
    assert stats.warnings == (
        "images of size 630x480 found, not among manifest.image_sizes",
        "manifest counts.train['A/action'] = 5, but the shards hold 4",
        "manifest labels.heldout['stop'] = 1, but the shards hold 0",
    )
    assert "- manifest counts.train['A/action'] = 5, but the shards hold 4" in render_markdown(stats)


def test_missing_manifest_or_image_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="manifest.json: not found"):
        compute_stats(tmp_path)
    root = _write_dataset(tmp_path / "d")
    (root / records.IMAGES_DIR / "heldout-0000" / "map.png").unlink()
    with pytest.raises(UserError, match="sample heldout-0000/t0001/action: image images/heldout-0000/map.png"):
        compute_stats(root)


def test_an_exact_tokenizer_is_used_and_nothing_is_marked_estimated(dataset, tmp_path):
    from transformers import PreTrainedTokenizerFast

    texts = [m["content"] for samples in PARTS.values() for s in samples for m in s.messages]
    bpe = _byte_level_bpe(texts, 300)
    PreTrainedTokenizerFast(tokenizer_object=bpe).save_pretrained(tmp_path / "tok")
    stats = compute_stats(dataset, tokenizer=str(tmp_path / "tok"))
    assert stats.tokens_exact and stats.tokens_label == f"tokenizer {tmp_path / 'tok'}"
    expected = [
        sum(len(bpe.encode(m["content"].replace(records.IMAGE_TAG, "")).ids) for m in s.messages)
        for part in records.PARTS
        for s in PARTS[part]
        if s.type == "pose"
    ]
    assert stats.tasks[1].text_tokens.mean == pytest.approx(sum(expected) / len(expected))
    assert "≈" not in render_markdown(stats)


def test_a_dataset_without_shards_still_reports(tmp_path):
    (tmp_path / records.MANIFEST_FILE).write_text(json.dumps({"format": "step-cot/1"}), encoding="utf-8")
    stats = compute_stats(tmp_path)
    assert stats.total == 0 and stats.tasks == () and stats.stream_a_candidates is None
    assert stats.warnings == ("no canonical shards under data/: no samples counted",)
    md, png = write_report(stats, tmp_path / "report")
    assert "| | **Total** | 0 / 0 (0) | — |" in md.read_text(encoding="utf-8") and png.exists()
