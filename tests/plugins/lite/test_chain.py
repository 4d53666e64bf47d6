"""DAgger chains (step_plugins.lite.chain, scripts/lite_chain.py): the shipped chain's records
hang together, and a small real chain (a SAPIEN round, a training on it) made again in a fresh
folder matches its records bit for bit, resumes without running a finished step, and reports a
record it does not match."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import pytest
import yaml

from step_framework.errors import UserError
from step_framework.sweep import load_sweep
from step_plugins.lite.chain import State, Step, check_dataset, command, load_chain, ships, status
from step_plugins.lite.weights import SHIPPED_SHA256

ROOT = Path(__file__).resolve().parents[3]
CHAIN = ROOT / "recipes" / "chains" / "step-lite.yaml"


def _script():
    spec = importlib.util.spec_from_file_location("lite_chain", ROOT / "scripts" / "lite_chain.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_shipped_chain_drives_each_round_with_the_training_before_it_and_ends_in_the_shipped_file():
    steps = load_chain(CHAIN, ROOT)
    assert [s.kind for s in steps] == ["data", "train"] * (len(steps) // 2)
    last_train = None
    for step in steps:
        if step.kind == "train":
            assert step.dataset == steps[0].dataset  # every model reads the one folder of rounds
            last_train = step
            continue
        recipe = (step.record / "recipe.yaml").read_text()
        if last_train is None:
            assert step.driver is None  # round 0: the teacher alone
        else:
            recorded = json.loads((last_train.record / "metrics.json").read_text())["sha256"]
            assert step.driver == last_train.out / "model.safetensors" and f"sha256: {recorded}" in recipe
    assert json.loads((last_train.record / "metrics.json").read_text())["sha256"] == SHIPPED_SHA256
    assert ships(CHAIN) == "plugins/lite/weights/step-lite.safetensors"


def _fake_round(dataset: Path, name: str) -> None:
    (dataset / name).mkdir(parents=True)
    (dataset / name / "manifest.json").write_text("{}")


def test_a_training_is_refused_while_its_dataset_holds_a_round_the_chain_makes_later(tmp_path):
    dataset = tmp_path / "d"
    _fake_round(dataset, "round-00")
    _fake_round(dataset, "round-01")
    steps = [Step(0, "data", tmp_path, (), dataset / "round-00", dataset),
             Step(1, "train", tmp_path, (), tmp_path / "t", dataset)]
    with pytest.raises(UserError, match=r"holds rounds \['round-00', 'round-01'\], the chain trains it on \['round-00'\]"):
        check_dataset(steps, steps[1])
    shutil.rmtree(dataset / "round-01")
    check_dataset(steps, steps[1])
    assert command(steps[0], State.PARTIAL, "ab" * 32)[-3:] == [f"planner.params.sha256={'ab' * 32}", "--resume", "-q"]
    assert command(steps[1], State.PARTIAL)[-2:] == ["--overwrite", "-q"]


def test_a_bad_chain_file_is_a_user_error_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "chain.yaml"
    bad.write_text("steps: [{kind: eval, record: x}]\n")
    assert _script().main([str(bad), "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "chain.yaml" in err and "steps.0.kind" in err and "Traceback" not in err


SMALL = ["data.onpolicy.round=0", "environment.params.split=custom", "environment.params.episodes=2",
         "environment.params.seed_start=6161", "environment.params.task_types=[pick_and_place_simple, objectnav]",
         "environment.params.rooms_max=2", "run.max_steps=60", "run.workers=1"]
TINY = ["epochs=1", "model.width=16", "model.hidden=32", "threads=2", "data.eval_part=train", "export=null"]


def test_a_small_chain_made_again_matches_its_records_resumes_and_reports_a_record_it_does_not_match(
        tmp_path, capsys, monkeypatch):
    """Round 0 of two SAPIEN episodes and a tiny STEP-lite on it, made once in one folder (their
    run folders become the records), then made again by the script in another: the same relative
    paths, as a fresh clone has them (a weights file records its dataset's path)."""
    from step_plugins.data import cli as data_cli
    from step_plugins.learning import train_cli

    records, first, again = tmp_path / "records", tmp_path / "first", tmp_path / "again"
    first.mkdir()
    again.mkdir()
    monkeypatch.chdir(first)
    recipe = ROOT / "recipes" / "data" / "dagger-navigate.yaml"
    assert data_cli.main([str(recipe), *SMALL, f"environment.params.episodes_dir={tmp_path / 'episodes'}",
                          "run.out_dir=data/rounds", "-q"]) == 0
    train = ROOT / "recipes" / "train" / "step-lite-navigate.yaml"
    assert train_cli.main([str(train), "name=tiny", "data.dataset=data/rounds", *TINY, "-q"]) == 0
    for source, record, files in ((first / "data/rounds/round-00", records / "r0", ("recipe.yaml", "manifest.json")),
                                  (first / "runs/train/tiny", records / "t", ("recipe.yaml", "metrics.json"))):
        record.mkdir(parents=True)
        for name in files:
            shutil.copy(source / name, record / name)
    chain = tmp_path / "chain.yaml"
    chain.write_text(json.dumps({"steps": [{"kind": "data", "record": "records/r0"},
                                           {"kind": "train", "record": "records/t"}]}))
    monkeypatch.chdir(again)
    script = _script()
    capsys.readouterr()
    assert script.main([str(chain), "--root", str(tmp_path), "--check"]) == 1  # nothing made yet
    assert "not finished" in capsys.readouterr().out
    assert script.main([str(chain), "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.count(" run ") == 2 and "samples as recorded" in out and "the chain reproduces its records" in out
    assert (again / "runs/train/tiny/model.safetensors").read_bytes() == (first / "runs/train/tiny/model.safetensors").read_bytes()
    assert script.main([str(chain), "--root", str(tmp_path)]) == 0  # made: nothing runs again
    assert " run " not in capsys.readouterr().out

    steps = load_chain(chain, tmp_path)
    assert [status(s).state for s in steps] == [State.DONE, State.DONE]
    metrics = json.loads((records / "t" / "metrics.json").read_text())
    (records / "t" / "metrics.json").write_text(json.dumps({**metrics, "sha256": "0" * 64}))
    assert script.main([str(chain), "--root", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "differs" in out and "(record 000000000000…)" in out and "--go-on" in out


LADDER = ROOT / "recipes" / "chains" / "lite-ladder.yaml"
LADDER_SWEEP = ROOT / "recipes" / "sweeps" / "lite-ladder.yaml"
# each row of the ladder leaves out one part more than the row above (a model switch: its value)
LADDER_ROWS = {"stream-b": ("ladder-full", {}),
               "cot": ("ladder-no-stream-b", {"stream_b": 0.0}),
               "map": ("ladder-no-cot", {"stream_b": 0.0, "cot": 0.0, "cot_condition": False, "where": False}),
               "markers": ("ladder-no-map", {"stream_b": 0.0, "cot": 0.0, "cot_condition": False, "where": False,
                                             "use_map": False}),
               "view-only": ("ladder-view-only", {"stream_b": 0.0, "cot": 0.0, "cot_condition": False, "where": False,
                                                  "use_map": False, "use_markers": False, "labels": "base"}),
               "view-only-no-walk": ("ladder-view-only-no-walk", {
                   "stream_b": 0.0, "cot": 0.0, "cot_condition": False, "where": False, "use_map": False,
                   "use_markers": False, "labels": "base", "navigate": False, "walk_to_mapped": False,
                   "search_rule": False}),
               "stream-b-seed1": ("ladder-full-seed1", {}),
               "cot-seed1": ("ladder-no-stream-b-seed1", {"stream_b": 0.0})}


def _switches(recipe: Path) -> dict:
    frozen = yaml.safe_load(recipe.read_text())
    return {"stream_b": frozen["loss"]["stream_b"], "cot": frozen["loss"]["cot"],
            "cot_condition": frozen["model"]["cot_condition"], "where": frozen["model"]["where"],
            "use_map": frozen["model"]["use_map"], "use_markers": frozen["model"]["use_markers"],
            "labels": frozen["data"]["labels"], "navigate": frozen["model"]["navigate"],
            "walk_to_mapped": frozen["data"]["walk_to_mapped"], "search_rule": frozen["data"]["search_rule"]}


def test_the_ladder_sweep_runs_each_row_with_the_weights_its_chain_made_and_each_row_drops_one_part_more():
    chain = load_chain(LADDER, ROOT)
    assert [s.kind for s in chain] == ["data"] + ["train"] * (len(chain) - 1)  # every model on round 0 alone
    assert chain[0].record == load_chain(CHAIN, ROOT)[0].record
    steps = {s.name: s for s in chain[1:]}
    assert {s.dataset for s in chain} == {chain[0].dataset}
    full = _switches(steps["ladder-full"].recipe)
    _, runs = load_sweep(LADDER_SWEEP)
    cells = {r.cell: dict(o.split("=", 1) for o in r.overrides) for r in runs}
    for cell, (name, dropped) in LADDER_ROWS.items():
        step = steps[name]
        assert cells[cell]["planner.params.weights"] == f"runs/train/{name}/model.safetensors"
        recorded = json.loads((step.record / "metrics.json").read_text())["sha256"]
        assert cells[cell]["planner.params.sha256"] == recorded
        assert _switches(step.recipe) == {**full, **dropped}
        assert yaml.safe_load(step.recipe.read_text())["seed"] == (1 if cell.endswith("seed1") else 0)
    # the DAgger rows: dagger-s4, shipped when the ladder was run, made by the shipped chain
    dagger_s4 = next(s for s in load_chain(CHAIN, ROOT) if s.name == "dagger-s4")
    for cell in ("dagger", "dagger-oracle-goal"):
        assert cells[cell]["planner.params.weights"] == "runs/train/dagger-s4/model.safetensors"
        assert (dagger_s4.out / "model.safetensors").as_posix().endswith(cells[cell]["planner.params.weights"])
        assert cells[cell]["planner.params.sha256"] == json.loads((dagger_s4.record / "metrics.json").read_text())["sha256"]
    assert {r.recipe.name for r in runs if r.cell.startswith("heuristic")} == {"heuristic.yaml", "oracle-goal.yaml"}
    assert cells["stream-b-oracle-goal"]["task_decomposer.type"] == "oracle"


def test_a_training_pointed_at_another_folder_of_the_same_data_matches_its_record_only_with_the_same_tensors(tmp_path):
    """The shipped chain trains its first two models on data/sight600 where their records read
    data/dagger600 (the same samples but for a field they ignore): the weights file names its
    dataset, so the file's hash differs while the tensors are the record's."""
    import torch

    from step_plugins.lite.model import LiteConfig, StepLite
    from step_plugins.lite.weights import save, sha256_with_extra

    record, out = tmp_path / "record", tmp_path / "runs" / "t"
    record.mkdir()
    frozen = yaml.safe_load((ROOT / "results/lite/chain-b/train/dagger-b0/recipe.yaml").read_text())
    frozen["data"]["dataset"] = "data/theirs"
    (record / "recipe.yaml").write_text(yaml.safe_dump(frozen))
    torch.manual_seed(0)
    model = StepLite(LiteConfig(categories=["Bowl", "Sink"], width=8, hidden=16))
    recorded = save(model, tmp_path / "as-recorded.safetensors", extra={"recipe": "t", "dataset": "data/theirs"})
    (record / "metrics.json").write_text(json.dumps({"sha256": recorded}))
    mine = save(model, out / "model.safetensors", extra={"recipe": "t", "dataset": "data/mine"})
    (out / "metrics.json").write_text("{}")
    step = Step(1, "train", record, ("data.dataset=data/mine",), out, Path("data/mine"))

    assert mine != recorded and sha256_with_extra(out / "model.safetensors") == mine
    now = status(step)
    assert now.state is State.DONE and "names dataset data/theirs" in now.detail and now.sha256 == mine

    with torch.no_grad():
        next(model.parameters()).view(-1)[0] += 1e-3  # one weight off: not the record's tensors
    save(model, out / "model.safetensors", extra={"recipe": "t", "dataset": "data/mine"})
    assert status(step).state is State.DIFFERS
    same_folder = Step(1, "train", record, (), out, Path("data/theirs"))  # no renamed folder to forgive
    save(model, out / "model.safetensors", extra={"recipe": "t", "dataset": "data/mine"})
    assert status(same_folder).state is State.DIFFERS
