"""Stage kinds: the episode loop's eight, and the kinds plugins declare in ``step_register_kinds``.

A kind is a name, the methods every stage of it must have, and one line for ``step-run
plugins``. The core declares only what the episode loop runs (:data:`~step_framework.stages.STAGE_KINDS`);
any other kind (the data engine's ``teacher``, a ``trainer``) is declared by the plugin that
builds its stages, and the registry then accepts stages of it from any plugin.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from .errors import UserError
from .stages import STAGE_KINDS, STAGE_PROTOCOLS, methods_of

#: Who declares the loop's kinds, in ``step-run plugins`` and error messages.
CORE = "step_framework"


@dataclass(frozen=True)
class KindSpec:
    """One stage kind.

    Attributes:
        name: what ``registry.add(kind, ...)`` and recipes call it.
        methods: the methods every stage of the kind must have.
        summary: one line for ``step-run plugins``.
        plugin: the plugin that declared it (:data:`CORE` for the loop's eight).
    """

    name: str
    methods: tuple[str, ...]
    summary: str
    plugin: str


def _first_line(text: str | None) -> str:
    return (text or "").strip().splitlines()[0] if text and text.strip() else ""


class KindRegistry:
    """Every kind a stage may have: the loop's first, then the declared ones in declaration order."""

    def __init__(self) -> None:
        self._kinds: dict[str, KindSpec] = {
            kind: KindSpec(kind, tuple(methods_of(STAGE_PROTOCOLS[kind])), _first_line(STAGE_PROTOCOLS[kind].__doc__), CORE)
            for kind in STAGE_KINDS
        }
        self.current_plugin = "?"

    def add(self, name: str, methods: type | Sequence[str], summary: str) -> None:
        """Declare kind ``name``: its stages must have ``methods`` (names, or a ``Protocol`` class
        whose public methods they are); ``summary`` is one line. A kind declared twice is an error."""
        where = f"plugin {self.current_plugin} declares kind {name!r}"
        if not (name.isidentifier() and name.islower()):
            raise UserError(f"{where}: a kind is a lower-case identifier", hint="e.g. 'trainer' or 'teacher'")
        if name in self._kinds:
            other = self._kinds[name].plugin
            raise UserError(f"{where}, which {'the episode loop has' if other == CORE else f'plugin {other} declared'}",
                            hint="register stages of the existing kind instead, or give the new kind another name")
        names = tuple(methods_of(methods)) if isinstance(methods, type) else tuple(methods)
        if not names or not all(isinstance(m, str) and m.isidentifier() for m in names):
            raise UserError(f"{where} with methods {methods!r}",
                            hint="name the methods every stage of the kind has, e.g. methods=('train',), or pass a Protocol")
        if not summary.strip() or "\n" in summary.strip():
            raise UserError(f"{where} without a one-line summary", hint="summary='what a stage of this kind does'")
        self._kinds[name] = KindSpec(name, tuple(sorted(names)), summary.strip(), self.current_plugin)

    def get(self, name: str, where: str = "") -> KindSpec:
        """Kind ``name``; a kind no plugin declared is a :class:`UserError` (``where`` prefixes it)."""
        spec = self._kinds.get(name)
        if spec is not None:
            return spec
        close = difflib.get_close_matches(name, list(self._kinds), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise UserError(
            f"{where}unknown kind '{name}' (no installed plugin declares it)",
            hint=f"{hint}kinds are: {', '.join(self._kinds)}; a plugin declares a new kind in its "
            "step_register_kinds hook (docs/hooks.md)",
        )

    def methods(self, name: str) -> list[str]:
        """The methods a stage of kind ``name`` must have."""
        return list(self.get(name).methods)

    def names(self) -> list[str]:
        """Every kind, the loop's first, then in declaration order."""
        return list(self._kinds)

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    def __iter__(self) -> Iterator[KindSpec]:
        return iter(self._kinds.values())
