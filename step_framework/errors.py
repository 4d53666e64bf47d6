"""User errors: mistakes a user can fix, reported as one message and exit code 2."""

from __future__ import annotations

import warnings


class UserError(Exception):
    """A mistake in a recipe, an override or the installed plugins.

    The CLI prints ``error: <message>`` and, when given, ``hint: <hint>``, then exits 2
    without a traceback.
    """

    exit_code = 2

    def __init__(self, message: str, hint: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:
        return f"{self.message}\n  hint: {self.hint}" if self.hint else self.message

    def __reduce__(self) -> tuple[type, tuple[str, str]]:  # the hint survives a worker process
        return type(self), (self.message, self.hint)


class RunAborted(Exception):
    """The run could not go on (a worker process died or failed to start); written results stay."""


class StageApiDeprecationWarning(DeprecationWarning):
    """A stage uses a form of the previous stage API that still works for one minor version
    (``CHANGELOG.md`` names the new form); the ``step-*`` commands show it."""


def show_stage_api_deprecations() -> None:
    """Show each :class:`StageApiDeprecationWarning` once per place: Python hides a
    DeprecationWarning raised outside ``__main__``, and a plugin's author would never see it.
    The ``step-*`` commands call it, and so does each worker process of a run."""
    warnings.filterwarnings("default", category=StageApiDeprecationWarning)
