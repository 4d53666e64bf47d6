"""The STEP model at the paper's size on one GPU: a planner call and a training step, timed.

    .venv/bin/python scripts/gpu_real_size.py --size 7b            (what scripts/gpu_check.sh runs)
    .venv/bin/python scripts/gpu_real_size.py --size tiny --device cpu --prompt-tokens 96 --new-tokens 8

A randomly initialised STEP model is built in bf16 straight from Qwen2.5-VL's published
configuration (no weights to download). The planner call is Tab. 4's: a prompt of
``--prompt-tokens`` tokens holding a view and a map image, and ``--new-tokens`` generated tokens
(forced with ``min_new_tokens``, since a random model stops at random). The training steps run
under the ``lora`` policy and then the ``paper`` policy, with gradient checkpointing, AdamW over
the trained parameters and one sequence of prompt plus answer. A step that does not fit in the
card's memory is reported as such, naming what did not fit, and the script goes on. The last
line is Tab. 4-shaped. Exit codes: 0 done (whatever did not fit), 2 no such device.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from typing import Any

import torch

from step_plugins.learning.train_freeze import apply_freeze
from step_plugins.learning.train_params import LoraConfig
from step_plugins.step_model.model import StepQwenVLForConditionalGeneration
from step_plugins.step_model.sizes import PUBLISHED, step_config

#: A tiny model of the same shape, for a smoke run of this script on a CPU.
TINY = {"text": {"hidden_size": 64, "intermediate_size": 128, "num_hidden_layers": 2, "num_attention_heads": 4,
                 "num_key_value_heads": 2, "vocab_size": 512, "max_position_embeddings": 4096, "rms_norm_eps": 1e-6,
                 "rope_parameters": {"rope_type": "default", "rope_theta": 10000.0, "mrope_section": [2, 3, 3]}},
        "vision": {"depth": 2, "hidden_size": 32, "intermediate_size": 64, "num_heads": 2, "out_hidden_size": 64,
                   "patch_size": 14, "spatial_merge_size": 2, "temporal_patch_size": 2, "window_size": 56,
                   "fullatt_block_indexes": [1]},
        "tie_word_embeddings": False,
        "tokens": {"bos_token_id": 1, "eos_token_id": 2, "vision_start_token_id": 3, "vision_end_token_id": 4,
                   "image_token_id": 5, "video_token_id": 6}}
#: Patch grids (t, h, w) of the view and the map: 252 and 196 merged tokens at the paper's sizes.
GRIDS = {"paper": ((1, 28, 36), (1, 28, 28)), "tiny": ((1, 4, 4), (1, 4, 4))}


def build(size: str, device: str) -> StepQwenVLForConditionalGeneration:
    config = step_config(PUBLISHED[size] if size in PUBLISHED else TINY)
    default = torch.get_default_dtype()
    torch.set_default_dtype(torch.bfloat16)
    try:
        with torch.device(device):
            model = StepQwenVLForConditionalGeneration(config)
    finally:
        torch.set_default_dtype(default)
    return model.eval()


def prompt(model: StepQwenVLForConditionalGeneration, tokens: int, device: str,
           grids: tuple[tuple[int, int, int], ...]) -> dict[str, torch.Tensor]:
    """One planner prompt of ``tokens`` tokens: s_inst and text, s_map and the map, s_view and the view."""
    config = model.config
    VIEW_GRID, MAP_GRID = grids  # noqa: N806
    merge = config.vision_config.spatial_merge_size ** 2
    view_pads, map_pads = (t * h * w // merge for t, h, w in (VIEW_GRID, MAP_GRID))
    inst, s_map, s_view = config.boundary_token_ids
    start, end = config.vision_start_token_id, config.vision_end_token_id
    tail = [s_map, start, *[config.map_token_id] * map_pads, end, s_view, start, *[config.image_token_id] * view_pads, end]
    text = tokens - len(tail) - 1
    if text < 1:
        raise SystemExit(f"error: --prompt-tokens must exceed the {len(tail) + 1} image and boundary tokens")
    generator = torch.Generator().manual_seed(0)
    words = torch.randint(10, min(config.boundary_token_ids) - 1, (text,), generator=generator).tolist()
    ids = torch.tensor([[inst, *words, *tail]], device=device)
    patch = 3 * config.vision_config.temporal_patch_size * config.vision_config.patch_size ** 2

    def pixels(grid: tuple[int, int, int]) -> torch.Tensor:
        return torch.randn(grid[0] * grid[1] * grid[2], patch, generator=generator).to(device, torch.bfloat16)

    return {"input_ids": ids, "attention_mask": torch.ones_like(ids), "pixel_values": pixels(VIEW_GRID),
            "image_grid_thw": torch.tensor([VIEW_GRID], device=device), "map_pixel_values": pixels(MAP_GRID),
            "map_grid_thw": torch.tensor([MAP_GRID], device=device)}


def synchronize(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def planner_call(model: Any, inputs: dict[str, torch.Tensor], new_tokens: int, device: str) -> tuple[float, int]:
    """(seconds, tokens generated) of one greedy call forced to ``new_tokens`` tokens."""
    kwargs = {"do_sample": False, "temperature": None, "top_p": None, "top_k": None, "pad_token_id": 0}
    with torch.inference_mode():
        model.generate(**inputs, max_new_tokens=4, min_new_tokens=4, **kwargs)  # warm-up
        synchronize(device)
        began = time.perf_counter()
        out = model.generate(**inputs, max_new_tokens=new_tokens, min_new_tokens=new_tokens, **kwargs)
        synchronize(device)
    return time.perf_counter() - began, int(out.shape[1] - inputs["input_ids"].shape[1])


def training_step(model: Any, inputs: dict[str, torch.Tensor], answer: int, policy: str, device: str,
                  steps: int = 2) -> dict[str, float]:
    """Peak memory and tokens/s of AdamW steps under ``policy`` with gradient checkpointing."""
    net = apply_freeze(model, policy, LoraConfig())
    net.train()
    net.gradient_checkpointing_enable(gradient_checkpointing_kwargs={"use_reentrant": False})
    if hasattr(net, "enable_input_require_grads"):
        net.enable_input_require_grads()
    trained = [p for p in net.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(trained, lr=1e-5)
    generator = torch.Generator().manual_seed(1)
    reply = torch.randint(10, min(model.config.boundary_token_ids) - 1, (1, answer), generator=generator).to(device)
    batch = dict(inputs, input_ids=torch.cat([inputs["input_ids"], reply], dim=1))
    batch["attention_mask"] = torch.ones_like(batch["input_ids"])
    labels = torch.full_like(batch["input_ids"], -100)
    labels[:, -answer:] = reply
    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats()
    times = []
    for _ in range(steps):
        synchronize(device)
        began = time.perf_counter()
        loss = net(**batch, labels=labels).loss
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        synchronize(device)
        times.append(time.perf_counter() - began)
    peak = torch.cuda.max_memory_allocated() / 1024 ** 3 if device.startswith("cuda") else float("nan")
    return {"seconds": min(times), "tokens_per_s": batch["input_ids"].shape[1] / min(times), "peak_gib": peak,
            "trained": sum(p.numel() for p in trained), "loss": loss.item()}


def free(device: str) -> None:
    gc.collect()
    if device.startswith("cuda"):
        torch.cuda.empty_cache()


def out_of_memory(exc: BaseException) -> bool:
    return isinstance(exc, torch.cuda.OutOfMemoryError) or "out of memory" in str(exc).lower()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", choices=[*PUBLISHED, "tiny"], default="7b")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--prompt-tokens", type=int, default=1500)
    parser.add_argument("--new-tokens", type=int, default=500)
    parser.add_argument("--policies", default="lora,paper", help="training policies to time, in order")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        print("error: torch sees no CUDA device", file=sys.stderr)
        return 2
    card = torch.cuda.get_device_name(0) if args.device.startswith("cuda") else "cpu"
    print(f"card: {card} | torch {torch.__version__} | STEP-{args.size} in bf16, random weights")
    try:
        model = build(args.size, args.device)
    except (RuntimeError, torch.cuda.OutOfMemoryError) as exc:
        if not out_of_memory(exc):
            raise
        print(f"did not fit: the STEP-{args.size} weights in bf16 on {card}")
        return 0
    print(f"parameters: {sum(p.numel() for p in model.parameters()) / 1e9:.3f}B")
    inputs = prompt(model, args.prompt_tokens, args.device, GRIDS["paper" if args.size in PUBLISHED else "tiny"])
    seconds, generated = planner_call(model, inputs, args.new_tokens, args.device)
    print(f"planner call: {seconds:.3f} s for {inputs['input_ids'].shape[1]} tokens in, {generated} out "
          f"({generated / seconds:.1f} tokens/s)")
    for policy in [p for p in args.policies.split(",") if p]:
        try:
            figures = training_step(build(args.size, args.device) if policy != "lora" else model, inputs,
                                    args.new_tokens, policy, args.device)
            print(f"train step ({policy}, bf16 weights, gradient checkpointing): {figures['seconds']:.3f} s, "
                  f"{figures['tokens_per_s']:.0f} tokens/s, peak {figures['peak_gib']:.1f} GiB, "
                  f"{figures['trained'] / 1e9:.3f}B trained, loss {figures['loss']:.3f}")
        except (RuntimeError, torch.cuda.OutOfMemoryError) as exc:
            if not out_of_memory(exc):
                raise
            print(f"did not fit: a {policy} training step of STEP-{args.size} (bf16 weights, AdamW, "
                  f"{inputs['input_ids'].shape[1] + args.new_tokens} tokens) on {card}")
        finally:
            model = None if policy == "lora" else model
            free(args.device)
    print(f"Tab. 4 | STEP-{args.size} | {card} | tokens in {inputs['input_ids'].shape[1]} | tokens out {generated} "
          f"| {seconds:.3f} s per call (paper: 0.978 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
