"""The chat backends behind the planners and the decomposer, and their per-process sharing.

A backend (a :class:`~step_plugins.vlm.chat.ChatBackend`) answers a
:class:`~step_plugins.vlm.prompts.Prompt` with a :class:`~step_plugins.vlm.chat.Completion`. Two
exist: ``qwen_vl`` (transformers, in-process) and ``openai`` (an OpenAI-compatible HTTP server).
Stages get theirs from :func:`acquire`, so a planner and a decomposer configured with the same
backend settings share one loaded model (weights are loaded once per process).
"""

from __future__ import annotations

import threading

from pydantic import BaseModel

from step_framework.errors import UserError

from .chat import ChatBackend
from .params import OpenAIBackendParams, QwenVLBackendParams


_lock = threading.Lock()
_shared: dict[str, tuple[ChatBackend, int]] = {}


def _key(params: BaseModel) -> str:
    return f"{type(params).__name__}:{params.model_dump_json()}"


def backend_settings(params: BaseModel) -> QwenVLBackendParams | OpenAIBackendParams:
    """The backend part of a planner's params (drops generation and prompt settings)."""
    if isinstance(params, QwenVLBackendParams):
        return QwenVLBackendParams(**{k: getattr(params, k) for k in QwenVLBackendParams.model_fields})
    if isinstance(params, OpenAIBackendParams):
        return OpenAIBackendParams(**{k: getattr(params, k) for k in OpenAIBackendParams.model_fields})
    raise TypeError(f"not backend params: {type(params).__name__}")


def _create(settings: QwenVLBackendParams | OpenAIBackendParams) -> ChatBackend:
    if isinstance(settings, QwenVLBackendParams):
        if not settings.model:
            raise UserError(
                "the qwen_vl backend needs params.model: a local checkpoint folder or a hub id",
                hint="e.g. `planner.params.model=Qwen/Qwen2.5-VL-7B-Instruct` or a path such as "
                "`planner.params.model=/models/STEP-7B`; see docs/models.md",
            )
        from .qwen_vl import QwenVLBackend

        return QwenVLBackend(settings)
    if not settings.model:
        raise UserError(
            "the openai backend needs params.model: the model name the server serves",
            hint="e.g. `planner.params.model=Qwen/Qwen2.5-VL-7B-Instruct` (what `vllm serve` was given)",
        )
    from .openai_http import OpenAIChatBackend

    return OpenAIChatBackend(settings)


def acquire(settings: QwenVLBackendParams | OpenAIBackendParams) -> ChatBackend:
    """The process-wide backend for ``settings``, created on first use."""
    key = _key(settings)
    with _lock:
        backend, users = _shared.get(key, (None, 0))
        if backend is None:
            backend = _create(settings)
        _shared[key] = (backend, users + 1)
        return backend


def release(settings: QwenVLBackendParams | OpenAIBackendParams) -> None:
    """Drop one user of ``settings``'s backend; the last one closes it."""
    key = _key(settings)
    with _lock:
        backend, users = _shared.get(key, (None, 0))
        if backend is None:
            return
        if users <= 1:
            del _shared[key]
            backend.close()
        else:
            _shared[key] = (backend, users - 1)
