"""What trains: the freeze policy, by parameter-name rules.

Every parameter of the model falls in exactly one group, decided by its name (the names of
transformers' Qwen2.5-VL, plus the STEP model's extra modules):

==================  ===========================================================  =========  ============  ==========
group               parameter names                                              ``paper``  ``lora``      ``frozen_llm``
==================  ===========================================================  =========  ============  ==========
vision encoder(s)   ``*visual.*`` (``model.visual``, ``model.map_visual``), not   frozen     frozen        frozen
                    their mergers
projectors          ``*visual.merger.*`` (view and map), ``*projector*``          trained    trained       trained
boundary tokens     ``*boundary*`` (s_inst, s_map, s_view)                       trained    trained       trained
LLM                 ``*language_model.*``, ``lm_head.*``                          trained    LoRA adapters frozen
                                                                                             (base frozen)
==================  ===========================================================  =========  ============  ==========

``paper`` is the paper's setting (Sec. 4: encoders frozen; LLM, both projectors and the boundary
tokens fine-tuned). ``lora`` wraps the LLM's linear layers (``lora.target_modules``, matched inside
``language_model`` only, so the vision tower's ``gate_proj``/``up_proj`` stay untouched) with peft
adapters. A parameter no rule names is an error: a new module must be given a group here rather
than be trained or frozen by accident.
"""

from __future__ import annotations

import re
from collections import Counter
from typing import Any

from torch import nn

VISION, PROJECTOR, BOUNDARY, LLM, LORA = "vision encoder", "projector", "boundary tokens", "LLM", "LoRA adapters"


def group_of(name: str) -> str | None:
    """The freeze group of a parameter name (None when no rule names it)."""
    if "boundary" in name:
        return BOUNDARY
    if "lora_" in name:
        return LORA
    if "visual.merger." in name or "projector" in name:
        return PROJECTOR
    if "visual." in name:
        return VISION
    if "language_model." in name or name.startswith("lm_head.") or ".lm_head." in name:
        return LLM
    return None


def trained_groups(policy: str) -> set[str]:
    return {"paper": {PROJECTOR, BOUNDARY, LLM}, "lora": {PROJECTOR, BOUNDARY, LORA},
            "frozen_llm": {PROJECTOR, BOUNDARY}}[policy]


def lora_target_regex(modules: list[str]) -> str:
    """A peft ``target_modules`` regex for ``modules`` inside the language model only."""
    names = "|".join(re.escape(m) for m in modules)
    return rf".*language_model\..*\.({names})"


def apply_freeze(model: nn.Module, policy: str, lora: Any = None) -> nn.Module:
    """Set ``requires_grad`` by the policy (wrapping the LLM with LoRA for ``lora``); returns the
    model to train (the peft wrapper for ``lora``)."""
    unnamed = [n for n, _ in model.named_parameters() if group_of(n) is None]
    if unnamed:
        shown = ", ".join(unnamed[:5]) + (" …" if len(unnamed) > 5 else "")
        raise ValueError(f"no freeze rule names these parameters: {shown}; give their module a group in "
                         "step_plugins.learning.train_freeze.group_of")
    if policy == "lora":
        from peft import LoraConfig, get_peft_model

        config = LoraConfig(r=lora.r, lora_alpha=lora.alpha, lora_dropout=lora.dropout,
                            target_modules=lora_target_regex(list(lora.target_modules)), bias="none")
        model = get_peft_model(model, config)
    keep = trained_groups(policy)
    for name, param in model.named_parameters():
        param.requires_grad_(group_of(name) in keep)
    return model


def freeze_table(model: nn.Module) -> list[dict[str, Any]]:
    """Per group: parameter count and whether it trains (for logs and docs)."""
    total: Counter[str] = Counter()
    trained: Counter[str] = Counter()
    for name, param in model.named_parameters():
        group = group_of(name) or "other"
        total[group] += param.numel()
        if param.requires_grad:
            trained[group] += param.numel()
    return [{"group": g, "parameters": total[g], "trained": trained[g]} for g in total]
