"""The worker thread budget: the recipe's run.threads, else the cores shared among workers."""

from __future__ import annotations

import pytest

from step_framework import threads
from step_framework.errors import UserError
from step_framework.recipe import load_recipe


@pytest.mark.parametrize(("cores", "workers", "expected"), [(2, 1, 2), (2, 2, 1), (8, 3, 2), (2, 5, 1), (1, 1, 1)])
def test_cores_are_shared_among_workers(monkeypatch, cores, workers, expected):
    monkeypatch.setattr(threads, "available_cores", lambda: cores)
    assert threads.thread_budget(None, workers) == expected


def test_the_recipe_setting_wins(monkeypatch):
    monkeypatch.setattr(threads, "available_cores", lambda: 2)
    assert threads.thread_budget(3, 2) == 3


def test_available_cores_is_this_process_affinity():
    assert 1 <= threads.available_cores()


def test_recipe_rejects_zero_threads(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text("name: r\nenvironment: {type: toy_grid}\nrun: {threads: 0}\n")
    with pytest.raises(UserError, match="run.threads"):
        load_recipe(path)
