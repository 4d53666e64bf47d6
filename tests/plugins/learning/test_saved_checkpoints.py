"""What ``step-train`` saves loads in other tools: the stock processor class through
``AutoProcessor``, a STEP model through transformers' Auto classes, and a fine-tuned stock
Qwen2.5-VL in stock transformers with no code of ours."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from step_plugins.learning.train_cli import main

from .test_train_trainer import RECIPE, build_dataset

QUICK = ["-q", "max_steps=1", "global_batch=4", "batch_size=4", "checkpoint_every=1", "eval.every=1",
         "eval.generate=0", "eval.samples=4"]

#: Run in a fresh interpreter: stock transformers only, none of our modules imported.
STOCK_LOAD = """
import json, sys
from transformers import AutoConfig, AutoImageProcessor, AutoModelForImageTextToText, AutoTokenizer
folder = sys.argv[1]
config = AutoConfig.from_pretrained(folder)
model = AutoModelForImageTextToText.from_pretrained(folder)
tokenizer = AutoTokenizer.from_pretrained(folder)
image_processor = AutoImageProcessor.from_pretrained(folder)
ours = sorted(name for name in sys.modules if name.startswith(("step_plugins", "step_framework")))
print(json.dumps({"model_type": config.model_type, "model": type(model).__name__, "ours": ours,
                  "image_processor": type(image_processor).__name__, "vocab": len(tokenizer)}))
"""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return build_dataset(tmp_path_factory.mktemp("saved") / "dataset", train=8, heldout=4)


def _train(model: Path, dataset: Path, out: Path, *extra: str) -> Path:
    assert main([str(RECIPE), f"model={model}", f"data.datasets=[{dataset}]", f"out_dir={out}", *QUICK, *extra]) == 0
    return out / "model"


def assert_auto_processor_builds_the_stock_processor(folder: Path) -> None:
    """AutoProcessor picks the stock class. Where torchvision is missing (here) the stock processor
    stops at its video half; that failure names torchvision, and nothing falls back to a tokenizer."""
    from transformers import AutoProcessor, Qwen2_5_VLProcessor
    from transformers.models.auto.processing_auto import processor_class_from_name

    config = json.loads((folder / "processor_config.json").read_text())
    assert processor_class_from_name(config["processor_class"]) is Qwen2_5_VLProcessor
    assert json.loads((folder / "tokenizer_config.json").read_text())["processor_class"] == "Qwen2_5_VLProcessor"
    assert config["video_processor"]["video_processor_type"] == "Qwen2VLVideoProcessor"
    if importlib.util.find_spec("torchvision") is not None:
        assert type(AutoProcessor.from_pretrained(folder)) is Qwen2_5_VLProcessor
        return
    with pytest.raises(ImportError, match="(?i)torchvision"):
        AutoProcessor.from_pretrained(folder)


@pytest.mark.parametrize("policy", ["frozen_llm", "lora"])
def test_a_fine_tuned_stock_checkpoint_loads_in_stock_transformers(tiny_base, dataset, tmp_path, policy):
    saved = _train(tiny_base, dataset, tmp_path / "run", f"freeze.policy={policy}", "lora.r=2")
    done = subprocess.run([sys.executable, "-c", STOCK_LOAD, str(saved)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    assert loaded["model_type"] == "qwen2_5_vl" and loaded["model"] == "Qwen2_5_VLForConditionalGeneration"
    assert loaded["ours"] == [] and loaded["image_processor"].startswith("Qwen2VLImageProcessor")
    assert not list(saved.glob("adapter_*")), "LoRA must be merged into the saved weights"
    assert_auto_processor_builds_the_stock_processor(saved)


def test_a_trained_step_checkpoint_loads_through_the_auto_classes(tiny_step, dataset, tmp_path):
    import torch
    from transformers import AutoConfig, AutoModel, AutoModelForImageTextToText

    from step_plugins.step_model.model import StepQwenVLConfig, StepQwenVLForConditionalGeneration, StepQwenVLModel

    saved = _train(tiny_step, dataset, tmp_path / "run")
    assert type(AutoConfig.from_pretrained(saved)) is StepQwenVLConfig
    model = AutoModelForImageTextToText.from_pretrained(saved)
    assert type(model) is StepQwenVLForConditionalGeneration
    direct = StepQwenVLForConditionalGeneration.from_pretrained(saved)
    for (name, a), (_, b) in zip(model.state_dict().items(), direct.state_dict().items()):
        assert torch.equal(a, b), name
    assert type(AutoModel.from_pretrained(saved)) is StepQwenVLModel
    assert_auto_processor_builds_the_stock_processor(saved)


def test_step_model_init_writes_the_stock_processor_class(tiny_step):
    assert_auto_processor_builds_the_stock_processor(tiny_step)
