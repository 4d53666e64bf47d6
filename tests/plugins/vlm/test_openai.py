"""The openai planner against a real HTTP server on 127.0.0.1 started by the test (``server``,
from ``tests/plugins/conftest.py``)."""

from __future__ import annotations

import base64
import io
import logging

import pytest
from PIL import Image

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_plugins.vlm.openai_http import BackendError

REGISTRY = load_plugins().stages
SECRET = "sk-test-0123456789abcdef"


def _planner(server, **params):
    spec = REGISTRY.get("planner", "openai")
    values = {"base_url": server.base_url, "model": "qwen-vl-test", "backoff_s": 0.01, **params}
    return spec.build(spec.params.model_validate(values), BuildContext(seed=0))


def test_request_carries_model_images_and_auth(server, monkeypatch, make_planner_input):
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    server.script = [("ok", "Thought: the apple is ahead.\nDecision: Marker 2")]
    planner = _planner(server)
    planner_input = make_planner_input()
    planner.reset(planner_input.episode)
    reply = planner.decide(planner_input)
    assert reply.decision.describe() == "marker 2" and not reply.parse_failed
    assert reply.reasoning == "the apple is ahead."
    assert (reply.tokens_in, reply.tokens_out) == (1234, 56)
    assert reply.latency_ms > 0
    request = server.requests[0]
    assert request["path"] == "/v1/chat/completions"
    assert request["headers"]["Authorization"] == f"Bearer {SECRET}"
    body = request["body"]
    assert body["model"] == "qwen-vl-test" and body["max_tokens"] == 512 and body["seed"] == 3
    system, user = body["messages"]
    assert system["role"] == "system" and isinstance(system["content"], str)
    images = [p for p in user["content"] if p["type"] == "image_url"]
    assert len(images) == 1
    url = images[0]["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    decoded = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))
    assert decoded.size == (160, 120)
    assert user["content"][-1]["type"] == "text" and "Visible markers: 0, 1, 2" in user["content"][-1]["text"]
    planner.close()


def test_key_variable_is_a_parameter_and_no_key_sends_no_header(server, monkeypatch, make_planner_input):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("MY_VLM_KEY", SECRET)
    _planner(server).decide(make_planner_input())
    _planner(server, api_key_env="MY_VLM_KEY").decide(make_planner_input())
    assert "Authorization" not in server.requests[0]["headers"]
    assert server.requests[1]["headers"]["Authorization"] == f"Bearer {SECRET}"


def test_retries_on_500_then_succeeds(server, monkeypatch, make_planner_input, caplog):
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    server.script = [("status", 500), ("status", 503), ("ok", "Decision: left")]
    caplog.set_level(logging.DEBUG)
    reply = _planner(server, max_retries=2).decide(make_planner_input())
    assert reply.decision.action == "RotateLeft" and not reply.parse_failed
    assert len(server.requests) == 3
    assert "retry 1/2" in caplog.text
    assert SECRET not in caplog.text


def test_retries_are_bounded_and_errors_hide_the_key(server, monkeypatch, make_planner_input, caplog):
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    server.script = [("status", 429)] * 5
    planner = _planner(server, max_retries=2)
    with pytest.raises(BackendError, match=r"failed after 3 attempt\(s\): HTTP 429") as info:
        planner.decide(make_planner_input())
    assert len(server.requests) == 3
    assert SECRET not in str(info.value) and SECRET not in repr(planner.backend)
    assert SECRET not in caplog.text


def test_client_errors_are_not_retried(server, make_planner_input):
    server.script = [("status", 400)]
    with pytest.raises(BackendError, match="HTTP 400"):
        _planner(server).decide(make_planner_input())
    assert len(server.requests) == 1


def test_timeout_is_reported(server, monkeypatch, make_planner_input):
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    server.script = [("sleep", 1.0)]
    with pytest.raises(BackendError, match=r"timed out after 0.2 s") as info:
        _planner(server, timeout_s=0.2, max_retries=0).decide(make_planner_input())
    assert SECRET not in str(info.value)


def test_connection_refused_is_retried_then_reported(make_planner_input):
    spec = REGISTRY.get("planner", "openai")
    params = spec.params(base_url="http://127.0.0.1:9/v1", model="m", max_retries=1, backoff_s=0.01)
    with pytest.raises(BackendError, match=r"2 attempt\(s\): connection failed"):
        spec.build(params, BuildContext(seed=0)).decide(make_planner_input())


def test_model_name_is_required(server):
    with pytest.raises(UserError, match=r"needs params\.model"):
        _planner(server, model="")


def test_decomposer_uses_the_same_client(server, environment_stub):
    from step_framework.types import EpisodeSpec
    from step_plugins.sapien_env.vocabulary import VOCABULARY

    server.script = [("ok", "1. navigate Potato\n2. pickup Potato\n3. heat Potato\n4. navigate CounterTop\n"
                            "5. put Potato on CounterTop")]
    spec = REGISTRY.get("task_decomposer", "vlm")
    params = spec.params.model_validate(
        {"backend": "openai", "openai": {"base_url": server.base_url, "model": "qwen-vl-test"}}
    )
    decomposer = spec.build(params, BuildContext(seed=0, stages={"environment": environment_stub}))
    subgoals = decomposer.decompose(EpisodeSpec("e", "pick_heat_then_place_in_recep", "Heat a potato."))
    assert [s.action for s in subgoals][:3] == ["navigate", "pickup", "navigate"]
    assert subgoals[2:11] == VOCABULARY.expand("heat", "Potato")  # the environment's expansion
    assert len(subgoals) == 2 + 9 + 2 and subgoals[-1].receptacle == "CounterTop"
    body = server.requests[0]["body"]
    assert body["max_tokens"] == 256 and "Heat a potato." in body["messages"][1]["content"]
    decomposer.close()
