"""What a chat backend is: the :class:`ChatBackend` protocol and the :class:`Completion` it returns.

The backends (``qwen_vl``, ``openai_http``) and their pool (``backends``) both import this
module; it imports neither, so the pool can load a backend without the backend importing the
pool back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from .params import GenerationParams
from .prompts import Prompt


@dataclass(frozen=True)
class Completion:
    """One answer: its text and what it cost."""

    text: str
    tokens_in: int
    tokens_out: int
    latency_ms: float


class ChatBackend(Protocol):
    """Anything that answers a prompt."""

    def complete(self, prompt: Prompt, generation: GenerationParams, seed: int) -> Completion: ...

    def close(self) -> None: ...
