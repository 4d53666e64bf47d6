"""What each freeze policy trains at the paper's sizes, and the memory a training step holds."""

from __future__ import annotations

import pytest

from step_plugins.learning.train_freeze import LLM, LORA, PROJECTOR, VISION, apply_freeze, freeze_table
from step_plugins.learning.train_memory import GIB, PRECISIONS, format_plan, main, memory_plan
from step_plugins.learning.train_params import LoraConfig
from step_plugins.step_model.sizes import PUBLISHED, build_on_meta, part_counts


def lora_size(size: str, lora: LoraConfig) -> int:
    """LoRA's parameters worked out by hand: r·(in + out) per adapted linear layer of the LLM."""
    text = PUBLISHED[size]["text"]
    hidden, ffn, layers = text["hidden_size"], text["intermediate_size"], text["num_hidden_layers"]
    kv = hidden // text["num_attention_heads"] * text["num_key_value_heads"]
    shapes = {"q_proj": (hidden, hidden), "k_proj": (hidden, kv), "v_proj": (hidden, kv), "o_proj": (hidden, hidden),
              "gate_proj": (hidden, ffn), "up_proj": (hidden, ffn), "down_proj": (ffn, hidden)}
    return layers * sum(lora.r * (i + o) for name, (i, o) in shapes.items() if name in lora.target_modules)


@pytest.fixture(scope="module", params=sorted(PUBLISHED))
def size(request):
    return request.param


@pytest.fixture(scope="module")
def parts(size):
    return part_counts(build_on_meta(size))


@pytest.mark.parametrize("policy", ["paper", "lora", "frozen_llm"])
def test_each_policy_trains_what_the_paper_says(size, parts, policy):
    lora = LoraConfig()
    table = {row["group"]: row for row in freeze_table(apply_freeze(build_on_meta(size), policy, lora))}
    projectors = parts["view_projector"] + parts["map_projector"]
    assert table[VISION]["trained"] == 0 and table[VISION]["parameters"] == parts["view_encoder"] + parts["map_encoder"]
    assert table[PROJECTOR]["trained"] == projectors  # both projectors train under every policy
    assert table["boundary tokens"]["trained"] == parts["boundary"]
    assert table[LLM]["trained"] == (parts["llm"] if policy == "paper" else 0)
    assert table.get(LORA, {"trained": 0})["trained"] == (lora_size(size, lora) if policy == "lora" else 0)


def test_the_memory_plan_adds_up_and_prints(size, parts, capsys):
    rows = {(r.policy, r.precision): r for r in memory_plan(size)}
    paper = rows["paper", "fp32-master"]
    assert paper.trained == parts["llm"] + parts["view_projector"] + parts["map_projector"] + parts["boundary"]
    assert paper.weights == 4 * sum(parts.values()) and paper.optimizer == 8 * paper.trained
    assert rows["paper", "bf16"].total * 2 == paper.total
    assert rows["lora", "bf16"].parameters == sum(parts.values()) + lora_size(size, LoraConfig())
    assert rows["frozen_llm", "fp32-master"].total < rows["lora", "fp32-master"].total < paper.total
    assert set(PRECISIONS) == {p for _, p in rows}
    text = format_plan(size, list(rows.values()))
    assert f"| paper | fp32-master | {paper.parameters / 1e9:.3f}B" in text and f"{paper.total / GIB:.1f} GiB" in text


def test_the_paper_policy_at_7b_needs_more_than_one_80_gb_card_in_fp32():
    rows = {(r.policy, r.precision): r for r in memory_plan("7b")}
    assert rows["paper", "fp32-master"].total > 80e9 > rows["paper", "bf16"].total > rows["lora", "bf16"].total


def test_the_command_refuses_an_unknown_size(capsys):
    assert main(["13b"]) == 2
    assert "unknown size(s) 13b" in capsys.readouterr().err
