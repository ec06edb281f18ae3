"""The openai backend against a scripted local chat-completions server (real `openai` client)."""

from __future__ import annotations

import base64
import json
import time
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from vlm_helpers import ROBODESK_SPACE, SECRET, ChatServer, Reply, goal_task, lang_task, make_obs

from vlmpc.types import GOAL_STEP, Observation
from vlmpc.vlm import (
    CostWeight,
    DirectionProposal,
    FallbackVLM,
    Localization,
    VLMInvalidReply,
    VLMTimeout,
    VLMUnavailable,
)
from vlmpc.vlm.openai_compat import OpenAICompatConfig, OpenAICompatVLM

DIRECTION = {
    "reasoning": "the red button is left of the gripper",
    "target": "red button",
    "signs": {"dx": -1, "dy": 0, "dz": 1, "wrist": 0},
    "gripper": 1,
    "done": False,
}


def backend(server: ChatServer, env: str, **kw: Any) -> OpenAICompatVLM:
    fields: dict[str, Any] = {
        "model": "test-vl",
        "provider": "vllm",
        "base_url": server.url,
        "api_key_env": env,
        "timeout_s": 2.0,
        "retry_backoff_s": 0.01,
        **kw,
    }
    return OpenAICompatVLM(OpenAICompatConfig(**fields))


def test_valid_json_direction_and_request_shape(chat_server: ChatServer, secret_env: str) -> None:
    chat_server.push(Reply(json.dumps(DIRECTION)))
    vlm = backend(chat_server, secret_env)
    reply = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert reply == DirectionProposal(
        signs={"dx": -1, "dy": 0, "dz": 1, "wrist": 0},
        gripper=1,
        target="red button",
        text=json.dumps(DIRECTION),  # the raw reply, kept for the viewer
    )
    (req,) = chat_server.requests
    assert chat_server.headers[0]["authorization"] == f"Bearer {SECRET}"
    assert req["model"] == "test-vl" and req["temperature"] == 0.0 and req["max_tokens"] == 400
    assert req["response_format"]["type"] == "json_schema"
    assert req["response_format"]["json_schema"]["strict"] is True
    text, image = req["messages"][0]["content"]
    assert "push the red button" in text["text"] and '"dx"' in text["text"]
    url = image["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    assert base64.b64decode(url.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_goal_image_is_sent_second(chat_server: ChatServer, secret_env: str) -> None:
    said = '{"reasoning": "one button", "w_pixel": 1}'
    chat_server.push(Reply(said))
    vlm = backend(chat_server, secret_env)
    assert vlm.choose_weight(make_obs(), goal_task()) == CostWeight(w_pixel=1.0, text=said)
    content = chat_server.requests[0]["messages"][0]["content"]
    assert [c["type"] for c in content] == ["text", "image_url", "image_url"]


def test_language_only_weight_needs_no_call(chat_server: ChatServer, secret_env: str) -> None:
    vlm = backend(chat_server, secret_env)
    assert vlm.choose_weight(make_obs(), lang_task()).w_pixel == 0.0
    assert chat_server.requests == []


def test_fenced_json(chat_server: ChatServer, secret_env: str) -> None:
    chat_server.push(
        Reply("Sure! Here you go:\n```json\n" + json.dumps(DIRECTION) + "\n```\nDone.")
    )
    reply = backend(chat_server, secret_env).propose_direction(
        make_obs(), lang_task(), ROBODESK_SPACE
    )
    assert reply.signs["dx"] == -1 and reply.fallback is None


def test_qwen_norm1000_box_strings(chat_server: ChatServer, secret_env: str) -> None:
    text = json.dumps(
        {
            "end_effector": "(100,200),(300,400)",
            "subgoal": {"name": "red button", "box": "<box>(500,500),(600,700)</box>"},
            "interference": [{"name": "ball", "box": [0, 0, 1000, 1000]}],
        }
    )
    chat_server.push(Reply(text))
    loc = backend(chat_server, secret_env, box_format="norm1000").localize(make_obs(), lang_task())
    assert loc.end_effector is not None and loc.subgoal is not None
    np.testing.assert_allclose(loc.end_effector.as_array(), [6.4, 12.8, 19.2, 25.6])
    np.testing.assert_allclose(loc.subgoal.as_array(), [32.0, 32.0, 38.4, 44.8])
    assert loc.subgoal_name == "red button" and loc.interference_names == ("ball",)
    np.testing.assert_allclose(loc.interference[0].as_array(), [0, 0, 64, 64])


def test_qwen25_absolute_pixels_on_resized_image(chat_server: ChatServer, secret_env: str) -> None:
    # 64 px observation sent at 448 px (16 × 28): Qwen2.5-VL answers in pixels of the sent image.
    chat_server.push(Reply('{"end_effector": {"bbox_2d": [70, 140, 210, 280]}, "subgoal": null}'))
    vlm = backend(chat_server, secret_env, box_format="pixel", send_size=448, size_multiple=28)
    loc = vlm.localize(make_obs(), lang_task())
    assert "448 pixels wide" in chat_server.requests[0]["messages"][0]["content"][0]["text"]
    assert loc.end_effector is not None and loc.subgoal is None
    np.testing.assert_allclose(loc.end_effector.as_array(), [10, 20, 30, 40])


def _sent_images(request: dict[str, Any]) -> list[np.ndarray]:
    import cv2

    out = []
    for part in request["messages"][0]["content"][1:]:
        png = base64.b64decode(part["image_url"]["url"].split(",", 1)[1])
        bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        out.append(bgr[:, :, ::-1])
    return out


def test_the_vlm_is_shown_the_camera_frame_and_its_boxes_map_to_the_planner_frame(
    chat_server: ChatServer, secret_env: str
) -> None:
    # A 480 x 640 capture with a 2 px white line the 64 px planner frame cannot show.
    full = np.zeros((480, 640, 3), np.uint8)
    full[:, 300:302] = 255
    obs = Observation(image=np.zeros((64, 64, 3), np.uint8), step=1, vlm_image=full)
    goal_full = np.full((480, 640, 3), 90, np.uint8)
    goal = Observation(image=np.zeros((64, 64, 3), np.uint8), step=GOAL_STEP, vlm_image=goal_full)
    task = replace(goal_task(), goal_view=goal)
    chat_server.push(Reply('{"end_effector": {"bbox_2d": [210, 168, 238, 196]}, "subgoal": null}'))
    loc = backend(chat_server, secret_env, send_size=448).localize(obs, task)
    sent, sent_goal = _sent_images(chat_server.requests[0])
    assert sent.shape == (336, 448, 3) and sent_goal.shape == (336, 448, 3)
    assert sent[:, 205:215].max() > 200 and sent[:, :100].max() == 0  # the line is there
    assert abs(int(sent_goal.mean()) - 90) <= 1
    assert "448 pixels wide" in chat_server.requests[0]["messages"][0]["content"][0]["text"]
    # sent pixels -> planner pixels, x by 64/448 and y by 64/336
    assert loc.end_effector is not None
    np.testing.assert_allclose(loc.end_effector.as_array(), [30, 32, 34, 37.333], atol=1e-3)


def test_without_a_vlm_image_the_planner_frame_is_sent(
    chat_server: ChatServer, secret_env: str
) -> None:
    chat_server.push(Reply(json.dumps(DIRECTION)))
    obs = make_obs()
    backend(chat_server, secret_env, send_size=None).propose_direction(
        obs, lang_task(), ROBODESK_SPACE
    )
    (sent,) = _sent_images(chat_server.requests[0])
    np.testing.assert_array_equal(sent, obs.image)


def test_garbage_gets_one_reask_then_succeeds(chat_server: ChatServer, secret_env: str) -> None:
    chat_server.push(Reply("I think the robot should move left."), Reply(json.dumps(DIRECTION)))
    reply = backend(chat_server, secret_env).propose_direction(
        make_obs(), lang_task(), ROBODESK_SPACE
    )
    assert reply.signs["dx"] == -1
    assert len(chat_server.requests) == 2
    second = chat_server.requests[1]["messages"]
    assert [m["role"] for m in second] == ["user", "assistant", "user"]
    assert "could not be used" in second[2]["content"]


def test_garbage_twice_raises_invalid_and_wrapper_falls_back(
    chat_server: ChatServer, secret_env: str
) -> None:
    chat_server.push(Reply("nope"), Reply('{"signs": {"dx": 2}}'))
    vlm = backend(chat_server, secret_env)
    with pytest.raises(VLMInvalidReply):
        vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert len(chat_server.requests) == 2  # the re-ask is bounded
    chat_server.push(Reply("nope"), Reply("still nope"))
    wrapped = FallbackVLM(vlm)
    reply = wrapped.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert reply.fallback == "zero mean (invalid)"
    assert set(reply.signs.values()) == {0}
    assert wrapped.counts["direction:invalid"] == 1


@pytest.mark.parametrize("status", [429, 500])
def test_http_error_then_success_is_retried(
    chat_server: ChatServer, secret_env: str, status: int
) -> None:
    chat_server.push(Reply(status=status), Reply(json.dumps(DIRECTION)))
    reply = backend(chat_server, secret_env).propose_direction(
        make_obs(), lang_task(), ROBODESK_SPACE
    )
    assert reply.signs["dz"] == 1 and len(chat_server.requests) == 2


@pytest.mark.parametrize("status", [429, 500])
def test_http_error_persisting_ends_in_fallback(
    chat_server: ChatServer, secret_env: str, status: int
) -> None:
    chat_server.default = Reply(status=status)
    vlm = backend(chat_server, secret_env, max_retries=2)
    with pytest.raises(VLMUnavailable):
        vlm.localize(make_obs(), lang_task())
    assert len(chat_server.requests) == 3  # 1 + max_retries
    loc = FallbackVLM(vlm).localize(make_obs(), lang_task())
    assert loc == Localization(None, None, fallback="no boxes (unavailable)")


def test_slow_reply_hits_the_deadline(chat_server: ChatServer, secret_env: str) -> None:
    chat_server.default = Reply(json.dumps(DIRECTION), delay=1.5)
    vlm = backend(chat_server, secret_env, timeout_s=0.4, max_retries=3)
    start = time.monotonic()
    with pytest.raises(VLMTimeout):
        vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert time.monotonic() - start < 1.2  # the deadline covers all attempts
    reply = FallbackVLM(vlm).choose_weight(make_obs(), goal_task())
    assert reply == CostWeight(w_pixel=1.0, fallback="w_D = 1 (timeout)")


def test_unsupported_json_schema_downgrades(chat_server: ChatServer, secret_env: str) -> None:
    chat_server.push(
        Reply("response_format not supported", status=400), Reply(json.dumps(DIRECTION))
    )
    vlm = backend(chat_server, secret_env)
    reply = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert reply.signs["dx"] == -1
    assert chat_server.requests[1]["response_format"] == {"type": "json_object"}
    chat_server.push(Reply(json.dumps(DIRECTION)))
    vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert chat_server.requests[2]["response_format"] == {"type": "json_object"}  # remembered


def test_missing_key_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VLMPC_ABSENT_KEY", raising=False)
    with pytest.raises(ValueError, match="VLMPC_ABSENT_KEY"):
        OpenAICompatVLM(OpenAICompatConfig(model="m", api_key_env="VLMPC_ABSENT_KEY"))


def test_config_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="timeout_s"):
        OpenAICompatConfig(model="m", timeout_s=0)
    with pytest.raises(ValueError, match="box_format"):
        OpenAICompatConfig(model="m", box_format="norm1")  # type: ignore[arg-type]


def test_every_scripted_case_ends_typed_in_the_loop(
    chat_server: ChatServer, secret_env: str
) -> None:
    """A short control loop over all scripted behaviours: never an exception, always typed."""
    script = [
        Reply(json.dumps(DIRECTION)),
        Reply("```json\n" + json.dumps(DIRECTION) + "\n```"),
        Reply('{"end_effector": "(1,2),(3,4)", "subgoal": "(5,6),(7,8)", "interference": []}'),
        Reply("garbage"),
        Reply("more garbage"),
        Reply(status=429),
        Reply(status=500),
        Reply(status=500),
        Reply(json.dumps(DIRECTION), delay=1.0),
    ]
    chat_server.push(*script)
    chat_server.default = Reply("{}")
    vlm = FallbackVLM(
        backend(chat_server, secret_env, timeout_s=0.5, max_retries=1, box_format="norm1000")
    )
    for step in range(1, 8):
        obs = make_obs(seed=step, step=step)
        d = vlm.propose_direction(obs, goal_task(), ROBODESK_SPACE)
        assert isinstance(d, DirectionProposal) and set(d.signs) == {"dx", "dy", "dz", "wrist"}
        loc = vlm.localize(obs, goal_task())
        assert isinstance(loc, Localization)
        w = vlm.choose_weight(obs, goal_task())
        assert isinstance(w, CostWeight)
    assert vlm.stats.fallbacks > 0
    assert vlm.stats.calls == 21


# ---- HTTP 200 with a body that is no chat completion ----------------------------------------


class RawServer:
    """Answers every POST with HTTP 200 and the next scripted (content type, body), then with a
    valid completion of ``DIRECTION``: a proxy or a loaded server in front of the model."""

    def __init__(self, bodies: list[tuple[str, bytes]]) -> None:
        import threading
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

        self.bodies = list(bodies)
        self.count = 0
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:
                self.rfile.read(int(self.headers["Content-Length"]))
                server.count += 1
                if server.bodies:
                    ctype, body = server.bodies.pop(0)
                else:
                    ctype, body = "application/json", json.dumps(_completion(DIRECTION)).encode()
                self.send_response(200)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02}).start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def _completion(answer: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": "chatcmpl-raw",
        "object": "chat.completion",
        "created": 0,
        "model": "test-vl",
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": json.dumps(answer)},
                "finish_reason": "stop",
            }
        ],
    }


BAD_BODIES = {
    "html page": ("text/html", b"<html><body><h1>502 Bad Gateway</h1>\n</body></html>"),
    "not json": ("application/json", b"upstream connect error or disconnect/reset"),
    "cut short": ("application/json", json.dumps(_completion(DIRECTION)).encode()[:90]),
    "empty": ("application/json", b""),
    "a list": ("application/json", b"[1, 2, 3]"),
    "a string": ("application/json", b'"overloaded"'),
    "other object": ("application/json", b'{"status": "queued"}'),
    "no choices": ("application/json", b'{"id": "x", "choices": []}'),
    "choices not a list": ("application/json", b'{"choices": "abc"}'),
    "null message": ("application/json", b'{"choices": [{"index": 0, "message": null}]}'),
}


@pytest.fixture
def raw_server() -> Any:
    servers: list[RawServer] = []

    def make(bodies: list[tuple[str, bytes]]) -> RawServer:
        servers.append(RawServer(bodies))
        return servers[-1]

    yield make
    for s in servers:
        s.close()


@pytest.mark.parametrize("case", sorted(BAD_BODIES))
def test_transport_types_a_body_that_is_no_completion(raw_server: Any, case: str) -> None:
    from vlmpc.vlm.openai_compat import OpenAITransport, TransportError

    server = raw_server([BAD_BODIES[case]])
    transport = OpenAITransport(server.url, "EMPTY")
    request = {"model": "test-vl", "messages": [{"role": "user", "content": "hi"}]}
    with pytest.raises(TransportError) as err:
        transport(request, 2.0)
    assert err.value.kind == "malformed"
    assert str(err.value).startswith("HTTP 200") and "\n" not in str(err.value)
    assert transport(request, 2.0).text == json.dumps(DIRECTION)  # the next answer is fine


@pytest.mark.parametrize("case", ["html page", "not json", "null message"])
def test_a_bad_body_is_retried_within_the_budget(
    raw_server: Any, secret_env: str, case: str
) -> None:
    server = raw_server([BAD_BODIES[case]])
    vlm = backend(server, secret_env, max_retries=2)
    reply = vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert reply.signs["dx"] == -1 and server.count == 2


def test_bad_bodies_persisting_end_typed_and_in_the_fallback(
    raw_server: Any, secret_env: str
) -> None:
    from vlmpc.vlm.errors import VLMMalformedReply

    server = raw_server([BAD_BODIES["html page"]] * 3)
    vlm = backend(server, secret_env, max_retries=2)
    with pytest.raises(VLMMalformedReply, match=r"^direction: HTTP 200 whose body is not a chat"):
        vlm.propose_direction(make_obs(), lang_task(), ROBODESK_SPACE)
    assert server.count == 3  # 1 + max_retries
    assert issubclass(VLMMalformedReply, VLMUnavailable)
    server.bodies = [BAD_BODIES["not json"]] * 3
    loc = FallbackVLM(vlm).localize(make_obs(), lang_task())
    assert loc == Localization(None, None, fallback="no boxes (malformed)")
