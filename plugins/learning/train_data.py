"""The samples ``step-train`` reads: a recipe's dataset parts, encoded on demand for the model."""

from __future__ import annotations

import inspect
from pathlib import Path
from types import ModuleType
from typing import Any

import torch

from step_framework.errors import UserError
from step_framework.folder_lock import check_not_written

from .encode import IGNORE_INDEX, IMAGE_KEYS
from .train_params import TrainRecipe


def read_parts(recipe: TrainRecipe, part: str) -> list[tuple[Path, Any]]:
    """(dataset folder, sample) of ``part`` over the recipe's datasets and streams, in order."""
    from step_plugins.data.records import DATA_DIR, read_samples, shard_paths

    found = []
    for name in recipe.data.datasets:
        folder = Path(name)
        check_not_written(folder, "data.datasets")
        if not (folder / DATA_DIR).is_dir() or not shard_paths(folder, part) and not shard_paths(folder):
            raise UserError(f"data.datasets: {folder} is not a dataset folder (no {DATA_DIR}/*.jsonl shards)",
                            hint="name folders made by `step-data RECIPE.yaml`")
        found += [(folder, s) for s in read_samples(folder, part) if s.stream in recipe.data.streams]
    return found


class Encoded(torch.utils.data.Dataset):
    """Samples encoded on demand (in DataLoader workers when ``data.num_workers`` > 0)."""

    def __init__(self, samples: list[tuple[Path, Any]], encoder: ModuleType, processor: Any, model_config: Any,
                 max_tokens: int | None) -> None:
        self.samples, self.encoder, self.processor, self.model_config = samples, encoder, processor, model_config
        self.max_tokens = max_tokens

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        folder, sample = self.samples[index]
        encoded = self.encoder.encode_sample(sample, folder, self.processor, self.model_config)
        length = encoded["input_ids"].shape[-1]
        # token rows (input ids, masks, labels, token types) as 1-D rows; image tensors as they are
        encoded = {k: (v.reshape(-1) if k not in IMAGE_KEYS and v.shape[-1] == length else v) for k, v in encoded.items()}
        if self.max_tokens and encoded["input_ids"].shape[0] > self.max_tokens:
            supervised = (encoded["labels"] != IGNORE_INDEX).nonzero()
            if supervised.numel() == 0 or int(supervised[0]) >= self.max_tokens:
                raise UserError(f"sample {sample.id}: its prompt alone exceeds data.max_tokens={self.max_tokens}",
                                hint="raise data.max_tokens (images cannot be cut)")
            encoded = {k: (v[: self.max_tokens] if k not in IMAGE_KEYS else v) for k, v in encoded.items()}
        return encoded


def collate_fn(encoder: ModuleType, pad_token_id: int) -> Any:
    """The encoder's ``collate``, given the tokenizer's pad id when it takes one."""
    collate = encoder.collate
    if "pad_token_id" in inspect.signature(collate).parameters:
        return lambda items: collate(items, pad_token_id=pad_token_id)
    return collate
