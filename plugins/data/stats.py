"""The statistics of a STEP-CoT dataset folder, shaped like the paper's Tab. 1 (``step-data report``).

:func:`compute_stats` reads a dataset folder (see :mod:`step_plugins.data.records`): sample counts
per stream and task come from the canonical shards (``data/*.jsonl``), candidate and rejection
counts from ``manifest.json``; counts the manifest also states are checked against the shards and
any difference is reported as a warning. :func:`write_report` writes ``stats.md`` and
``stats.png``.

Tokens per sample are text tokens plus image tokens:

* **Image tokens** (:func:`image_tokens`): what Qwen2.5-VL's processor puts in the prompt for one
  image. transformers' ``smart_resize`` rounds the image to multiples of 28 px (patch 14 x merge 2)
  within ``[min_pixels, max_pixels]``; each 28 x 28 cell is one ``<|image_pad|>`` token, and the chat
  template wraps the pads in ``<|vision_start|>`` ... ``<|vision_end|>``: 2 more tokens per image.
* **Text tokens** (:class:`TokenCounter`): every message's content with the ``<image>`` tags
  removed (the newline after a tag stays, as it does in the prompt), summed over the system, user
  and assistant turns. The chat template's own tokens (``<|im_start|>role\\n`` ... ``<|im_end|>\\n``,
  about 5 a turn, and the default system prompt it adds to a sample without one) are not counted.
  With a tokenizer the count is exact. Without one it is an estimate, always shown with "≈": the
  number of pieces Qwen2's pre-tokenizer (NFC, then the split regex of transformers'
  ``tokenization_qwen2.PRETOKENIZE_REGEX``) cuts the text into. Byte-level BPE never merges across
  pieces, so the estimate is a lower bound on Qwen2's token count; it is close for English prose,
  where the 151k-entry vocabulary holds nearly every word as one token, and low for rare words,
  long numbers (Qwen2 splits digits, so do the pieces) and non-Latin scripts.
"""

from __future__ import annotations

import unicodedata
from collections import Counter
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, get_args

from step_framework.errors import UserError
from step_framework.types import DecisionKind

from . import records

#: Qwen2.5-VL-7B-Instruct's image processor settings (its preprocessor_config.json).
MIN_PIXELS = 3136
MAX_PIXELS = 12845056
PATCH_SIZE = 14
MERGE_SIZE = 2
#: <|vision_start|> and <|vision_end|>, which the chat template puts around each image's pads.
VISION_WRAP_TOKENS = 2

ESTIMATE_MARK = "≈"


@dataclass(frozen=True)
class PaperTask:
    """One row of the paper's Tab. 1: a task and the number of samples the paper made of it."""

    stream: str
    type: str
    name: str
    size: int


#: The paper's Tab. 1 (Sec. 3.3), by the ``stream``/``type`` our samples carry. The paper lists
#: Task Breakdown under "Others"; our engine makes it in Stream B.
PAPER_TAB1: tuple[PaperTask, ...] = (
    PaperTask("A", "action", "Action-Grounded Trace", 229_544),
    PaperTask("B", "pose", "Pose Estimation", 45_623),
    PaperTask("B", "direction", "Relative Direction", 18_172),
    PaperTask("B", "semantic", "Semantic Perception", 9_069),
    PaperTask("B", "topology", "Topological Reasoning", 72_552),
    PaperTask("B", "breakdown", "Task Breakdown", 45_321),
)
PAPER_TOTAL = sum(task.size for task in PAPER_TAB1)
_PAPER = {f"{task.stream}/{task.type}": task for task in PAPER_TAB1}
STREAM_A_KEY = f"A/{records.STREAM_A_TYPE}"


# --------------------------------------------------------------------------- tokens


@lru_cache(maxsize=None)
def _smart_resize():
    try:  # transformers 5: the PIL backend's module needs no torchvision
        from transformers.models.qwen2_vl.image_processing_pil_qwen2_vl import smart_resize
    except ImportError:  # transformers 4
        from transformers.models.qwen2_vl.image_processing_qwen2_vl import smart_resize
    return smart_resize


@lru_cache(maxsize=None)
def image_tokens(
    width: int,
    height: int,
    min_pixels: int = MIN_PIXELS,
    max_pixels: int = MAX_PIXELS,
    patch: int = PATCH_SIZE,
    merge: int = MERGE_SIZE,
) -> int:
    """Tokens one ``width`` x ``height`` image takes in a Qwen2.5-VL prompt.

    transformers' ``smart_resize(height, width, factor=patch * merge, min_pixels, max_pixels)``
    gives the size the processor resizes to; each ``factor`` x ``factor`` cell of it is one
    ``<|image_pad|>`` token (``grid_thw.prod() // merge**2``), and 2 more are the
    ``<|vision_start|>``/``<|vision_end|>`` pair around them. 320 x 240 -> 9 x 11 + 2 = 101.
    """
    factor = patch * merge
    h, w = _smart_resize()(height, width, factor=factor, min_pixels=min_pixels, max_pixels=max_pixels)
    return (h // factor) * (w // factor) + VISION_WRAP_TOKENS


class TokenCounter:
    """Counts text tokens: with a tokenizer when given one, else the Qwen2 pre-token estimate.

    Args:
        tokenizer: a local folder or hub id that ``transformers.AutoTokenizer`` loads; None for the
            estimate (see the module docstring), which :attr:`exact` marks False.

    Raises:
        UserError: the tokenizer cannot be loaded.
    """

    def __init__(self, tokenizer: str | None = None) -> None:
        self.exact = tokenizer is not None
        self._system: dict[str, int] = {}
        if tokenizer is None:
            from tokenizers import Regex, pre_tokenizers
            from transformers.models.qwen2.tokenization_qwen2 import PRETOKENIZE_REGEX

            split = pre_tokenizers.Split(Regex(PRETOKENIZE_REGEX), behavior="isolated", invert=False)
            self.label = "Qwen2 pre-tokens, a lower bound on Qwen2.5-VL's BPE tokens"
            self._count = lambda text: len(split.pre_tokenize_str(unicodedata.normalize("NFC", text)))
            return
        from transformers import AutoTokenizer

        try:
            loaded = AutoTokenizer.from_pretrained(tokenizer)
        except Exception as exc:  # transformers raises OSError, ValueError, hub errors, ...
            raise UserError(
                f"cannot load tokenizer {tokenizer!r}: {type(exc).__name__}: {exc}",
                hint="give a folder with the tokenizer's files (tokenizer.json, tokenizer_config.json) "
                "or a hub id that is in the local cache; leave the tokenizer out for the ≈ estimate",
            ) from exc
        self.label = f"tokenizer {tokenizer}"
        self._count = lambda text: len(loaded.encode(text, add_special_tokens=False))

    def count(self, text: str) -> int:
        return self._count(text) if text else 0

    def sample_text_tokens(self, sample: records.Sample) -> int:
        """Text tokens of all of a sample's turns, ``<image>`` tags removed."""
        total = 0
        for message in sample.messages:
            text = message["content"].replace(records.IMAGE_TAG, "")
            if message["role"] != "system":
                total += self.count(text)
                continue
            if text not in self._system:  # the planner's one system prompt, in every Stream A sample
                self._system[text] = self.count(text)
            total += self._system[text]
        return total


# --------------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class Distribution:
    """Summary of per-sample values; percentiles are nearest-rank (a value that occurs)."""

    n: int = 0
    mean: float = 0.0
    p50: int = 0
    p95: int = 0
    max: int = 0

    @classmethod
    def of(cls, values: list[int]) -> Distribution:
        if not values:
            return cls()
        ordered = sorted(values)

        def rank(percent: int) -> int:  # the smallest value with at least percent % of values <= it
            return ordered[max(1, -(-percent * len(ordered) // 100)) - 1]

        return cls(len(ordered), sum(ordered) / len(ordered), rank(50), rank(95), ordered[-1])


@dataclass(frozen=True)
class TaskStats:
    """One stream/type: its samples in each part, its candidates and its tokens per sample."""

    stream: str
    type: str
    train: int
    heldout: int
    candidates: int | None
    tokens: Distribution
    text_tokens: Distribution
    image_tokens: Distribution

    @property
    def key(self) -> str:
        return f"{self.stream}/{self.type}"

    @property
    def total(self) -> int:
        return self.train + self.heldout

    @property
    def paper(self) -> PaperTask | None:
        return _PAPER.get(self.key)

    @property
    def name(self) -> str:
        return self.paper.name if self.paper else self.type


@dataclass(frozen=True)
class Rejection:
    """Stream A candidates one validation reason rejected; ``rate`` is of all Stream A candidates."""

    reason: str
    count: int
    rate: float | None


@dataclass(frozen=True)
class DatasetStats:
    dataset: Path
    tasks: tuple[TaskStats, ...]
    rejections: tuple[Rejection, ...]
    stream_a_candidates: int | None
    #: part -> Decision kind -> Stream A samples whose label has that kind
    labels: dict[str, dict[str, int]]
    episodes: dict[str, int]
    tokens_label: str
    tokens_exact: bool
    warnings: tuple[str, ...] = ()

    def part_total(self, part: str) -> int:
        return sum(getattr(task, part) for task in self.tasks)

    @property
    def total(self) -> int:
        return sum(task.total for task in self.tasks)

    @property
    def tokens_mean(self) -> float:
        """Tokens per sample over all samples."""
        return sum(task.tokens.mean * task.tokens.n for task in self.tasks) / self.total if self.total else 0.0

    def share(self, task: TaskStats) -> float:
        return task.total / self.total if self.total else 0.0

    def label_total(self, kind: str) -> int:
        return sum(counts.get(kind, 0) for counts in self.labels.values())

    def label_share(self, kind: str) -> float:
        total = sum(self.label_total(k) for k in self.label_kinds)
        return self.label_total(kind) / total if total else 0.0

    @property
    def label_kinds(self) -> list[str]:
        """The Decision kinds in their declared order, then any other kind found, sorted."""
        known = list(get_args(DecisionKind))
        seen = {kind for counts in self.labels.values() for kind in counts}
        return known + sorted(seen - set(known))

    @property
    def rejected(self) -> int:
        return sum(r.count for r in self.rejections)


def _task_order(key: str) -> tuple[int, str]:
    keys = list(_PAPER)
    return (keys.index(key), "") if key in keys else (len(keys), key)


def compute_stats(dataset: Path, tokenizer: str | None = None) -> DatasetStats:
    """The statistics of the dataset folder ``dataset`` (tokenizer: see :class:`TokenCounter`).

    Raises:
        UserError: no readable ``manifest.json``, or a sample's image is missing.
    """
    dataset = Path(dataset)
    manifest = _manifest(dataset)
    counter = TokenCounter(tokenizer)
    warnings: list[str] = []

    counts: dict[str, Counter[str]] = {part: Counter() for part in records.PARTS}
    labels: dict[str, Counter[str]] = {part: Counter() for part in records.PARTS}
    text: dict[str, list[int]] = {}
    image: dict[str, list[int]] = {}
    sizes: dict[str, tuple[int, int]] = {}
    for part in records.PARTS:
        for sample in records.read_samples(dataset, part):
            key = f"{sample.stream}/{sample.type}"
            counts[part][key] += 1
            if sample.type == records.STREAM_A_TYPE:
                kind = (sample.label or {}).get("kind")
                labels[part][str(kind)] += 1
            text.setdefault(key, []).append(counter.sample_text_tokens(sample))
            image.setdefault(key, []).append(
                sum(image_tokens(*_image_size(dataset, sample, rel, sizes)) for rel in sample.images)
            )
    if not records.shard_paths(dataset):
        warnings.append(f"no canonical shards under {records.DATA_DIR}/: no samples counted")
    warnings += _size_warnings(manifest, sizes)

    candidates = manifest.get("candidates", {})
    tasks = []
    for key in sorted(set(counts["train"]) | set(counts["heldout"]), key=_task_order):
        stream, _, type_ = key.partition("/")
        texts, images = text[key], image[key]
        tasks.append(
            TaskStats(
                stream=stream,
                type=type_,
                train=counts["train"][key],
                heldout=counts["heldout"][key],
                candidates=candidates.get(key),
                tokens=Distribution.of([t + i for t, i in zip(texts, images, strict=True)]),
                text_tokens=Distribution.of(texts),
                image_tokens=Distribution.of(images),
            )
        )

    for part in records.PARTS:
        warnings += _compare(f"counts.{part}", manifest.get("counts", {}).get(part), counts[part])
        warnings += _compare(f"labels.{part}", manifest.get("labels", {}).get(part), labels[part])

    a_candidates = candidates.get(STREAM_A_KEY)
    rejections = tuple(
        Rejection(reason, count, count / a_candidates if a_candidates else None)
        for reason, count in sorted(manifest.get("rejections", {}).items(), key=lambda item: (-item[1], item[0]))
    )
    return DatasetStats(
        dataset=dataset,
        tasks=tuple(tasks),
        rejections=rejections,
        stream_a_candidates=a_candidates,
        labels={part: dict(labels[part]) for part in records.PARTS},
        episodes=dict(manifest.get("episodes", {})),
        tokens_label=counter.label,
        tokens_exact=counter.exact,
        warnings=tuple(warnings),
    )


def _manifest(dataset: Path) -> dict[str, Any]:
    path = dataset / records.MANIFEST_FILE
    try:
        manifest = records.read_manifest(dataset)
    except FileNotFoundError:
        raise UserError(f"{path}: not found", hint="give a dataset folder that step-data wrote") from None
    except ValueError as exc:
        raise UserError(f"{path}: not valid JSON: {exc}") from None
    if not str(manifest.get("format", "")).startswith("step-cot/"):
        raise UserError(
            f"{path}: format is {manifest.get('format')!r}, not a STEP-CoT dataset manifest",
            hint="give a dataset folder that step-data wrote",
        )
    return manifest


def _image_size(dataset: Path, sample: records.Sample, rel: str, sizes: dict[str, tuple[int, int]]) -> tuple[int, int]:
    """(width, height) of one of a sample's images, from its file's header."""
    if rel not in sizes:
        from PIL import Image

        try:
            with Image.open(dataset / rel) as img:
                sizes[rel] = img.size
        except (OSError, ValueError) as exc:
            raise UserError(
                f"sample {sample.id}: image {rel}: {exc}", hint="the dataset folder is incomplete or damaged"
            ) from None
    return sizes[rel]


def _size_warnings(manifest: dict[str, Any], sizes: dict[str, tuple[int, int]]) -> list[str]:
    stated = {tuple(size) for size in manifest.get("image_sizes", {}).values()}
    if not stated:
        return []
    odd = sorted(set(sizes.values()) - stated)
    return [f"images of size {w}x{h} found, not among manifest.image_sizes" for w, h in odd]


def _compare(where: str, stated: dict[str, int] | None, counted: Counter[str]) -> list[str]:
    if stated is None:
        return []
    return [
        f"manifest {where}[{key!r}] = {stated.get(key, 0)}, but the shards hold {counted.get(key, 0)}"
        for key in sorted(set(stated) | set(counted))
        if stated.get(key, 0) != counted.get(key, 0)
    ]


# --------------------------------------------------------------------------- report

STATS_MD = "stats.md"
STATS_PNG = "stats.png"


def _n(value: int | None) -> str:
    return "—" if value is None else f"{value:,}"


def _pct(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.1f} %"


def write_report(stats: DatasetStats, out_dir: Path) -> tuple[Path, Path]:
    """Write ``stats.md`` and ``stats.png`` into ``out_dir`` (made if missing); return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    md, png = out_dir / STATS_MD, out_dir / STATS_PNG
    md.write_text(render_markdown(stats), encoding="utf-8")
    _plot(stats, png)
    return md, png


def render_markdown(stats: DatasetStats) -> str:
    """The report's Markdown (what :func:`write_report` writes to ``stats.md``)."""
    mark = "" if stats.tokens_exact else f"{ESTIMATE_MARK} "
    approx = "" if stats.tokens_exact else f" ({ESTIMATE_MARK})"
    ep = stats.episodes
    lines = [
        "# STEP-CoT dataset statistics",
        "",
        f"Dataset `{stats.dataset}`: {stats.total:,} samples "
        f"({stats.part_total('train'):,} train, {stats.part_total('heldout'):,} held-out) from "
        f"{_n(ep.get('train'))} train and {_n(ep.get('heldout'))} held-out episodes "
        f"({_n(ep.get('failed'))} failed).",
        "",
        "Tokens per sample = text + image tokens, as Qwen2.5-VL reads them.",
        f"Text: all turns' contents without the `<image>` tags, counted as {stats.tokens_label}"
        + ("." if stats.tokens_exact else f"; every number that includes them is marked {ESTIMATE_MARK}.")
        + " Chat-template tokens (`<|im_start|>role`, `<|im_end|>`, the default system prompt) are not counted.",
        f"Image: smart_resize to multiples of {PATCH_SIZE * MERGE_SIZE} px within [{MIN_PIXELS:,}, {MAX_PIXELS:,}] "
        f"pixels, one token per {PATCH_SIZE * MERGE_SIZE}x{PATCH_SIZE * MERGE_SIZE} cell, "
        f"+{VISION_WRAP_TOKENS} (`<|vision_start|>`, `<|vision_end|>`) per image.",
        "",
        "## Samples (the paper's Tab. 1)",
        "",
        f"| Stream | Task | Samples (train/held-out) | share | tokens/sample{approx} | paper (Tab. 1) | paper share |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    found = {task.key: task for task in stats.tasks}
    for key in [*_PAPER, *(key for key in found if key not in _PAPER)]:  # Tab. 1's rows, then any others
        task, paper = found.get(key), _PAPER.get(key)
        paper_cells = f"{_n(paper.size if paper else None)} | {_pct(paper.size / PAPER_TOTAL if paper else None)}"
        if task is None:
            lines.append(f"| {paper.stream} | {paper.name} (`{paper.type}`) | 0 / 0 (0) | — | — | {paper_cells} |")
            continue
        lines.append(
            f"| {task.stream} | {task.name} (`{task.type}`) | {task.train:,} / {task.heldout:,} ({task.total:,}) "
            f"| {_pct(stats.share(task))} | {mark}{task.tokens.mean:,.0f} | {paper_cells} |"
        )
    lines += [
        f"| | **Total** | {stats.part_total('train'):,} / {stats.part_total('heldout'):,} ({stats.total:,}) "
        f"| {_pct(1.0 if stats.total else None)} | {mark}{stats.tokens_mean:,.0f} | {PAPER_TOTAL:,} | 100.0 % |",
        "",
        "The paper does not split its counts into train and held-out (it trained on a random 80 %).",
        "",
        "## Tokens per sample",
        "",
        f"| Stream | Task | samples | mean | p50 | p95 | max | text mean{approx} "
        "| image mean |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for task in stats.tasks:
        t = task.tokens
        lines.append(
            f"| {task.stream} | {task.name} | {t.n:,} | {mark}{t.mean:,.1f} | {mark}{t.p50:,} | {mark}{t.p95:,} "
            f"| {mark}{t.max:,} | {mark}{task.text_tokens.mean:,.1f} | {task.image_tokens.mean:,.1f} |"
        )
    lines += ["", "p50 and p95 are nearest-rank percentiles.", ""]
    lines += _rejection_lines(stats)
    lines += _label_lines(stats)
    if stats.warnings:
        lines += ["## Warnings", "", *(f"- {w}" for w in stats.warnings), ""]
    return "\n".join(lines)


def _rejection_lines(stats: DatasetStats) -> list[str]:
    a = next((task for task in stats.tasks if task.key == STREAM_A_KEY), None)
    kept = a.total if a else 0
    cand = stats.stream_a_candidates
    lines = [
        "## Stream A validation",
        "",
        f"Rates are of the {_n(cand)} Stream A candidates (traces the teacher wrote before validation).",
        "",
        "| Reason | Rejected | rate |",
        "|---|---:|---:|",
    ]
    for r in stats.rejections:
        lines.append(f"| `{r.reason}` | {r.count:,} | {_pct(r.rate)} |")
    ratio = (lambda count: count / cand) if cand else (lambda count: None)
    lines += [
        f"| **all rejections** | {stats.rejected:,} | {_pct(ratio(stats.rejected))} |",
        f"| **kept** | {kept:,} | {_pct(ratio(kept))} |",
        "",
    ]
    return lines


def _label_lines(stats: DatasetStats) -> list[str]:
    lines = [
        "## Stream A labels (the decision each trace ends in)",
        "",
        "| Label | train | held-out | total | share |",
        "|---|---:|---:|---:|---:|",
    ]
    for kind in stats.label_kinds:
        lines.append(
            f"| `{kind}` | {stats.labels['train'].get(kind, 0):,} | {stats.labels['heldout'].get(kind, 0):,} "
            f"| {stats.label_total(kind):,} | {_pct(stats.label_share(kind))} |"
        )
    return [*lines, ""]


def _plot(stats: DatasetStats, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(10, 3.8), dpi=90, layout="constrained")
    left, right = fig.subplots(1, 2, width_ratios=(3, 2))
    names = [f"{task.stream}: {task.name}" for task in stats.tasks]
    train = [task.train for task in stats.tasks]
    held = [task.heldout for task in stats.tasks]
    left.barh(names, train, label="train", color="#4c72b0")
    left.barh(names, held, left=train, label="held-out", color="#dd8452")
    if stats.total:  # the paper's mix of tasks, scaled to this dataset's size
        mix = [stats.total * task.paper.size / PAPER_TOTAL if task.paper else float("nan") for task in stats.tasks]
        left.scatter(mix, names, marker="|", s=300, color="black", label="paper's mix", zorder=3)
    left.invert_yaxis()
    left.set_xlabel("samples")
    left.set_title("Samples per task")
    left.legend(loc="lower right", fontsize=8)

    kinds = [kind for kind in stats.label_kinds if stats.label_total(kind)] or stats.label_kinds
    ktrain = [stats.labels["train"].get(kind, 0) for kind in kinds]
    kheld = [stats.labels["heldout"].get(kind, 0) for kind in kinds]
    right.bar(kinds, ktrain, label="train", color="#4c72b0")
    right.bar(kinds, kheld, bottom=ktrain, label="held-out", color="#dd8452")
    right.yaxis.set_major_locator(MaxNLocator(integer=True))
    left.xaxis.set_major_locator(MaxNLocator(integer=True))
    right.set_ylabel("Stream A samples")
    right.set_title("Stream A labels")
    right.tick_params(axis="x", labelsize=8)
    fig.savefig(path, format="png")
