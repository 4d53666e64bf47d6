"""Shared by the plugin tests: a scripted OpenAI-compatible chat server on 127.0.0.1; tiny
Qwen2.5-VL and STEP checkpoints (built once per session) and a tiny canonical dataset folder."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from pathlib import Path

import numpy as np
import pytest
from PIL import Image


class FakeServer:
    """An OpenAI-style /v1/chat/completions endpoint that plays back scripted replies."""

    def __init__(self) -> None:
        self.requests: list[dict] = []
        self.script: list[tuple] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output quiet
                pass

            def do_POST(self):
                length = int(self.headers["Content-Length"])
                body = json.loads(self.rfile.read(length))
                server.requests.append({"path": self.path, "headers": dict(self.headers), "body": body})
                step = server.script.pop(0) if server.script else ("ok", "Decision: forward")
                if step[0] == "sleep":
                    time.sleep(step[1])
                    step = ("ok", "Decision: forward")
                if step[0] == "status":
                    payload = json.dumps({"error": {"message": "busy"}}).encode()
                    self.send_response(step[1])
                else:
                    payload = json.dumps({
                        "id": "x", "object": "chat.completion",
                        "choices": [{"index": 0, "message": {"role": "assistant", "content": step[1]},
                                     "finish_reason": "stop"}],
                        "usage": {"prompt_tokens": 1234, "completion_tokens": 56, "total_tokens": 1290},
                    }).encode()
                    self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                try:
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):
                    pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.base_url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture
def server():
    fake = FakeServer()
    yield fake
    fake.close()


# --------------------------------------------------------------------------- tiny STEP models


@pytest.fixture(scope="session")
def tiny_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny stock Qwen2.5-VL checkpoint."""
    from step_plugins.step_model.tiny import build_tiny_qwen_vl

    return build_tiny_qwen_vl(tmp_path_factory.mktemp("tiny_base") / "qwen_vl")


@pytest.fixture(scope="session")
def tiny_step(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from step_plugins.step_model.tiny import build_tiny_step

    return build_tiny_step(tmp_path_factory.mktemp("tiny_step") / "step")


@pytest.fixture(scope="session")
def step_model(tiny_step):
    from step_plugins.step_model.model import StepQwenVLForConditionalGeneration

    return StepQwenVLForConditionalGeneration.from_pretrained(tiny_step).eval()


@pytest.fixture(scope="session")
def step_processor(tiny_step):
    from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor

    return ImageOnlyQwenVLProcessor.from_pretrained(tiny_step)


@pytest.fixture(scope="session")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("dataset")
    images = root / "images" / "ep-0"
    images.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for name, shape in (("t0001-g00-view.png", (60, 80, 3)), ("t0001-g00-map.png", (56, 56, 3)),
                        ("t0001-g00-north.png", (56, 84, 3))):
        Image.fromarray(rng.integers(0, 256, shape, dtype=np.uint8)).save(images / name)
    return root


def make_sample(images: list[str], user: str, answer: str, system: str | None = "You are a household robot.") -> dict:
    messages = [{"role": "system", "content": system}] if system else []
    messages += [
        {"role": "user", "content": "<image>\n" * len(images) + user},
        {"role": "assistant", "content": answer},
    ]
    return {
        "id": "ep-0/t0001/g00/action", "stream": "A" if len(images) == 2 else "B", "type": "action",
        "episode_id": "ep-0", "scene_id": "scene", "task_type": "pick_and_place_simple", "step": 1,
        "subgoal_index": 0, "images": [f"images/ep-0/{name}" for name in images], "messages": messages,
        "label": None, "meta": {},
    }


STREAM_A = make_sample(
    ["t0001-g00-view.png", "t0001-g00-map.png"],
    "Instruction: Put an apple in the fridge.\nWhat is your next action?",
    "Thought: the Apple is on the CounterTop near Marker 3.\nDecision: Marker 3",
)


@pytest.fixture
def stream_a() -> dict:
    return dict(STREAM_A)
