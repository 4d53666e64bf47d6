"""scripts/lite_reproduce.py: a retrain of the same recipe and data reproduces its reference (here
bit for bit), and a reference whose accuracy or counts differ is reported as not reproduced."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
TINY = ["model.width=16", "model.hidden=32", "batch_size=16", "epochs=2", "threads=2"]


def _script():
    spec = importlib.util.spec_from_file_location("lite_reproduce", ROOT / "scripts" / "lite_reproduce.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_retrain_reproduces_its_reference_and_a_different_one_does_not(lite_dataset, tmp_path, capsys):
    from step_plugins.learning import train_cli

    script = _script()
    reference = tmp_path / "reference"
    args = [f"data.dataset={lite_dataset}", *TINY]
    recipe = ROOT / "recipes" / "train" / "step-lite.yaml"
    assert train_cli.main([str(recipe), f"out_dir={reference}", "export=null", "-q", *args]) == 0
    capsys.readouterr()
    check = ["--reference-weights", str(reference / "model.safetensors"), "--reference-metrics",
             str(reference / "metrics.json")]
    assert script.main(["--out", str(tmp_path / "again"), "--recipe", str(recipe), *check, *args]) == 0
    out = capsys.readouterr().out
    assert "bit-identical" in out and "encoded train arrays: the same" in out and out.rstrip().endswith("reproduced")

    metrics = json.loads((reference / "metrics.json").read_text())
    metrics["heldout"]["accuracy"] += 0.05
    metrics["train_samples"] += 1
    (tmp_path / "changed.json").write_text(json.dumps(metrics))
    code = script.main(["--out", str(tmp_path / "again"), "--skip-train", "--reference-weights",
                        str(reference / "model.safetensors"), "--reference-metrics", str(tmp_path / "changed.json")])
    out = capsys.readouterr().out
    assert code == 1 and "DIFF  train_samples" in out and "DIFF  best held-out accuracy" in out
    assert "NOT reproduced: 2 check(s) differ" in out
