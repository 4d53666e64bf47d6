"""Test plugin: declares a kind of its own, ``scorer``, as a learning plugin would declare ``trainer``."""

from __future__ import annotations

from typing import Protocol

from step_framework import hookimpl


class Scorer(Protocol):
    """Scores an episode's result."""

    def score(self, result) -> float: ...


@hookimpl
def step_register_kinds(kinds):
    kinds.add("scorer", Scorer, summary="scores a finished episode")
