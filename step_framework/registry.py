"""The stage registry: every stage a plugin offers, by kind and name, with its params model."""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import pydantic

from .errors import UserError
from .importing import import_attribute
from .kinds import KindRegistry
from .stages import BuildContext

StageFactory = Callable[[pydantic.BaseModel, BuildContext], Any]
#: What ground truth a stage stands in for, as a label (e.g. ``"segmentation"``), or a function
#: of its params giving the label (None when those params use no ground truth).
OracleLabel = str | Callable[[pydantic.BaseModel], str | None] | None


class NoParams(pydantic.BaseModel):
    """Params model of a stage that takes no parameters."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True)
class StageSpec:
    """One registered stage.

    Attributes:
        kind: one of :data:`~step_framework.stages.STAGE_KINDS` or a kind a plugin declared
            (:class:`~step_framework.kinds.KindRegistry`).
        name: the name recipes use in ``type:``.
        factory: ``factory(params, context) -> stage``, or a ``"module:attribute"`` string
            resolved only when the stage is built (keeps registration import-light).
        params: the pydantic model that validates the recipe's ``params:``.
        plugin: name of the plugin that registered it.
        summary: one line for ``step-run plugins``.
        privileged: the stage receives the episode's ground truth (:class:`EpisodeSpec`);
            every other stage sees only the public :class:`Episode`.
        oracle: the oracle setting the stage is (``"segmentation"`` for ground-truth
            perception, ``"goal"`` for ground-truth subgoals), or a function of its params;
            runs list the oracle settings they used next to their numbers.
        reads: the other stage kinds whose params the factory reads in
            ``context.stage_params`` (the ``vlm`` decomposer shares its planner's model); never
            ``environment`` unless privileged (its params rebuild the split).
    """

    kind: str
    name: str
    factory: StageFactory | str
    params: type[pydantic.BaseModel]
    plugin: str
    summary: str = ""
    privileged: bool = False
    oracle: OracleLabel = None
    reads: tuple[str, ...] = ()

    def oracle_label(self, params: pydantic.BaseModel) -> str | None:
        """The oracle setting these params make of the stage (None: no ground truth)."""
        return self.oracle(params) if callable(self.oracle) else self.oracle

    def resolve_factory(self) -> StageFactory:
        if not isinstance(self.factory, str):
            return self.factory
        try:
            return import_attribute(self.factory)
        except (ImportError, AttributeError) as exc:
            raise UserError(
                f"{self.kind} '{self.name}' (plugin {self.plugin}) cannot be loaded from "
                f"'{self.factory}': {exc}",
                hint="reinstall the plugin's package, or check the factory path it registers",
            ) from exc

    def build(self, params: pydantic.BaseModel, context: BuildContext) -> Any:
        return self.resolve_factory()(params, context)


class StageRegistry:
    """Stages by kind and name. Plugins fill it in their ``step_register_stages`` hook; ``kinds``
    holds the kinds it accepts (the loop's, and those declared in ``step_register_kinds``)."""

    def __init__(self, kinds: KindRegistry | None = None) -> None:
        self._specs: dict[tuple[str, str], StageSpec] = {}
        self.kinds = kinds if kinds is not None else KindRegistry()
        self.current_plugin = "?"

    def add(
        self,
        kind: str,
        name: str,
        factory: StageFactory | str,
        params: type[pydantic.BaseModel] = NoParams,
        summary: str = "",
        privileged: bool = False,
        oracle: OracleLabel = None,
        reads: tuple[str, ...] = (),
    ) -> None:
        """Register a stage; a second stage with the same kind and name is an error.

        ``privileged`` stages receive the ground truth of each episode; ``oracle`` labels the
        ground truth a stage stands in for; ``reads`` names the kinds whose params the factory
        reads (see :class:`StageSpec`)."""
        where = f"plugin {self.current_plugin} registers {kind} '{name}': "
        self.kinds.get(kind, where=where)
        for other in reads:
            self.kinds.get(other, where=where + "reads: ")
        if "environment" in reads and not privileged:
            raise UserError(
                f"{where}only privileged stages may read the environment's params (they rebuild the split)",
                hint="read what the agent may know in context.environment_settings, or register it privileged=True",
            )
        if not (isinstance(params, type) and issubclass(params, pydantic.BaseModel)):
            raise UserError(
                f"plugin {self.current_plugin}: {kind} '{name}' params must be a pydantic "
                f"BaseModel subclass, got {params!r}"
            )
        key = (kind, name)
        if key in self._specs:
            other = self._specs[key].plugin
            raise UserError(
                f"{kind} '{name}' is registered twice: by plugin {other} and by plugin "
                f"{self.current_plugin}",
                hint="uninstall one of the two packages, or rename one stage",
            )
        self._specs[key] = StageSpec(
            kind, name, factory, params, self.current_plugin, summary, privileged, oracle, tuple(reads)
        )

    def get(self, kind: str, name: str, where: str = "") -> StageSpec:
        """The stage ``name`` of ``kind``; an unknown name raises a :class:`UserError`."""
        return _lookup(self._specs, kind, name, where)

    def names(self, kind: str) -> list[str]:
        return sorted(name for (k, name) in self._specs if k == kind)

    def __iter__(self) -> Iterator[StageSpec]:
        order = {kind: i for i, kind in enumerate(self.kinds.names())}
        return iter(sorted(self._specs.values(), key=lambda s: (order[s.kind], s.name)))

    def __len__(self) -> int:
        return len(self._specs)


def _lookup(specs: Mapping[tuple[str, str], StageSpec], kind: str, name: str, where: str) -> StageSpec:
    """``specs[(kind, name)]``; an unknown name raises a :class:`UserError` listing the others."""
    spec = specs.get((kind, name))
    if spec is not None:
        return spec
    available = sorted(n for (k, n) in specs if k == kind)
    close = difflib.get_close_matches(name, available, n=1)
    hint = f"did you mean '{close[0]}'?" if close else "install the plugin that provides it"
    raise UserError(
        f"{where}unknown {kind} '{name}' (stage not installed); "
        f"available: {', '.join(available) or 'none'}",
        hint=hint + " (`step-run plugins` lists every installed stage)",
    )


class PublicCatalogue:
    """The registry as a factory that is not privileged sees it: every stage but the
    environments, which hold the ground truth (building one would hand it over), and the
    privileged stages. It keeps a copy of those specs and nothing that leads back to the
    registry, so no attribute of it reaches an environment."""

    __slots__ = ("_specs", "_privileged")

    def __init__(self, registry: StageRegistry) -> None:
        public = {(s.kind, s.name): s for s in registry if s.kind != "environment" and not s.privileged}
        self._specs: Mapping[tuple[str, str], StageSpec] = MappingProxyType(public)
        self._privileged = frozenset((s.kind, s.name) for s in registry if s.privileged)

    def get(self, kind: str, name: str, where: str = "") -> StageSpec:
        if kind == "environment" or (kind, name) in self._privileged:
            what = "an environment" if kind == "environment" else f"the privileged {kind} '{name}'"
            raise UserError(
                f"{where}only privileged stages may build {what}",
                hint="register the stage with privileged=True if it needs the ground truth",
            )
        return _lookup(self._specs, kind, name, where)
