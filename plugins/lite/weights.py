"""STEP-lite weights on disk: one safetensors file, the config in its metadata, checked by hash.

The shipped file is ``plugins/lite/weights/step-lite.safetensors``; :data:`SHIPPED_SHA256`
is its SHA-256, so a planner never runs on weights other than the ones its model card
describes unless a recipe names another file (and, optionally, that file's hash).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import load_file
from safetensors.torch import save as save_bytes

from step_framework.errors import UserError

from .model import LiteConfig, StepLite

FORMAT = "step-lite/1"
#: The format of a file whose model has an optional part on (:attr:`LiteConfig.extended`);
#: one without them is written as FORMAT, byte for byte as before those parts existed.
FORMAT_EXTENDED = "step-lite/2"
METADATA_KEY = "step_lite"
SHIPPED = Path(__file__).with_name("weights") / "step-lite.safetensors"
#: SHA-256 of the shipped weights (docs/step-lite.md says how they were trained).
SHIPPED_SHA256 = "a060f264f311d0e1c4bb6465bb1c33c6548eb14be2af8f6b8e89e4c32b5cfd39"


def sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _serialised(state: dict, header: dict) -> bytes:
    return save_bytes(state, metadata={METADATA_KEY: json.dumps(header, sort_keys=True)})


def sha256_with_extra(path: str | Path, **extra: object) -> str:
    """The SHA-256 ``path`` would have if its metadata's ``extra`` (the training's provenance:
    recipe name, dataset path, ...) held these values: the same tensors and config, so a model
    trained on the same data under another folder name can be compared with its record."""
    with safe_open(str(path), "pt") as fh:
        header = json.loads((fh.metadata() or {}).get(METADATA_KEY, "{}"))
        state = {name: fh.get_tensor(name) for name in fh.keys()}
    header["extra"] = {**header.get("extra", {}), **extra}
    return hashlib.sha256(_serialised(state, header)).hexdigest()


def save(model: StepLite, path: str | Path, extra: dict | None = None) -> str:
    """Write ``model`` to ``path`` (atomically); returns the file's SHA-256."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    # One metadata key: safetensors writes a header's keys in no fixed order, and the file's
    # hash must not depend on it.
    header = {"format": FORMAT_EXTENDED if model.config.extended else FORMAT, "config": model.config.to_dict(),
              "extra": extra or {}}
    partial = path.with_name(f".{path.name}.partial")
    partial.write_bytes(_serialised(state, header))
    partial.chmod(0o644)
    partial.replace(path)
    return sha256(path)


def load(path: str | Path | None = None, expected_sha256: str | None = None, where: str = "planner.params.weights") -> StepLite:
    """The model in ``path`` (default: the shipped weights, checked against :data:`SHIPPED_SHA256`),
    in eval mode. A missing file, a foreign file or a hash mismatch is a UserError naming ``where``."""
    if path is None:
        path, expected_sha256 = SHIPPED, expected_sha256 or SHIPPED_SHA256
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{where}: no STEP-lite weights at {path}",
                        hint="train them with step-train recipes/train/step-lite.yaml, or leave the field out "
                             "for the shipped weights")
    if expected_sha256 and (actual := sha256(path)) != expected_sha256:
        raise UserError(f"{where}: {path} has SHA-256 {actual}, expected {expected_sha256}",
                        hint="the file changed since its hash was recorded; restore it or give its new hash")
    header = _header(path)
    if header.get("format") not in (FORMAT, FORMAT_EXTENDED):
        raise UserError(f"{where}: {path} is not a STEP-lite weights file (format {header.get('format')!r})",
                        hint="name a file step-train wrote for a trainer: step_lite recipe")
    config = LiteConfig(**header["config"])
    model = StepLite(config)
    model.load_state_dict(load_file(str(path)))
    model.eval()
    return model


def _header(path: Path) -> dict:
    try:
        with safe_open(str(path), framework="pt") as fh:
            return json.loads((fh.metadata() or {}).get(METADATA_KEY, "{}"))
    except Exception:  # not a safetensors file at all
        return {}


def header(path: str | Path) -> dict:
    """The saved header: ``format``, ``config`` and ``extra`` ({} for a file that is not one)."""
    return _header(Path(path))


def metadata(path: str | Path) -> dict:
    """The ``extra`` metadata saved with the weights (training provenance)."""
    return header(path).get("extra", {})

