"""STEP-lite's trainer: from scratch, on STEP-CoT data, through step-train."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import pytest
import torch

from step_plugins.learning import train_cli

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "train" / "step-lite.yaml"
SMALL = ["model.width=16", "model.hidden=32", "batch_size=16", "lr=3.0e-3", "export=null", "threads=2"]


def _step_train(*args: str, recipe: Path = RECIPE) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = train_cli.main([str(recipe), *SMALL, "-q", *args], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_a_few_epochs_from_scratch_lower_the_loss_and_write_loadable_weights(lite_dataset, tmp_path):
    code, out, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'run'}", "epochs=6")
    assert code == 0, err
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    losses = metrics["losses"]
    assert losses[-1] < 0.8 * losses[0], losses
    assert metrics["train_samples"] == 64 and metrics["heldout_samples"] == 16
    assert metrics["direction_samples"] == 64
    from step_plugins.lite.weights import load, sha256

    weights = tmp_path / "run" / "model.safetensors"
    assert sha256(weights) == metrics["sha256"]
    model = load(weights, metrics["sha256"])
    assert model.config.categories == ["Bowl"]
    lines = [json.loads(line) for line in (tmp_path / "run" / "train.jsonl").read_text().splitlines()]
    assert [line["epoch"] for line in lines if line["kind"] == "eval"] == list(range(1, 7))
    assert (tmp_path / "run" / "loss.png").stat().st_size > 0


def test_the_same_recipe_and_seed_give_the_same_weights(lite_dataset, tmp_path):
    digests = []
    for name in ("a", "b"):
        code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / name}", "epochs=1")
        assert code == 0, err
        digests.append(json.loads((tmp_path / name / "metrics.json").read_text())["sha256"])
    assert digests[0] == digests[1]


@pytest.mark.parametrize(
    ("override", "words"),
    [("model.width=2", "model.width"), ("loss.cot=-1", "loss.cot"), ("data.labels=markers", "data.labels"),
     ("epochs=0", "epochs")],
)
def test_recipe_mistakes_exit_2_naming_the_field(lite_dataset, override, words):
    code, _, err = _step_train(f"data.dataset={lite_dataset}", override)
    assert code == 2 and words in err and "Traceback" not in err


def test_a_dataset_made_before_the_pointing_metadata_is_refused_with_the_fix(lite_dataset, tmp_path):
    old = tmp_path / "old"
    (old / "data").mkdir(parents=True)
    for part in ("train", "heldout"):
        lines = (lite_dataset / "data" / f"{part}-00000-of-00001.jsonl").read_text().splitlines()
        stripped = []
        for line in lines:
            sample = json.loads(line)
            sample["meta"].pop("points", None)
            stripped.append(json.dumps(sample))
        (old / "data" / f"{part}-00000-of-00001.jsonl").write_text("\n".join(stripped) + "\n")
    code, _, err = _step_train(f"data.dataset={old}", f"out_dir={tmp_path / 'run'}")
    assert code == 2 and "meta.points" in err and "step-data" in err


def test_a_dataset_that_step_data_is_still_writing_is_refused(lite_dataset, hold_folder, tmp_path):
    """A dataset folder being rewritten holds old and new shards side by side: reading it then
    crashed on a shard that went away (a real training started before its round's assembly ended)."""
    dataset = tmp_path / "dataset"
    shutil.copytree(lite_dataset, dataset)
    writer = hold_folder(dataset)
    code, _, err = _step_train(f"data.dataset={dataset}", f"out_dir={tmp_path / 'run'}", "epochs=1")
    assert code == 2 and f"data.dataset: {dataset} is being written" in err and f"pid {writer.pid}" in err
    assert "Traceback" not in err


def test_the_run_folder_holds_the_printed_recipe_and_a_finished_run_is_kept(lite_dataset, tmp_path):
    args = (f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'run'}", "epochs=1")
    code, printed, err = _step_train(*args, "--print-recipe")
    assert code == 0, err
    code, _, err = _step_train(*args)
    assert code == 0, err
    assert (tmp_path / "run" / "recipe.yaml").read_text() == printed
    assert json.loads((tmp_path / "run" / "provenance.json").read_text())["command"][0] == "step-train"
    code, _, err = _step_train(*args)
    assert code == 2 and "already holds a finished STEP-lite run" in err
    code, _, err = _step_train(*args, "--resume")
    assert code == 2 and "--resume and --stop-after are for the VLM trainer" in err
    code, _, err = _step_train(*args, "--overwrite")
    assert code == 0, err


def test_the_search_parts_learn_labels_above_the_majority_rate_and_where_the_target_is(lite_dataset, tmp_path):
    """With the where head, the failure inputs and the CoT conditioning on, a few epochs lower the
    loss, the held-out decisions beat always answering the commonest label, and the where head
    puts more mass on the target's cell than a flat guess (the labels are learnable: the answer is
    the marker nearest the target's label, which the map shows)."""
    from collections import Counter

    from step_plugins.lite.dataset import build
    from step_plugins.lite.where import GRID

    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'run'}", "epochs=8",
                               recipe=ROOT / "recipes" / "train" / "step-lite-search.yaml")
    assert code == 0, err
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    held = build(lite_dataset, "heldout", ["Bowl"])
    majority = Counter(zip(held.kind.tolist(), held.marker.tolist())).most_common(1)[0][1] / len(held)
    assert metrics["losses"][-1] < 0.8 * metrics["losses"][0], metrics["losses"]
    assert metrics["heldout"]["accuracy"] > majority + 0.1, (metrics["heldout"]["accuracy"], majority)
    assert metrics["heldout"]["where"]["all"]["mass"] > 3.0 / (GRID * GRID), metrics["heldout"]["where"]
    assert "accuracy_true_facts" in metrics["heldout"] and metrics["provenance"]["arrays"]["train"]


def test_containers_train_on_the_search_teachers_openings_and_lower_the_loss(containers_dataset, tmp_path):
    code, _, err = _step_train(f"data.dataset={containers_dataset}", f"out_dir={tmp_path / 'run'}", "epochs=6",
                               recipe=ROOT / "recipes" / "train" / "step-lite-containers.yaml")
    assert code == 0, err
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["losses"][-1] < 0.8 * metrics["losses"][0], metrics["losses"]
    assert metrics["dropped"]["train"]["foreign_interaction"] == 8  # the Cup only
    assert {"open", "close", "interact", "marker"} <= set(metrics["heldout"]["per_choice"])
    from step_plugins.lite.weights import load

    model = load(tmp_path / "run" / "model.safetensors")
    assert model.config.containers and model.config.categories == ["Bowl", "Fridge"] and model.kind.out_features == 10


class _Fixed(torch.nn.Module):
    """A stand-in network with fixed answers: ``choice``, marker row 0 and container ``category``."""

    def __init__(self, choice: int, category: int) -> None:
        super().__init__()
        self.choice, self.category = choice, category

    def forward(self, batch, facts=None):
        n = batch["heat"].shape[0]
        kind, container = torch.zeros(n, 10), torch.zeros(n, 4)
        kind[:, self.choice], container[:, self.category] = 5.0, 5.0
        return {"kind": kind, "markers": torch.zeros(n, 3), "container": container}


def test_an_opening_counts_as_right_only_with_its_category_and_its_category_is_in_the_loss():
    import numpy as np

    from step_plugins.lite.dataset import LiteArrays
    from step_plugins.lite.features import OPEN
    from step_plugins.lite.train import _decision_loss, correct_rows

    empty = np.zeros(0, dtype=np.int64)
    arrays = LiteArrays(inputs={"heat": np.zeros((2, 1), np.float16)}, kind=np.array([OPEN, OPEN]), marker=np.array([-1, -1]),
                        known=np.zeros((2, 2), np.int64), sector=np.array([-1, -1]), episode=np.array(["a", "b"]),
                        where=np.zeros((2, 2, 1), np.float16), where_have=np.zeros((2, 2), bool),
                        where_cells=np.zeros((2, 2, 1), bool), direction_row=empty,
                        direction_heat=np.zeros((0, 1, 1), np.float16), direction_sector=empty, dropped={},
                        container=np.array([2, 3]))
    right, loss = correct_rows(_Fixed(OPEN, 2), arrays, torch.device("cpu"))
    assert right.tolist() == [True, False]
    assert correct_rows(_Fixed(OPEN - 1, 2), arrays, torch.device("cpu"))[0].tolist() == [False, False]
    out = _Fixed(OPEN, 2)({"heat": torch.zeros(2, 1)})
    kind, marker = torch.tensor([OPEN, OPEN]), torch.tensor([-1, -1])
    assert float(_decision_loss(out, kind, marker, torch.tensor([2, 2]))) < float(_decision_loss(out, kind, marker, torch.tensor([2, 3])))
    assert loss == pytest.approx(float(_decision_loss(out, kind, marker, torch.tensor([2, 3]))))


def test_weighing_the_container_choices_raises_the_openings_share_of_the_kind_loss():
    """With ``loss.container_choices`` an opening the network misses costs more than a missed move."""
    from step_plugins.lite.features import OPEN
    from step_plugins.lite.train import _decision_loss

    out = _Fixed(1, 2)({"heat": torch.zeros(2, 1)})  # answers MoveAhead, RotateLeft its second best
    out["kind"][:, 2] = 3.0
    kind, marker, container = torch.tensor([OPEN, 2]), torch.tensor([-1, -1]), torch.tensor([2, -1])
    weights = torch.ones(10)
    weights[OPEN] = 8.0
    plain = float(_decision_loss(out, kind, marker, container))
    weighed = float(_decision_loss(out, kind, marker, container, weights))
    per_row = torch.nn.functional.cross_entropy(out["kind"], kind, reduction="none")
    rest = plain - float(per_row.mean())  # the container head's part, the same in both
    assert weighed - rest == pytest.approx(float(8 * per_row[0] + per_row[1]) / 9, rel=1e-5)
    assert weighed > plain


def test_a_walk_counts_as_right_only_with_its_destination_and_its_class_can_be_weighed():
    import numpy as np

    from step_plugins.lite.dataset import LiteArrays
    from step_plugins.lite.features import NAVIGATE, OPEN
    from step_plugins.lite.model import LiteConfig
    from step_plugins.lite.train import _decision_loss, _fit, correct_rows
    from step_plugins.lite.train_params import LiteTrainRecipe

    class Walker(_Fixed):
        """Always walks, to the destination ``category``."""

        def forward(self, batch, facts=None):
            n = batch["heat"].shape[0]
            kind, destination = torch.zeros(n, NAVIGATE + 1), torch.zeros(n, 4)
            kind[:, self.choice], destination[:, self.category] = 5.0, 5.0
            return {"kind": kind, "markers": torch.zeros(n, 3), "destination": destination}

    empty = np.zeros(0, dtype=np.int64)
    arrays = LiteArrays(inputs={"heat": np.zeros((2, 1), np.float16)}, kind=np.array([NAVIGATE, NAVIGATE]),
                        marker=np.array([-1, -1]), known=np.zeros((2, 2), np.int64), sector=np.array([-1, -1]),
                        episode=np.array(["a", "b"]), where=np.zeros((2, 2, 1), np.float16),
                        where_have=np.zeros((2, 2), bool), where_cells=np.zeros((2, 2, 1), bool), direction_row=empty,
                        direction_heat=np.zeros((0, 1, 1), np.float16), direction_sector=empty, dropped={},
                        container=np.array([2, 3]))
    assert correct_rows(Walker(NAVIGATE, 2), arrays, torch.device("cpu"))[0].tolist() == [True, False]
    out = Walker(NAVIGATE, 2)({"heat": torch.zeros(2, 1)})
    kind, marker = torch.tensor([NAVIGATE, NAVIGATE]), torch.tensor([-1, -1])
    assert float(_decision_loss(out, kind, marker, torch.tensor([2, 2]))) < float(_decision_loss(out, kind, marker, torch.tensor([2, 3])))
    recipe = LiteTrainRecipe.model_validate({"trainer": "step_lite", "name": "t", "data": {"dataset": "d"},
                                             "model": {"containers": True, "navigate": True},
                                             "loss": {"container_choices": 8.0, "navigate_choice": 4.0}})
    config = LiteConfig(categories=["Bowl"], width=8, hidden=16, containers=True, navigate=True)
    weights = _fit(recipe, arrays, config, torch.device("cpu"), np.random.default_rng(0)).choice_weights
    assert weights.tolist() == [1.0] * OPEN + [8.0, 8.0, 4.0]


def test_a_run_started_from_earlier_weights_continues_from_them(lite_dataset, tmp_path):
    """``init.weights``: a run that starts from a trained network and barely moves it (a tiny
    learning rate) decides as that network does; a fresh one does not (and has a higher loss), and the run records where
    it started, in metrics.json and in the weights file."""
    from step_plugins.lite.weights import _header, sha256

    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'first'}", "epochs=6")
    assert code == 0, err
    first = json.loads((tmp_path / "first" / "metrics.json").read_text())
    weights = tmp_path / "first" / "model.safetensors"
    runs = {}
    for name, start in (("warm", [f"init.weights={weights}", f"init.sha256={sha256(weights)}"]), ("fresh", [])):
        code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / name}", "epochs=1",
                                   "lr=1.0e-9", *start)
        assert code == 0, err
        runs[name] = json.loads((tmp_path / name / "metrics.json").read_text())
    assert first["heldout"]["accuracy"] > runs["fresh"]["heldout"]["accuracy"]
    assert runs["warm"]["heldout"]["accuracy"] == first["heldout"]["accuracy"]
    # (the loss moves a little: batch norm's running statistics follow the new pass)
    assert runs["warm"]["heldout"]["loss"] < runs["fresh"]["heldout"]["loss"]
    assert runs["warm"]["init"] == {"weights": str(weights), "sha256": first["sha256"]}
    assert runs["fresh"]["init"] is None
    assert _header(tmp_path / "warm" / "model.safetensors")["extra"]["init_sha256"] == first["sha256"]
    assert "init_sha256" not in _header(weights)["extra"]


def test_a_start_from_another_network_or_a_changed_file_exits_2_naming_init(lite_dataset, tmp_path):
    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'first'}", "epochs=1")
    assert code == 0, err
    weights = tmp_path / "first" / "model.safetensors"
    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'wider'}", "epochs=1",
                               f"init.weights={weights}", "model.width=24")
    assert code == 2 and "init.weights" in err and "model.width (the weights: 16)" in err and "Traceback" not in err
    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'hash'}", "epochs=1",
                               f"init.weights={weights}", f"init.sha256={'f' * 64}")
    assert code == 2 and "init.weights" in err and "expected " + "f" * 64 in err and "Traceback" not in err


def _interact_accuracy(weights: Path, dataset: Path) -> tuple[float, float]:
    """How often the argmax choice is interact exactly where the label is, over both parts; and
    the majority rate of that yes/no."""
    import numpy as np

    from step_plugins.lite.dataset import build
    from step_plugins.lite.features import INTERACT
    from step_plugins.lite.train import _tensors
    from step_plugins.lite.weights import load

    model = load(weights)
    model.eval()
    right, labels = [], []
    for part in ("train", "heldout"):
        arrays = build(dataset, part, model.config.categories)
        with torch.no_grad():
            out = model(_tensors(arrays, np.arange(len(arrays)), torch.device("cpu")))
        says = (out["kind"].argmax(dim=1).numpy() == INTERACT)
        truth = arrays.kind == INTERACT
        right.append(says == truth)
        labels.append(truth)
    truth = np.concatenate(labels)
    return float(np.concatenate(right).mean()), float(max(truth.mean(), 1 - truth.mean()))


def test_the_sight_part_learns_to_interact_within_reach_which_nothing_else_tells(sight_dataset, tmp_path):
    accuracy = {}
    for sight in ("true", "false"):
        code, _, err = _step_train(f"data.dataset={sight_dataset}", f"out_dir={tmp_path / sight}", "epochs=25",
                                   f"model.sight={sight}", "data.eval_part=train")  # 16 held-out rows pick epochs badly
        assert code == 0, err
        accuracy[sight], majority = _interact_accuracy(tmp_path / sight / "model.safetensors", sight_dataset)
    assert accuracy["true"] >= 0.9 and accuracy["true"] > majority + 0.15, (accuracy, majority)
    assert accuracy["true"] > accuracy["false"] + 0.1, (accuracy, majority)


def test_the_sight_part_on_a_dataset_made_before_meta_sight_exits_2_naming_the_field(lite_dataset, tmp_path):
    code, _, err = _step_train(f"data.dataset={lite_dataset}", f"out_dir={tmp_path / 'run'}", "model.sight=true")
    assert code == 2 and "data.dataset" in err and "meta.sight" in err and "Traceback" not in err, err
