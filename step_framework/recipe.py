"""Recipes: YAML files that name a stage per kind, validated before any episode starts.

A recipe may ``extends:`` one or more parents (paths relative to it); parents are deep-merged
in order, then the child on top (mappings merge key by key, anything else replaces, ``null``
turns a stage off). Command-line overrides ``key.path=value`` (value parsed as YAML) apply
last. Every mistake becomes a :class:`~step_framework.errors.UserError` naming the file and
the key path.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .errors import UserError
from .registry import StageRegistry
from .stages import STAGE_KINDS

KeyPath = tuple[str, ...]


class StageConfig(BaseModel):
    """One stage: its registered name and its parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: str = Field(description="registered stage name (see `step-run plugins`)")
    params: dict[str, Any] = Field(default_factory=dict, description="the stage's parameters")


class RunConfig(BaseModel):
    """How to run the split."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    episodes: int | None = Field(default=None, ge=1, description="first N episodes of the split (all if unset)")
    max_steps: int = Field(
        default=1000, ge=1, description="low-level actions before an episode ends (also caps planner calls)"
    )
    max_failed_actions: int = Field(default=10, ge=1, description="failed actions before an episode ends")
    max_local_steps: int = Field(default=40, ge=1, description="moves the local planner may take per decision")
    out_dir: str | None = Field(default=None, description="run folder (default runs/<name>)")
    workers: int = Field(default=1, ge=1, description="episodes run in this many processes (Ray: tasks at a time)")
    backend: Literal["local", "ray"] = Field(
        default="local", description="where episodes run: local processes, or Ray tasks (`pip install -e .[ray]`)"
    )
    address: str | None = Field(
        default=None,
        description="Ray cluster to join (`auto`, `HOST:6379`, `ray://HOST:10001`); unset: start a local Ray instance",
    )
    record: bool = Field(default=False, description="ask recorder plugins to save per-decision images")
    threads: int | None = Field(
        default=None,
        ge=1,
        description="CPU threads each worker's native pools (software renderer, torch) may use; "
        "unset: this machine's cores divided by workers",
    )

    @model_validator(mode="after")
    def _address_needs_ray(self) -> RunConfig:
        if self.address is not None and self.backend != "ray":
            raise ValueError("address names a Ray cluster: set run.backend: ray (--backend ray), or remove it")
        return self


class Recipe(BaseModel):
    """A whole experiment: one stage per kind, a seed and the run settings."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(description="experiment name (default run folder runs/<name>)")
    seed: int = Field(default=0, description="seed every stage derives its randomness from")
    description: str = Field(default="", description="free text")
    plugins: list[str] = Field(
        default_factory=list,
        description="extra plugin modules (dotted names, or .py paths relative to the recipe)",
    )
    environment: StageConfig
    segmenter: StageConfig | None = None
    marker_prompter: StageConfig | None = None
    mapper: StageConfig | None = None
    map_renderer: StageConfig | None = None
    task_decomposer: StageConfig | None = None
    local_planner: StageConfig | None = None
    planner: StageConfig
    run: RunConfig = Field(default_factory=RunConfig)
    oracle: list[str] = Field(
        default_factory=list,
        description="the oracle settings the stages use (ground truth a deployed agent would not have); "
        "worked out from the registered stages when the recipe is validated, never set by hand",
    )

    def stage(self, kind: str) -> StageConfig | None:
        return getattr(self, kind)

    @property
    def out_dir(self) -> Path:
        return Path(self.run.out_dir or f"runs/{self.name}")


@dataclass
class LoadedRecipe:
    """A validated recipe plus where each key came from (for error messages)."""

    recipe: Recipe
    source: Path
    origins: dict[KeyPath, str] = field(default_factory=dict)
    plugin_modules: list[str] = field(default_factory=list)

    def origin_of(self, path: KeyPath) -> str:
        return _origin_of(self.origins, path, str(self.source))

    def to_dict(self) -> dict[str, Any]:
        """The resolved recipe as plain data (what ``--print-recipe`` and run folders hold)."""
        return self.recipe.model_dump(mode="json")

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False, allow_unicode=True)


# --------------------------------------------------------------------------- YAML files


class _StrictLoader(yaml.SafeLoader):
    """safe_load that refuses a key given twice in one mapping (YAML would keep the last)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"key {key!r} is given twice", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: Path, asked_by: str) -> dict[str, Any]:
    if path.is_dir():
        raise UserError(f"{asked_by}{path} is a folder, not a recipe file", hint="name a .yaml file")
    if not path.is_file():
        raise UserError(
            f"{asked_by}recipe file not found: {path}",
            hint="check the path (extends: paths are relative to the file that names them)",
        )
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=_StrictLoader)  # noqa: S506 (safe loader)
    except RecursionError as exc:
        raise UserError(f"{path}: a YAML alias refers to itself", hint="remove the recursive &anchor / *alias") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise UserError(
            f"{path}{where}: not valid YAML: {problem}",
            hint="check indentation and quoting near that line",
        ) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read recipe: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise UserError(
            f"{path}: a recipe must be a mapping of keys (name, environment, planner, ...), "
            f"got {type(data).__name__}"
        )
    return data


def _replaces(old: Any, new: Any) -> bool:
    """Whether ``new`` replaces ``old`` instead of merging into it.

    Mappings merge, except when they name a different ``type``: a stage's params belong to
    its type, so ``planner: {type: expert}`` over a heuristic planner starts from no params.
    """
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return True
    return "type" in new and "type" in old and new["type"] != old["type"]


def _deep_merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """Mappings merge key by key; anything else in ``top`` replaces what ``base`` had."""
    merged = dict(base)
    for key, value in top.items():
        if key in merged and not _replaces(merged[key], value):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _paths(value: Any, path: KeyPath, origin: str) -> dict[KeyPath, str]:
    """``origin`` for ``path`` and every key path below it."""
    found = {path: origin}
    if isinstance(value, dict):
        for key, sub in value.items():
            found.update(_paths(sub, path + (str(key),), origin))
    return found


def _merge_origins(
    origins: dict[KeyPath, str], top: dict[KeyPath, str], top_data: dict[str, Any], base_data: dict[str, Any]
) -> None:
    """Update ``origins`` for ``top_data`` merged onto ``base_data`` (replaced subtrees lose their keys)."""
    for key_path in sorted(top, key=len):
        if _replaces(_get(base_data, key_path), _get(top_data, key_path)):
            n = len(key_path)
            for known in [p for p in origins if len(p) > n and p[:n] == key_path]:
                del origins[known]
    origins.update(top)


def _origin_of(origins: dict[KeyPath, str], path: KeyPath, default: str) -> str:
    for end in range(len(path), 0, -1):
        if path[:end] in origins:
            return origins[path[:end]]
    return default


def _resolve_extends(
    path: Path, chain: tuple[Path, ...] = (), asked_by: str = ""
) -> tuple[dict[str, Any], dict[KeyPath, str]]:
    """The merged data of ``path`` and its parents, and the file each key path came from."""
    path = path.resolve()
    if path in chain:
        cycle = " -> ".join(str(p) for p in (*chain, path))
        raise UserError(f"cyclic extends: {cycle}", hint="remove one of the extends: entries in that cycle")
    data = read_yaml(path, asked_by)
    parents = data.pop("extends", None)
    if parents is None:
        parents = []
    elif isinstance(parents, str):
        parents = [parents]
    elif not (isinstance(parents, list) and all(isinstance(p, str) for p in parents)):
        raise UserError(f"{path}: extends: expected a path or a list of paths, got {parents!r}")
    merged: dict[str, Any] = {}
    origins: dict[KeyPath, str] = {}
    for parent in parents:
        parent_data, parent_origins = _resolve_extends(path.parent / parent, (*chain, path), f"{path}: extends: ")
        _merge_origins(origins, parent_origins, parent_data, merged)
        merged = _deep_merge(merged, parent_data)
    own: dict[KeyPath, str] = {}
    for key, value in data.items():
        own.update(_paths(value, (str(key),), str(path)))
    _merge_origins(origins, own, data, merged)
    merged = _deep_merge(merged, data)
    return merged, origins


def _nest(path: KeyPath, value: Any) -> dict[str, Any]:
    """``{"a": {"b": value}}`` for path ("a", "b")."""
    for key in reversed(path):
        value = {key: value}
    return value


def _get(data: dict[str, Any], path: KeyPath) -> Any:
    node: Any = data
    for key in path:
        node = node.get(key) if isinstance(node, dict) else None
    return node


# --------------------------------------------------------------------------- overrides


def parse_override(text: str) -> tuple[KeyPath, Any]:
    """``"planner.params.temperature=0.2"`` → (("planner", "params", "temperature"), 0.2)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UserError(
            f"bad override {text!r}: expected KEY.PATH=VALUE",
            hint="for example planner.type=expert or run.episodes=5",
        )
    parts = tuple(key.split("."))
    if any(not p for p in parts):
        raise UserError(f"bad override {text!r}: empty key in {key!r}", hint="use dots between keys: run.episodes=5")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise UserError(
            f"bad override {text!r}: the value is not valid YAML ({exc})",
            hint="quote strings that contain ':' or '#', e.g. run.out_dir='runs/a:b'",
        ) from exc
    return parts, value


def apply_overrides(data: dict[str, Any], overrides: Iterable[str], origins: dict[KeyPath, str]) -> dict[str, Any]:
    """Apply ``key.path=value`` overrides in order; a mapping value merges like ``extends``."""
    data = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        origin = f"command-line override {text!r}"
        node = data
        for depth, key in enumerate(path[:-1]):
            child = node.get(key)
            if child is None:
                child = node[key] = {}
                origins[path[: depth + 1]] = origin
            elif not isinstance(child, dict):
                where = ".".join(path[: depth + 1])
                raise UserError(
                    f"bad override {text!r}: {where} is {child!r}, not a mapping",
                    hint=f"set {where} itself, or check the key path",
                )
            node = child
        key = path[-1]
        if key == "type" and len(path) == 2 and isinstance(node.get("type"), str) and node["type"] != value:
            node.pop("params", None)  # params belong to the old type
        _merge_origins(origins, _paths(value, path, origin), _nest(path, value), _nest(path, node.get(key)))
        if key in node and not _replaces(node[key], value):
            node[key] = _deep_merge(node[key], value)
        else:
            node[key] = value
    return data


# --------------------------------------------------------------------------- validation


def _format_loc(loc: Sequence[Any]) -> KeyPath:
    return tuple(str(part) for part in loc)


def validation_error(
    exc: pydantic.ValidationError, origins: dict[KeyPath, str], default: str, prefix: KeyPath = ()
) -> UserError:
    """A pydantic error as a :class:`UserError` naming the file and key path of each field
    (``prefix`` is the key path of the model that failed, e.g. ``("planner", "params")``)."""
    lines = []
    for err in exc.errors():
        loc = prefix + _format_loc(err["loc"])
        where = _origin_of(origins, loc, default)
        key = ".".join(loc) or "(top level)"
        if err["type"] == "extra_forbidden":
            message = "unknown field"
        elif err["type"] == "missing":
            message = "required field is missing"
        else:
            message = err["msg"]
            if "input" in err and not isinstance(err["input"], dict):
                message += f" (got {err['input']!r})"
        lines.append(f"{where}: {key}: {message}")
    hint = "fix the field(s) above; `step-run plugins` lists stages, `--print-recipe` shows the merged recipe"
    if any(e["type"] == "extra_forbidden" for e in exc.errors()):
        hint = "remove or rename the unknown field(s); check spelling and indentation"
    return UserError("invalid recipe:\n  " + "\n  ".join(lines), hint=hint)


def merged_data(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """A recipe's data as :func:`load_recipe` validates it: its ``extends:`` parents merged and
    ``overrides`` applied, not yet validated (for a command that picks the schema from a field)."""
    data, origins = _resolve_extends(Path(path))
    return apply_overrides(data, overrides, origins)


def load_recipe(path: str | Path, overrides: Sequence[str] = (), model: type[Recipe] = Recipe) -> LoadedRecipe:
    """Read, merge and validate a recipe's own fields (stage params are checked by
    :func:`validate_stages` once plugins are loaded). ``model`` is the recipe's schema: a
    command with more sections (``step-data``) passes its subclass of :class:`Recipe`."""
    source = Path(path)
    data, origins = _resolve_extends(source)
    data = apply_overrides(data, overrides, origins)
    try:
        recipe = model.model_validate(data)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, origins, str(source.resolve())) from None
    modules = [_plugin_module(entry, source, origins) for entry in recipe.plugins]
    # the resolved recipe names plugin files by absolute path, so it runs from any folder
    recipe = recipe.model_copy(update={"plugins": modules})
    return LoadedRecipe(recipe, source, origins, modules)


def with_plugins(loaded: LoadedRecipe, modules: Sequence[str]) -> LoadedRecipe:
    """The recipe with extra plugin modules (``-p``) added, so its frozen copy names them too."""
    extra = [str(Path(m).resolve()) if m.endswith(".py") else m for m in modules]
    merged = list(dict.fromkeys([*loaded.plugin_modules, *extra]))
    recipe = loaded.recipe.model_copy(update={"plugins": merged})
    return LoadedRecipe(recipe, loaded.source, loaded.origins, merged)


def _plugin_module(entry: str, source: Path, origins: dict[KeyPath, str]) -> str:
    if not entry.endswith(".py"):
        return entry
    where = Path(_origin_of(origins, ("plugins",), str(source.resolve())))
    base = where.parent if where.suffix in (".yaml", ".yml") else source.parent
    file = (base / entry).resolve()
    if not file.is_file():
        raise UserError(f"{where}: plugins: file not found: {file}", hint="plugin paths are relative to the recipe")
    return str(file)


def validate_stages(loaded: LoadedRecipe, registry: StageRegistry) -> LoadedRecipe:
    """Check each stage's type against the registry and its params against the stage's
    model; returns the recipe with every params dict completed with defaults."""
    recipe = loaded.recipe
    updates: dict[str, Any] = {}
    oracle: list[str] = []
    for kind in STAGE_KINDS:
        config = recipe.stage(kind)
        if config is None:
            continue
        where = f"{loaded.origin_of((kind, 'type'))}: {kind}.type: "
        spec = registry.get(kind, config.type, where=where)
        try:
            params = spec.params.model_validate(config.params)
        except pydantic.ValidationError as exc:
            raise validation_error(exc, loaded.origins, str(loaded.source.resolve()), (kind, "params")) from None
        updates[kind] = StageConfig(type=config.type, params=params.model_dump(mode="json"))
        label = spec.oracle_label(params)
        if label and label not in oracle:
            oracle.append(label)
    updates["oracle"] = oracle
    return LoadedRecipe(recipe.model_copy(update=updates), loaded.source, loaded.origins, loaded.plugin_modules)


def stage_params(recipe: Recipe, registry: StageRegistry, kind: str) -> BaseModel | None:
    """The validated params model of ``kind``'s stage, or None when the stage is off."""
    config = recipe.stage(kind)
    if config is None:
        return None
    return registry.get(kind, config.type).params.model_validate(config.params)
