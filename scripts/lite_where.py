"""Where-to-look quality: a STEP-lite where head against the priors train layouts give.

On the Stream A samples of ``--eval`` datasets (by default the held-out part of the training
dataset; add a ``valid_unseen`` dataset for unseen layouts), for the subgoal's target: the mean
probability mass on the cells that really hold an instance, top-1/5/10 recall and the NLL of
that mass, on all samples and split by whether the target is known (in view or on the map).

Rows: ``uniform`` (every cell alike); ``frequency`` (per category, how often each cell held an
instance on the train part); ``usual places`` (that, times how much more often the category
sat in cells showing each map label than elsewhere, counted on the train part); the model.

    .venv/bin/python scripts/lite_where.py data/stepcot --weights runs/train/step-lite-search/model.safetensors \
        --eval data/stepcot:heldout data/stepcot-valid_unseen:train data/stepcot-valid_unseen:heldout
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from step_plugins.lite.dataset import LiteArrays, build, categories_of
from step_plugins.lite.train import where_probabilities
from step_plugins.lite.weights import load
from step_plugins.lite.where import GRID, FrequencyPrior, quality


def fit_prior(train: LiteArrays, n_categories: int) -> FrequencyPrior:
    prior = FrequencyPrior(n_categories)
    for i in np.flatnonzero(train.where_have[:, 0]):
        prior.add(int(train.inputs["tokens"][i, 1]), train.where[i, 0].astype(np.float64), train.where_cells[i, 0],
                  train.inputs["label_cats"][i], train.inputs["label_uv"][i])
    return prior


def rows(arrays: LiteArrays, prior: FrequencyPrior, model: torch.nn.Module | None) -> dict[str, np.ndarray]:
    n = len(arrays)
    cats = arrays.inputs["tokens"][:, 1]
    out = {"uniform": np.full((n, GRID * GRID), 1.0 / (GRID * GRID)),
           "frequency": np.stack([prior.predict(int(c)) for c in cats]),
           "usual places": np.stack([prior.predict(int(c), arrays.inputs["label_cats"][i], arrays.inputs["label_uv"][i])
                                     for i, c in enumerate(cats)])}
    if model is not None:
        out["model"] = where_probabilities(model, arrays, torch.device("cpu"))[:, 0]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", help="the training dataset (its train part fits the priors)")
    parser.add_argument("--weights", default=None, help="weights with a where head (none: the priors only)")
    parser.add_argument("--eval", nargs="*", default=None, help="dataset:part to evaluate on (default: dataset:heldout)")
    args = parser.parse_args()
    model = load(args.weights) if args.weights else None
    categories = model.config.categories if model is not None else categories_of(args.dataset)
    prior = fit_prior(build(args.dataset, "train", categories), len(categories) + 1)
    report = {}
    for spec in args.eval or [f"{args.dataset}:heldout"]:
        path, part = spec.rsplit(":", 1)
        arrays = build(path, part, categories)
        cells = arrays.where_cells[:, 0]
        known = arrays.known[:, 0] == 1
        report[spec] = {name: {"all": quality(p, cells), "known": quality(p[known], cells[known]),
                               "unknown": quality(p[~known], cells[~known])}
                        for name, p in rows(arrays, prior, model).items()}
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
