"""``step-model init``: builds a STEP checkpoint from a base folder; user errors exit 2."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from step_plugins.step_model.cli import main


def _main(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_init_writes_a_step_checkpoint(tiny_base, tmp_path):
    from transformers import AutoTokenizer, Qwen2_5_VLForConditionalGeneration

    from step_plugins.step_model.model import BOUNDARY_TOKENS, MAP_TOKEN, StepQwenVLForConditionalGeneration

    code, out, err = _main("init", "--base", str(tiny_base), "--out", str(tmp_path / "step"))
    assert code == 0, err
    assert "wrote STEP checkpoint" in out
    folder = tmp_path / "step"
    config = json.loads((folder / "config.json").read_text())
    assert config["step_dual_stream"] is True
    assert "<|step_map|>" in (folder / "chat_template.jinja").read_text()
    tokenizer = AutoTokenizer.from_pretrained(folder)
    for token in (*BOUNDARY_TOKENS, MAP_TOKEN):
        assert len(tokenizer.encode(token, add_special_tokens=False)) == 1
    base = Qwen2_5_VLForConditionalGeneration.from_pretrained(tiny_base)
    step = StepQwenVLForConditionalGeneration.from_pretrained(folder)
    base_state = base.state_dict()
    for key, value in step.state_dict().items():
        if key.startswith("model.map_visual."):
            assert torch.equal(value, base_state[key.replace("map_visual", "visual")])
        elif key in ("model.language_model.embed_tokens.weight", "lm_head.weight"):
            assert torch.equal(value[: base_state[key].shape[0]], base_state[key])
        elif key != "model.step_boundary.weight":
            assert torch.equal(value, base_state[key]), key


def test_missing_base_exits_2_without_traceback(tmp_path):
    code, _, err = _main("init", "--base", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out"))
    assert code == 2
    assert err.startswith("error: cannot read the base checkpoint") and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_bad_arguments_and_a_step_base_exit_2(tiny_step, tmp_path):
    assert _main("init", "--base", "x")[0] == 2
    assert _main("convert")[0] == 2
    code, _, err = _main("init", "--base", str(tiny_step), "--out", str(tmp_path / "again"))
    assert code == 2 and "already a STEP checkpoint" in err
    code, _, err = _main("init", "--base", str(tiny_step), "--out", str(tiny_step))
    assert code == 2 and "not empty" in err


def test_console_script_is_wired(tmp_path):
    script = Path(sys.executable).parent / "step-model"
    if not script.exists():
        pytest.skip("step-model is not installed in this environment (pip install -e .)")
    proc = subprocess.run(
        [str(script), "init", "--base", str(tmp_path / "missing")],  # no --out: argparse's error, fast
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "error: the following arguments are required: --out" in proc.stderr
