"""step-train's recipe mistakes exit 2 and name the key (the same machinery as step-run's)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from step_plugins.learning.train_cli import main

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "train" / "tiny.yaml"


@pytest.fixture
def dataset(tmp_path):
    folder = tmp_path / "dataset"
    (folder / "data").mkdir(parents=True)
    line = ('{"id":"a","stream":"A","type":"action","episode_id":"e","scene_id":"s","task_type":"t","step":0,'
            '"subgoal_index":0,"images":[],"messages":[{"role":"user","content":"hi"},'
            '{"role":"assistant","content":"Decision: stop"}],"label":{"kind":"stop"},"meta":{}}\n')
    (folder / "data" / "train-00000-of-00001.jsonl").write_text(line * 6)
    (folder / "data" / "heldout-00000-of-00001.jsonl").write_text(line)
    return folder


def run(*argv: str) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main([*argv, "-q"], out=out, err=err)
    return code, err.getvalue()


@pytest.mark.parametrize(("overrides", "named"), [
    ((), "model: "),
    (("model=/x",), "data.datasets: "),
    (("model=/x", "data.datasets=[d]", "optimizer.lrr=1"), "optimizer.lrr: unknown field"),
    (("model=/x", "data.datasets=[d]", "batch_size=0"), "batch_size: "),
    (("model=/x", "data.datasets=[d]", "freeze.policy=all"), "freeze.policy: "),
    (("model=/x", "data.datasets=[d]", "optimizer.betas=[0.9,1.5]"), "optimizer: "),
    (("model=/x", "data.datasets=[d]", "data.streams=[C]"), "data.streams.0: "),
])
def test_schema_mistakes_exit_2_naming_the_key(overrides, named):
    code, err = run(str(RECIPE), *overrides)
    assert code == 2, err
    assert named in err and "Traceback" not in err, err
    assert str(RECIPE) in err or "command-line override" in err


def test_runtime_mistakes_exit_2_naming_the_key(dataset, tmp_path):
    base = (str(RECIPE), "model=/nonexistent", f"data.datasets=[{dataset}]", f"out_dir={tmp_path / 'run'}")
    code, err = run(*base, "global_batch=5", "batch_size=2")
    assert code == 2 and "global_batch: 5 is not a multiple of batch_size" in err, err
    code, err = run(*base, "global_batch=8", "batch_size=2")
    assert code == 2 and "global_batch: 8 is more than the 6 training samples" in err, err
    code, err = run(*base, "global_batch=2", "precision=bf16")
    assert code == 2 and "precision: bf16 needs a CUDA device" in err, err
    code, err = run(*base[:2], f"data.datasets=[{tmp_path / 'none'}]", f"out_dir={tmp_path / 'run'}")
    assert code == 2 and "data.datasets: " in err and "not a dataset folder" in err, err
    code, err = run(*base, "global_batch=2", "batch_size=2")
    assert code == 2 and "model: cannot read the checkpoint '/nonexistent'" in err, err


def test_extends_and_print_recipe(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text(f"extends: {RECIPE}\nname: child\nmodel: /m\ndata: {{datasets: [d]}}\nbatch_size: 4\n")
    out, err = io.StringIO(), io.StringIO()
    assert main([str(child), "global_batch=16", "--print-recipe"], out=out, err=err) == 0, err.getvalue()
    text = out.getvalue()
    assert "name: child" in text and "batch_size: 4" in text and "global_batch: 16" in text
    assert "policy: paper" in text and "warmup_steps: 2" in text  # from the parent


def test_freeze_rules_cover_the_step_model_names():
    from step_plugins.learning.train_freeze import BOUNDARY, LLM, LORA, PROJECTOR, VISION, group_of, trained_groups

    names = {
        "model.visual.blocks.0.attn.qkv.weight": VISION,
        "model.map_visual.blocks.0.mlp.gate_proj.weight": VISION,
        "model.visual.merger.mlp.0.weight": PROJECTOR,
        "model.map_visual.merger.ln_q.weight": PROJECTOR,
        "model.boundary_tokens.weight": BOUNDARY,
        "model.language_model.layers.0.self_attn.q_proj.weight": LLM,
        "lm_head.weight": LLM,
        "base_model.model.model.language_model.layers.0.self_attn.q_proj.lora_A.default.weight": LORA,
        "base_model.model.lm_head.weight": LLM,
    }
    for name, group in names.items():
        assert group_of(name) == group, name
    assert group_of("model.something_new.weight") is None
    assert trained_groups("paper") == {LLM, PROJECTOR, BOUNDARY}
    assert VISION not in trained_groups("lora") | trained_groups("frozen_llm")


def test_warmup_then_cosine():
    from step_plugins.learning.train_params import TrainRecipe
    from step_plugins.learning.train_optim import lr_lambda

    recipe = TrainRecipe.model_validate({"name": "x", "model": "m", "data": {"datasets": ["d"]},
                                         "schedule": {"warmup_steps": 2, "min_lr_ratio": 0.1}})
    factor = lr_lambda(recipe, 10)
    values = [factor(s) for s in range(10)]
    assert values[0] < values[1] < values[2] == 1.0
    assert all(a >= b for a, b in zip(values[2:], values[3:]))
    assert abs(factor(10) - 0.1) < 1e-12


def test_ctrl_c_exits_130_and_says_the_checkpoint_is_kept(monkeypatch):
    from step_plugins.learning import train_cli

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_cli, "_run", interrupted)
    err = io.StringIO()
    assert train_cli.main([str(RECIPE)], out=io.StringIO(), err=err) == 130
    assert err.getvalue() == "interrupted: the newest checkpoint is kept; continue with --resume\n"
