"""A minimal client for OpenAI-compatible chat-completions servers (vLLM, SGLang, ...).

Standard library only. ``POST {base_url}/chat/completions`` with images as
``data:image/png;base64`` URLs. The API key is read from the environment variable named by
``api_key_env`` at each request and is never stored, logged, or put into an error message.
429, 5xx, connection errors and timeouts are retried ``max_retries`` times with exponential
backoff (a ``Retry-After`` header is honoured, up to 60 s).
"""

from __future__ import annotations

import base64
import io
import json
import logging
import os
import socket
import time
import urllib.error
import urllib.request
from typing import Any

import numpy as np

from .chat import Completion
from .params import GenerationParams, OpenAIBackendParams
from .prompts import Prompt

log = logging.getLogger(__name__)

RETRY_STATUS = frozenset({408, 409, 429, 500, 502, 503, 504})


class BackendError(RuntimeError):
    """The server could not give an answer (after the allowed retries)."""


def png_data_url(image: np.ndarray) -> str:
    """``image`` (H×W×3 uint8) as a ``data:image/png;base64,...`` URL."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image[..., :3], dtype=np.uint8)).save(buffer, format="PNG", compress_level=1)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def chat_body(prompt: Prompt, model: str, generation: GenerationParams, seed: int) -> dict[str, Any]:
    """The JSON body of a chat-completions request for ``prompt``."""
    messages = []
    for message in prompt.messages:
        parts = message["content"]
        if all(part["type"] == "text" for part in parts):
            content: Any = "\n".join(part["text"] for part in parts)
        else:
            content = [
                {"type": "image_url", "image_url": {"url": png_data_url(part["image"])}}
                if part["type"] == "image"
                else {"type": "text", "text": part["text"]}
                for part in parts
            ]
        messages.append({"role": message["role"], "content": content})
    body = {
        "model": model,
        "messages": messages,
        "max_tokens": generation.max_new_tokens,
        "temperature": generation.temperature,
        "top_p": generation.top_p,
        "seed": seed,
    }
    if generation.top_k:
        body["top_k"] = generation.top_k  # a vLLM / SGLang extension of the API
    return body


def _message_text(content: Any) -> str:
    if isinstance(content, str):
        return content
    if isinstance(content, list):
        return "".join(str(p.get("text", "")) for p in content if isinstance(p, dict))
    return ""


class OpenAIChatBackend:
    """Sends prompts to one served model."""

    def __init__(self, params: OpenAIBackendParams) -> None:
        self.params = params
        self.url = params.base_url.rstrip("/") + "/chat/completions"

    def __repr__(self) -> str:
        return f"OpenAIChatBackend(url={self.url!r}, model={self.params.model!r})"

    def _scrub(self, text: str) -> str:
        key = os.environ.get(self.params.api_key_env, "")
        return text.replace(key, "***") if key else text

    def _request(self, data: bytes) -> urllib.request.Request:
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        key = os.environ.get(self.params.api_key_env)
        if key:
            headers["Authorization"] = f"Bearer {key}"
        return urllib.request.Request(self.url, data=data, headers=headers, method="POST")

    def post(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST ``body`` and return the decoded JSON answer, retrying transient failures."""
        data = json.dumps(body).encode("utf-8")
        attempts = self.params.max_retries + 1
        last = ""
        for attempt in range(attempts):
            delay = self.params.backoff_s * (2**attempt)
            try:
                with urllib.request.urlopen(self._request(data), timeout=self.params.timeout_s) as response:
                    return json.loads(response.read().decode("utf-8"))
            except urllib.error.HTTPError as exc:
                try:
                    detail = exc.read()[:300].decode("utf-8", "replace")
                except OSError:
                    detail = ""
                last = f"HTTP {exc.code} {exc.reason}: {detail}"
                if exc.code not in RETRY_STATUS:
                    break
                retry_after = exc.headers.get("Retry-After") if exc.headers else None
                if retry_after and retry_after.replace(".", "", 1).isdigit():
                    delay = min(float(retry_after), 60.0)
            except (TimeoutError, socket.timeout):
                last = f"timed out after {self.params.timeout_s:g} s"
            except urllib.error.URLError as exc:
                reason = exc.reason
                if isinstance(reason, (TimeoutError, socket.timeout)):
                    last = f"timed out after {self.params.timeout_s:g} s"
                else:
                    last = f"connection failed: {reason}"
            except (ConnectionError, OSError) as exc:
                last = f"connection failed: {exc}"
            except json.JSONDecodeError as exc:
                last = f"the answer is not JSON: {exc}"
                break
            if attempt + 1 < attempts:
                log.warning("%s: %s; retry %d/%d in %.1f s", self.url, self._scrub(last), attempt + 1,
                            attempts - 1, delay)
                time.sleep(delay)
        raise BackendError(
            self._scrub(f"chat completion at {self.url} failed after {attempt + 1} attempt(s): {last}")
        )

    def complete(self, prompt: Prompt, generation: GenerationParams, seed: int) -> Completion:
        started = time.perf_counter()
        answer = self.post(chat_body(prompt, self.params.model, generation, seed))
        try:
            text = _message_text(answer["choices"][0]["message"].get("content"))
        except (KeyError, IndexError, TypeError, AttributeError) as exc:
            raise BackendError(f"unexpected answer from {self.url}: no choices[0].message ({exc!r})") from exc
        usage = answer.get("usage") or {}
        return Completion(
            text=text,
            tokens_in=int(usage.get("prompt_tokens") or 0),
            tokens_out=int(usage.get("completion_tokens") or 0),
            latency_ms=(time.perf_counter() - started) * 1000.0,
        )

    def close(self) -> None:
        """Nothing to release: each request opens its own connection."""
