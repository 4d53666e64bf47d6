"""step-train on a tiny Qwen2.5-VL and a synthetic dataset of canonical samples: the loss falls,
only trained parameters change, resume is exact, and two gloo processes match one."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from step_plugins.data.records import Sample, user_content
from step_plugins.learning import encode
from step_plugins.learning.train_cli import main
from step_plugins.learning.train_freeze import LLM, PROJECTOR, VISION, group_of
from step_plugins.step_model.tiny import build_tiny_qwen_vl

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "train" / "tiny.yaml"
ANSWERS = ["Marker 3", "forward", "left", "stop", "pickup Apple", "open Fridge", "Marker 1", "right"]
SYSTEM = "You plan. Decision: one action."


def _sample(part: str, i: int, folder: Path, rng: np.random.Generator) -> Sample:
    answer = ANSWERS[i % len(ANSWERS)]
    images = []
    for kind in ("view", "map"):
        ref = f"images/{part}-{i:03d}-{kind}.png"
        pixels = rng.integers(0, 255, (56, 56, 3), dtype=np.uint8)
        pixels[..., i % 3] = 30 * (i % len(ANSWERS))  # the answer shows in the image too
        Image.fromarray(pixels).save(folder / ref)
        images.append(ref)
    kinds = {"Marker": "marker", "stop": "stop", "pickup": "interaction", "open": "interaction"}
    first = answer.split()[0]
    label = {"kind": kinds.get(first, "base_action")}
    if first == "Marker":
        label["marker_id"] = int(answer.split()[1])
    elif first in ("pickup", "open"):
        label.update(action={"pickup": "PickupObject", "open": "OpenObject"}[first], target=answer.split()[1])
    else:
        label["action"] = {"forward": "MoveAhead", "left": "RotateLeft", "right": "RotateRight"}.get(first)
    stream_a = i % 4 != 3
    text = f"Instruction: subgoal {i % len(ANSWERS)} Holding nothing. What is your next action?"
    messages = ([{"role": "system", "content": SYSTEM}] if stream_a else []) + [
        {"role": "user", "content": user_content(text, 2)},
        {"role": "assistant", "content": f"Thought: the Apple near Marker {i % 5}.\nDecision: {answer}"},
    ]
    return Sample(id=f"{part}-{i}", stream="A" if stream_a else "B", type="action" if stream_a else "pose",
                  episode_id=f"{part}-{i // 8}", scene_id="s", task_type="pick", step=i, subgoal_index=0,
                  images=images, messages=messages, label=label if stream_a else None)


def build_dataset(folder: Path, train: int = 32, heldout: int = 8) -> Path:
    rng = np.random.default_rng(0)
    (folder / "images").mkdir(parents=True)
    (folder / "data").mkdir()
    for part, n in (("train", train), ("heldout", heldout)):
        lines = [_sample(part, i, folder, rng).to_json() for i in range(n)]
        (folder / "data" / f"{part}-00000-of-00001.jsonl").write_text("\n".join(lines) + "\n")
    (folder / "manifest.json").write_text("{}")
    return folder


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    return build_tiny_qwen_vl(root / "tiny"), build_dataset(root / "dataset"), root


def _args(assets, out: Path, *extra: str) -> list[str]:
    model, dataset, _ = assets
    return [str(RECIPE), f"model={model}", f"data.datasets=[{dataset}]", f"out_dir={out}", "-q", *extra]


def _losses(out: Path) -> list[float]:
    lines = [json.loads(x) for x in (out / "train.jsonl").read_text().splitlines()]
    return [x["loss"] for x in lines if x["kind"] == "train"]


def test_encoder_labels_only_the_assistant_turn(assets):
    from step_plugins.data.records import read_samples
    from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor

    model, dataset, _ = assets
    processor = ImageOnlyQwenVLProcessor.from_pretrained(model)
    samples = list(read_samples(dataset, "train"))[:2]
    encoded = [encode.encode_sample(s, dataset, processor, None) for s in samples]
    for sample, e in zip(samples, encoded):
        supervised = processor.tokenizer.decode(e["input_ids"][e["labels"] != -100])
        assert supervised == sample.turn("assistant") + "<|im_end|>"
        assert e["image_grid_thw"].shape == (2, 3)
    batch = encode.collate(encoded, pad_token_id=processor.tokenizer.pad_token_id)
    assert batch["input_ids"].shape[0] == 2 and batch["pixel_values"].shape[0] == sum(
        e["pixel_values"].shape[0] for e in encoded)
    short = min(range(2), key=lambda i: encoded[i]["input_ids"].shape[-1])
    length = encoded[short]["input_ids"].shape[-1]
    assert (batch["labels"][short, length:] == -100).all() and (batch["attention_mask"][short, length:] == 0).all()


def test_loss_falls_until_32_samples_are_fitted_and_only_trained_weights_change(assets):
    from safetensors.torch import load_file

    model, _, root = assets
    out = root / "fit"
    began = time.perf_counter()
    code = main(_args(assets, out, "epochs=6", "global_batch=8", "batch_size=8", "optimizer.lr=4e-3",
                            "schedule.min_lr_ratio=1.0", "checkpoint_every=12", "eval.every=12", "eval.generate=2",
                            "eval.samples=8"))
    seconds = time.perf_counter() - began
    assert code == 0
    losses = _losses(out)
    assert len(losses) == 24, losses
    assert losses[-1] < 0.25 * losses[0], (losses[0], losses[-1])
    before = load_file(model / "model.safetensors")
    after = load_file(out / "model" / "model.safetensors")
    assert set(before) == set(after)
    for name, value in before.items():
        group = group_of(name)
        changed = not torch.equal(value, after[name])
        if group == VISION:
            assert not changed, f"frozen {name} changed"
        elif group in (LLM, PROJECTOR) and name.endswith("weight") and "norm" not in name:
            assert changed, f"trained {name} did not change"
    lines = [json.loads(x) for x in (out / "train.jsonl").read_text().splitlines()]
    evals = [x for x in lines if x["kind"] == "eval"]
    assert evals and evals[-1]["loss"] is not None and evals[-1]["generated"] == 2
    assert all(x["tokens_per_s"] > 0 for x in lines if x["kind"] == "train")
    assert (out / "loss.png").stat().st_size > 1000
    assert (out / "recipe.yaml").exists() and (out / "provenance.json").exists()
    print(f"fit: 24 steps in {seconds:.1f} s, loss {losses[0]:.3f} -> {losses[-1]:.3f}")


def test_only_trainable_parameters_get_gradients(assets):
    from step_plugins.data.records import read_samples
    from step_plugins.learning.train_loss import summed_loss
    from step_plugins.learning.train_freeze import apply_freeze
    from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor
    from transformers import Qwen2_5_VLForConditionalGeneration

    model_dir, dataset, _ = assets
    processor = ImageOnlyQwenVLProcessor.from_pretrained(model_dir)
    samples = list(read_samples(dataset, "train"))[:2]
    batch = encode.collate([encode.encode_sample(s, dataset, processor, None) for s in samples])
    for policy, trained in (("paper", {LLM, PROJECTOR}), ("frozen_llm", {PROJECTOR}), ("lora", {PROJECTOR, "LoRA adapters"})):
        from step_plugins.learning.train_params import LoraConfig

        model = apply_freeze(Qwen2_5_VLForConditionalGeneration.from_pretrained(model_dir), policy, LoraConfig(r=2))
        loss, _ = summed_loss(model, batch, None, torch.device("cpu"))
        loss.backward()
        for name, param in model.named_parameters():
            should = group_of(name) in trained
            assert param.requires_grad == should, (policy, name)
            assert (param.grad is not None) == should, (policy, name)


def test_exact_resume_after_a_stop_and_after_a_kill(assets):
    _, _, root = assets
    common = ("max_steps=4", "global_batch=4", "batch_size=4", "checkpoint_every=1", "eval.every=null",
              "eval.generate=0", "eval.samples=2", "save_model=false")
    straight, stopped = root / "straight", root / "stopped"
    assert main(_args(assets, straight, *common)) == 0
    assert main(_args(assets, stopped, *common, "--stop-after", "3")) == 130
    assert len(_losses(stopped)) == 3
    # a kill after step 3's log line but before its checkpoint: resume goes back to step 2's
    import shutil

    shutil.rmtree(stopped / "checkpoints" / "step-000003")
    assert main(_args(assets, stopped, *common, "--resume")) == 0
    a, b = _losses(straight), _losses(stopped)
    assert len(a) == len(b) == 4
    assert np.allclose(a, b, rtol=0, atol=1e-6), (a, b)
    # a finished run resumes to nothing new; a second start without --resume is refused
    assert main(_args(assets, stopped, *common, "--resume")) == 0
    assert main(_args(assets, stopped, *common)) == 2


def test_two_gloo_processes_match_one(assets):
    """torchrun --nproc_per_node=2 (DDP on gloo) against one process, same global batch of 4:
    per-step losses agree within 1e-4 relative (only float summation order differs)."""
    _, _, root = assets
    common = ("max_steps=4", "global_batch=4", "batch_size=1", "checkpoint_every=null", "eval.every=null",
              "eval.generate=0", "eval.samples=4", "save_model=false")
    one, two = root / "one", root / "two"
    assert main(_args(assets, one, *common)) == 0
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    began = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
         "-m", "step_plugins.learning.train_cli", *_args(assets, two, *common)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-4000:]
    a, b = _losses(one), _losses(two)
    assert len(a) == len(b) == 4
    assert np.allclose(a, b, rtol=1e-4, atol=0), (a, b)
    print(f"torchrun 2 processes: {time.perf_counter() - began:.1f} s; losses {a} vs {b}")
    prov = json.loads((two / "provenance.json").read_text())
    assert prov["command"][0] == "step-train"


def test_a_step_checkpoint_trains_its_map_projector_and_boundary_tokens_not_its_map_encoder(assets, tmp_path):
    """step-train on a STEP checkpoint: the map goes through the map stream; the paper's policy
    keeps both encoders bit-identical and trains the map projector and the boundary tokens."""
    from safetensors.torch import load_file

    from step_plugins.step_model.tiny import build_tiny_step

    _, dataset, _ = assets
    step_model = build_tiny_step(tmp_path / "tiny-step")
    out = tmp_path / "run"
    code = main([str(RECIPE), f"model={step_model}", f"data.datasets=[{dataset}]", f"out_dir={out}", "-q",
                 "max_steps=3", "global_batch=4", "batch_size=4", "optimizer.lr=4e-3", "checkpoint_every=3",
                 "eval.every=3", "eval.generate=0", "eval.samples=4"])
    assert code == 0
    assert len(_losses(out)) == 3
    before = load_file(step_model / "model.safetensors")
    after = load_file(out / "model" / "model.safetensors")
    changed = {name for name in before if not torch.equal(before[name], after[name])}
    map_encoder = {n for n in before if "map_visual" in n and "merger" not in n}
    map_projector = {n for n in before if "map_visual.merger" in n and n.endswith("weight") and "norm" not in n}
    assert map_encoder and not (map_encoder & changed)
    assert map_projector and map_projector <= changed
    assert any("step_boundary" in n for n in changed)


def test_a_trained_tiny_checkpoint_runs_an_episode_through_step_run(assets, tmp_path):
    """The trainer's saved model is a checkpoint the qwen_vl planner loads: one real SAPIEN
    episode of the full recipe runs with it (a random tiny model: its answers are noise)."""
    from step_framework.runner import run_file

    out = tmp_path / "train"
    code = main(_args(assets, out, "max_steps=2", "global_batch=4", "batch_size=4", "checkpoint_every=2",
                      "eval.every=2", "eval.generate=0", "eval.samples=4"))
    assert code == 0 and (out / "model" / "config.json").exists()
    run = tmp_path / "run"
    outcome = run_file(ROOT / "recipes" / "full.yaml", [
        "environment.params.split=custom", "environment.params.seed_start=4242", "environment.params.episodes=1",
        "environment.params.rooms_max=2", "environment.params.task_types=[objectnav]",
        f"environment.params.episodes_dir={tmp_path / 'episodes'}", "run.episodes=1", "run.max_steps=12",
        f"planner={{type: qwen_vl, params: {{model: {out / 'model'}, device: cpu, generation: {{max_new_tokens: 8}}}}}}",
        f"run.out_dir={run}"], show_progress=False)
    [result] = outcome.results
    assert result.error is None, result.error
    assert result.planner_calls > 0 and result.tokens_out > 0
