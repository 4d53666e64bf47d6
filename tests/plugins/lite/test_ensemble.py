"""Several STEP-lite networks deciding as one (``planner.params.ensemble``)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from step_framework.errors import UserError
from step_framework.types import Subgoal
from step_plugins.lite.ensemble import Ensemble, log_probabilities
from step_plugins.lite.params import EnsembleMember, StepLiteParams
from step_plugins.lite.planner import StepLitePlanner, batch_of, load_networks
from step_plugins.lite.weights import load

from .conftest import _train_tiny
from .test_planner import _input


@pytest.fixture(scope="module")
def other_weights(lite_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The network of ``lite_weights`` trained from another seed."""
    return _train_tiny("step-lite", lite_dataset, tmp_path_factory.mktemp("other_weights"), "export=null", "seed=1")


def test_a_row_with_every_entry_ruled_out_stays_ruled_out():
    rows = torch.tensor([[0.0, float("-inf"), 2.0], [float("-inf")] * 3])
    out = log_probabilities(rows)
    assert torch.allclose(out[0].exp().sum(), torch.tensor(1.0)) and out[0, 1] == float("-inf")
    assert torch.isneginf(out[1]).all()


def test_the_ensemble_gives_the_mean_of_its_members_log_probabilities(lite_weights, other_weights):
    first, second = load(lite_weights), load(other_weights)
    planner = StepLitePlanner(first, StepLiteParams(weights=str(lite_weights)))
    batch = batch_of(planner.encode(_input(Subgoal("pickup", "Bowl"))))
    with torch.no_grad():
        a, b, both = first(batch), second(batch), Ensemble([first, second])(batch)
    assert set(both) == set(a)
    for name in ("kind", "markers", "sector"):
        expected = (log_probabilities(a[name]) + log_probabilities(b[name])) / 2
        assert torch.equal(torch.isinf(both[name]), torch.isinf(expected))
        finite = ~torch.isinf(expected)
        assert torch.allclose(both[name][finite], expected[finite])
        assert not torch.allclose(both[name][finite], log_probabilities(a[name])[finite])  # the second one counts
    assert torch.allclose(both["known"], (a["known"] + b["known"]) / 2)


def test_a_network_in_an_ensemble_with_itself_decides_as_it_does_alone(lite_weights):
    alone = StepLitePlanner(load(lite_weights), StepLiteParams(weights=str(lite_weights)))
    params = StepLiteParams(weights=str(lite_weights), ensemble=[EnsembleMember(weights=str(lite_weights))])
    twice = StepLitePlanner(load_networks(params), params)
    assert isinstance(twice.model, Ensemble)
    pi = _input(Subgoal("pickup", "Bowl"))
    assert [alone.decide(pi).decision for _ in range(5)] == [twice.decide(pi).decision for _ in range(5)]


def test_a_member_that_is_another_network_is_refused_naming_its_field(lite_weights, lite_containers_weights):
    params = StepLiteParams(weights=str(lite_weights), ensemble=[EnsembleMember(weights=str(lite_containers_weights))])
    with pytest.raises(UserError, match=r"planner\.params\.ensemble\[0\]\.weights: .* differs in .*containers"):
        load_networks(params)


def test_a_member_whose_hash_differs_is_refused_naming_its_field(lite_weights, other_weights):
    params = StepLiteParams(weights=str(lite_weights), ensemble=[EnsembleMember(weights=str(other_weights), sha256="0" * 64)])
    with pytest.raises(UserError, match=r"planner\.params\.ensemble\[0\]\.weights: .* expected 0{64}"):
        load_networks(params)
