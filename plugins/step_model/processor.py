"""The image-only Qwen2.5-VL processor, saved under the stock class name.

:class:`ImageOnlyQwenVLProcessor` is the stock ``Qwen2_5_VLProcessor`` without its video half
(the video processor needs torchvision, which does not install beside the CPU torch here).
Whatever it saves names the *stock* class, ``Qwen2_5_VLProcessor``, and carries the stock
video processor's settings, so that ``AutoProcessor`` in any other tool (LLaMA-Factory,
ms-swift, vLLM) builds the full stock processor from the folder: a class name that stock
transformers does not know makes ``AutoProcessor`` fall back to the bare tokenizer.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from transformers.models.qwen2_5_vl.processing_qwen2_5_vl import Qwen2_5_VLProcessor

PROCESSOR_CONFIG = "processor_config.json"
TOKENIZER_CONFIG = "tokenizer_config.json"
#: The class a saved processor names: the one stock ``AutoProcessor`` builds.
STOCK_PROCESSOR_CLASS = Qwen2_5_VLProcessor.__name__
#: The video processor a stock Qwen2.5-VL processor pairs with its image processor.
STOCK_VIDEO_PROCESSOR_TYPE = "Qwen2VLVideoProcessor"
#: Image-processor settings the video processor shares (the same patch grid and normalisation).
SHARED_VISION_KEYS = ("patch_size", "temporal_patch_size", "merge_size", "image_mean", "image_std",
                      "do_rescale", "rescale_factor", "do_normalize", "do_convert_rgb")


class ImageOnlyQwenVLProcessor(Qwen2_5_VLProcessor):
    """``Qwen2_5_VLProcessor`` with an image processor and a tokenizer only (no video)."""

    def __init__(self, image_processor: Any = None, tokenizer: Any = None, chat_template: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__(image_processor, tokenizer, None, chat_template=chat_template, **kwargs)

    def save_pretrained(self, save_directory: str | Path, *args: Any, **kwargs: Any) -> Any:
        """Save as the stock processor would: stock class name, with a video processor config."""
        result = super().save_pretrained(save_directory, *args, **kwargs)
        folder = Path(save_directory)
        _rewrite(folder / PROCESSOR_CONFIG, self._stock_fields)
        _rewrite(folder / TOKENIZER_CONFIG, _name_stock_class)
        return result

    def _stock_fields(self, config: dict[str, Any]) -> dict[str, Any]:
        config = _name_stock_class(config)
        config.setdefault("video_processor", stock_video_config(config.get("image_processor") or {}))
        return config


def stock_video_config(image_config: dict[str, Any]) -> dict[str, Any]:
    """The stock video processor's config for a folder whose image processor is ``image_config``."""
    shared = {k: image_config[k] for k in SHARED_VISION_KEYS if k in image_config}
    return {"video_processor_type": STOCK_VIDEO_PROCESSOR_TYPE, **shared}


def _name_stock_class(config: dict[str, Any]) -> dict[str, Any]:
    if "processor_class" in config:
        config["processor_class"] = STOCK_PROCESSOR_CLASS
    return config


def _rewrite(path: Path, change: Any) -> None:
    if not path.is_file():
        return
    config = json.loads(path.read_text(encoding="utf-8"))
    path.write_text(json.dumps(change(config), indent=2, sort_keys=True) + "\n", encoding="utf-8")
