"""User errors: mistakes a user can fix, reported as one message and exit code 2."""

from __future__ import annotations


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


class RunAborted(Exception):
    """The run could not go on (a worker process died or failed to start); written results stay."""
