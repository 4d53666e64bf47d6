"""What ``step-train`` asks of a trainer, and what a trainer gives back.

A trainer is registered like a stage, under the ``trainer`` kind, by the plugin that owns it::

    registry.add("trainer", "my_trainer", "my_pkg.train:MyTrainer", params=MyTrainRecipe,
                 summary="...")

``params`` is the trainer's whole recipe schema (a pydantic model with a ``trainer`` field that
accepts the registered name); ``step-train`` reads the recipe's ``trainer:`` (``vlm`` when it is
absent), finds the trainer in the registry, validates the recipe against that schema, builds the
trainer as ``factory(recipe, context)`` and calls its :meth:`Trainer.train`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from .recipe import LoadedRecipe


@dataclass(frozen=True)
class TrainRequest:
    """One ``step-train`` invocation, besides the recipe the trainer was built with.

    Attributes:
        loaded: the recipe as loaded (its ``origin_of`` names the file and key of a mistake,
            its ``to_dict`` is what ``recipe.yaml`` holds).
        resume: continue from the run folder's newest checkpoint (``--resume``).
        overwrite: start an existing run folder again (``--overwrite``).
        stop_after: end after this step with a checkpoint, as a preempted job would.
        show_progress: draw the progress line (off with ``-q``).
        argv: the command line, for ``provenance.json``.
    """

    loaded: LoadedRecipe
    resume: bool = False
    overwrite: bool = False
    stop_after: int | None = None
    show_progress: bool = True
    argv: Sequence[str] = ()


@dataclass(frozen=True)
class TrainOutcome:
    """How a training run ended.

    Attributes:
        run_dir: the run folder.
        summary: lines for people, printed by ``step-train`` (to stderr when interrupted).
        interrupted: stopped early with a checkpoint (``step-train`` exits 130).
    """

    run_dir: Path
    summary: tuple[str, ...] = ()
    interrupted: bool = False


@runtime_checkable
class Trainer(Protocol):
    """A ``trainer`` kind's object: built as ``factory(recipe, context)``, run once."""

    def train(self, request: TrainRequest) -> TrainOutcome:
        """Train as the recipe says; a mistake the user can fix is a ``UserError``. Options a
        trainer does not support (``resume``, ``stop_after``) are refused the same way."""
