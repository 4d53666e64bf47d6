"""A tiny random STEP checkpoint for tests: the tiny Qwen2.5-VL of :mod:`step_plugins.vlm.tiny`
turned into a STEP checkpoint by :func:`~step_plugins.learning.checkpoint.init_step_checkpoint`,
so it goes through exactly the path a real one takes."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from step_plugins.vlm.tiny import build_tiny_qwen_vl

from .checkpoint import init_step_checkpoint


def build_tiny_step(path: str | Path, seed: int = 0, answer: str | None = None) -> Path:
    """Write a tiny STEP checkpoint to ``path`` (``answer``: a scripted greedy answer, as in
    :func:`~step_plugins.vlm.tiny.build_tiny_qwen_vl`)."""
    with tempfile.TemporaryDirectory(prefix="tiny-qwen-") as base:
        build_tiny_qwen_vl(Path(base) / "base", seed=seed, answer=answer)
        return init_step_checkpoint(Path(base) / "base", Path(path))


def main(argv: list[str] | None = None) -> int:
    """``python -m step_plugins.learning.tiny OUT_DIR``: write a tiny STEP checkpoint."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m step_plugins.learning.tiny OUT_DIR", file=sys.stderr)
        return 2
    print(build_tiny_step(Path(args[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
