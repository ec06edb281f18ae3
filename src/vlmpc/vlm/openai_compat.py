"""VLM backend for any OpenAI-compatible chat-completions server (OpenAI, vLLM, Ollama, DashScope).

One question = one chat request with the filled prompt and the image(s) as base64 PNG data URLs
(current observation first, goal image second when the task has one): each observation's
``vlm_view``, the camera's frame at the resolution a VLM is shown where the robot gives one, with
the boxes of the reply mapped back to the planner's frame. Control-loop rules:

- a per-question deadline ``timeout_s`` covers every attempt, back-off and the re-ask (the SDK's own
  10-minute timeout and retries are switched off);
- HTTP 429/5xx, connection errors, per-attempt timeouts and HTTP 200 bodies that are no chat
  completion (`vlmpc.vlm.openai_transport`) are retried while ``max_retries`` and the deadline
  allow, with a short exponential back-off;
- structured output is asked as ``json_schema`` (strict), and downgraded once per step to
  ``json_object`` and then plain text if the server answers 400 to it; the mode reached is kept;
- an unparsable reply gets one bounded re-ask (``reask``) that quotes the parse error;
- failures raise `VLMError` subclasses; `vlmpc.vlm.fallback.FallbackVLM` turns them into the
  documented fallbacks (`make_vlm` always wraps this backend).

The API key is read from the environment variable ``api_key_env`` at construction, handed to the
SDK client and nowhere else: it is not in the config, the cache key, the cache, the manifest or
the log. The settings are `vlmpc.vlm.openai_config`, the sending `vlmpc.vlm.openai_transport`.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

import numpy as np

import vlmpc.vlm.parsing as parsing
import vlmpc.vlm.prompts as prompts
from vlmpc.types import ActionSpace, Observation, Task, goal_observation
from vlmpc.vlm.base import CostWeight, DirectionProposal, Localization, VLMStats
from vlmpc.vlm.cache import CacheEntry, CallLog, VLMCache, image_digest, request_key
from vlmpc.vlm.errors import VLMInvalidReply, VLMMalformedReply, VLMTimeout, VLMUnavailable
from vlmpc.vlm.images import data_url, prepare_image

# The settings and the transport live in their own modules; their names stay importable here.
from vlmpc.vlm.openai_config import OpenAICompatConfig, Structured
from vlmpc.vlm.openai_transport import ChatReply, ChatTransport, OpenAITransport, TransportError

__all__ = [
    "ChatReply",
    "ChatTransport",
    "ObjectNames",
    "OpenAICompatConfig",
    "OpenAICompatVLM",
    "OpenAITransport",
    "TransportError",
]

_DOWNGRADE: dict[str, Structured] = {"json_schema": "json_object", "json_object": "text"}
# The error a failure reason (as recorded in the cache) raises.
_ERRORS: dict[str, type[VLMUnavailable | VLMTimeout]] = {
    "timeout": VLMTimeout,
    "malformed": VLMMalformedReply,
    "unavailable": VLMUnavailable,
}
T = TypeVar("T")


@dataclass(frozen=True)
class ObjectNames:
    """Reasoning stage of the two-stage φ_C: what to box."""

    subgoal: str
    interference: tuple[str, ...] = ()


@dataclass(frozen=True)
class _Fetched:
    reply: ChatReply
    key: str
    hit: bool
    latency_s: float | None


@dataclass
class _Question:
    name: str
    prompt: prompts.RenderedPrompt
    images: list[np.ndarray] = field(default_factory=list)


_BOX_NOTES = {
    "pixel": "Give each box as [x1, y1, x2, y2] in pixels of this image, (0, 0) being the top-left "
    "corner.",
    "norm1000": "Give each box as [x1, y1, x2, y2] on a 0-1000 scale of this image, (0, 0) being "
    "the top-left corner and (1000, 1000) the bottom-right corner.",
}
_GRIPPER_NOTE = 'Set "gripper" to 1 to close the gripper (to grasp or to press) or 0 to open it.'
_REASK = (
    "Your previous reply could not be used: {error}. Reply again with only one JSON object that "
    "follows the schema."
)


class OpenAICompatVLM:
    """The three questions (and the two-stage `name_objects` / `ground`) over chat completions.

    Args:
        config: backend settings.
        transport: request sender; defaults to `OpenAITransport` with the key from the environment.
        cache: reply cache, or None.
        log: call log, or None.
        sleep: sleep function (tests pass a fake).

    Raises (from the question methods): `VLMTimeout`, `VLMUnavailable`, `VLMInvalidReply`; and
    `ReplayMiss` from a replay transport.
    """

    def __init__(
        self,
        config: OpenAICompatConfig,
        transport: ChatTransport | None = None,
        cache: VLMCache | None = None,
        log: CallLog | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.config = config
        self.cache = cache
        self.log = log
        self.stats = VLMStats()
        self._sleep = sleep
        self._structured: Structured = config.structured
        if transport is None:
            key = config.api_key()
            for writer in (log, cache):
                if writer is not None:
                    writer.add_secret(key)
            transport = OpenAITransport(config.base_url, key)
        self._transport = transport
        if cache is not None:
            cache.write_manifest({"backend": "openai_compat", "config": config.manifest()})

    # ---- the paper's three questions ---------------------------------------------------------

    def propose_direction(
        self, obs: Observation, task: Task, action_space: ActionSpace
    ) -> DirectionProposal:
        """φ_s (eq. 1): signs per translation/rotation axis, gripper, target, done."""
        axes = prompts.direction_axes(action_space)
        has_gripper = action_space.gripper is not None
        prompt = prompts.render(
            "direction",
            prompts.direction_schema(action_space),
            axes=prompts.axes_text(action_space, self.config.axis_hints),
            gripper_note=_GRIPPER_NOTE if has_gripper else "",
            **prompts.task_fields(task),
        )
        q = _Question("direction", prompt, self._images(obs, task))
        return self._ask(q, lambda text: parsing.parse_direction(text, axes, has_gripper))

    def localize(self, obs: Observation, task: Task) -> Localization:
        """φ_C (eq. 10): boxes of end effector, next sub-goal, interference objects."""
        images = self._images(obs, task)
        frame = self._frame(obs, images[0])
        prompt = prompts.render(
            "localize",
            prompts.localize_schema(),
            width=str(images[0].shape[1]),
            height=str(images[0].shape[0]),
            box_note=_BOX_NOTES[self.config.box_format],
            **prompts.task_fields(task),
        )
        q = _Question("localize", prompt, images)
        return self._ask(q, lambda text: parsing.parse_localization(text, frame))

    def choose_weight(self, obs: Observation, task: Task) -> CostWeight:
        """φ_D (eq. 14): w_D ∈ {0, 0.5, 1}. Without a goal image the answer is 0, with no call."""
        if task.goal_image is None:
            return CostWeight(w_pixel=0.0)
        prompt = prompts.render(
            "weight", prompts.weight_schema(), weight_note="", **prompts.task_fields(task)
        )
        q = _Question("weight", prompt, self._images(obs, task))
        return self._ask(q, parsing.parse_weight)

    # ---- two-stage use: reasoning names, grounding boxes --------------------------------------

    def name_objects(self, obs: Observation, task: Task) -> ObjectNames:
        """Reasoning stage: names of the next sub-goal and of the interference objects."""
        prompt = prompts.render("objects", prompts.objects_schema(), **prompts.task_fields(task))
        q = _Question("objects", prompt, self._images(obs, task))
        sub, inter = self._ask(q, parsing.parse_objects)
        return ObjectNames(subgoal=sub, interference=inter)

    def ground(self, obs: Observation, names: tuple[str, ...]) -> dict[str, Any]:
        """Grounding stage: {name: Box | None} in observation pixels for each name."""
        image = self._send(obs.vlm_view)
        frame = self._frame(obs, image)
        prompt = prompts.render(
            "ground",
            prompts.ground_schema(),
            width=str(image.shape[1]),
            height=str(image.shape[0]),
            names=", ".join(f'"{n}"' for n in names),
            box_note=_BOX_NOTES[self.config.box_format],
        )
        q = _Question("ground", prompt, [image])
        return self._ask(q, lambda text: parsing.parse_grounding(text, names, frame))

    # ---- plumbing ----------------------------------------------------------------------------

    def _send(self, image: np.ndarray) -> np.ndarray:
        return prepare_image(image, self.config.send_size, self.config.size_multiple)

    def _images(self, obs: Observation, task: Task) -> list[np.ndarray]:
        """The frames sent: the observation's VLM view, then the goal's (each at ``send_size``)."""
        images = [self._send(obs.vlm_view)]
        goal = goal_observation(task)
        if goal is not None:
            images.append(self._send(goal.vlm_view))
        return images

    def _frame(self, obs: Observation, sent: np.ndarray) -> parsing.BoxFrame:
        return parsing.BoxFrame(
            kind=self.config.box_format,
            sent_size=(sent.shape[1], sent.shape[0]),
            obs_size=(obs.image.shape[1], obs.image.shape[0]),
        )

    def _request(
        self, q: _Question, history: list[tuple[str, str]], urls: list[str]
    ) -> tuple[dict[str, Any], str]:
        """The SDK request and its cache key (images digested, no secrets)."""
        cfg = self.config
        content: list[dict[str, Any]] = [{"type": "text", "text": q.prompt.text}]
        content += [{"type": "image_url", "image_url": {"url": u}} for u in urls]
        messages: list[dict[str, Any]] = [{"role": "user", "content": content}]
        for role, text in history:
            messages.append({"role": role, "content": text})
        request: dict[str, Any] = {
            "model": cfg.model,
            "messages": messages,
            "temperature": cfg.temperature,
            "max_tokens": cfg.max_tokens,
        }
        if cfg.seed is not None:
            request["seed"] = cfg.seed
        if cfg.extra_body:
            request["extra_body"] = cfg.extra_body
        if self._structured == "json_schema":
            request["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": q.name, "schema": q.prompt.schema, "strict": True},
            }
        elif self._structured == "json_object":
            request["response_format"] = {"type": "json_object"}
        key = request_key(
            {
                "model": cfg.model,
                "prompt": q.prompt.template_id,
                "text": q.prompt.text,
                "images": [image_digest(im) for im in q.images],
                "history": history,
                "schema": q.prompt.schema,
                "structured": self._structured,
                "sampling": {
                    "temperature": cfg.temperature,
                    "max_tokens": cfg.max_tokens,
                    "seed": cfg.seed,
                    "extra_body": cfg.extra_body,
                },
            }
        )
        return request, key

    def _ask(self, q: _Question, parse: Callable[[str], T]) -> T:
        """One question: cache, retries within the deadline, one bounded re-ask, typed answer."""
        self.stats.calls += 1
        deadline = time.monotonic() + self.config.timeout_s
        urls = [data_url(im) for im in q.images]
        history: list[tuple[str, str]] = []
        while True:
            build = functools.partial(self._request, q, list(history), urls)
            got = self._fetch(q.name, build, deadline)
            reask = len(history) // 2
            try:
                result = parse(got.reply.text)
            except parsing.ParseError as err:
                self._log(q.name, got, "invalid", error=str(err), reask=reask)
                if reask < self.config.reask and time.monotonic() < deadline:
                    history += [("assistant", got.reply.text), ("user", _REASK.format(error=err))]
                    continue
                raise VLMInvalidReply(f"{q.name}: {err}") from err
            self._log(q.name, got, "ok", reask=reask)
            if isinstance(result, DirectionProposal | Localization | CostWeight):
                return cast(T, dataclasses.replace(result, text=got.reply.text))
            return result

    def _fetch(
        self,
        question: str,
        build: Callable[[], tuple[dict[str, Any], str]],
        deadline: float,
    ) -> _Fetched:
        """The reply for the request ``build()`` makes: from the cache, else the transport."""
        request, key = build()
        if self.cache is not None:
            entry = self.cache.get(key)
            if entry is not None and entry.status == "error":
                self.stats.cache_hits += 1
                err_cls = _ERRORS.get(entry.error or "", VLMUnavailable)
                raise err_cls(f"{question}: recorded failure ({entry.error})")
            if entry is not None:
                self.stats.cache_hits += 1
                usage = entry.usage or {}
                reply = ChatReply(
                    entry.text,
                    entry.request_id,
                    usage.get("prompt_tokens"),
                    usage.get("completion_tokens"),
                )
                return _Fetched(reply, key, hit=True, latency_s=None)
        attempt = 0
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self._fail(question, key, "timeout")
                raise VLMTimeout(f"{question}: no reply within {self.config.timeout_s} s")
            start = time.monotonic()
            try:
                reply = self._transport(request, remaining)
            except TransportError as err:
                self._log_failure(question, key, err, time.monotonic() - start, attempt)
                if err.kind == "structured" and self._structured in _DOWNGRADE:
                    self._structured = _DOWNGRADE[self._structured]
                    request, key = build()
                    continue
                retryable = err.kind in ("timeout", "retryable", "malformed")
                if retryable and attempt < self.config.max_retries:
                    attempt += 1
                    pause = self.config.retry_backoff_s * 2 ** (attempt - 1)
                    self._sleep(max(0.0, min(pause, deadline - time.monotonic())))
                    continue
                reason = err.kind if err.kind in ("timeout", "malformed") else "unavailable"
                self._fail(question, key, reason)
                raise _ERRORS[reason](f"{question}: {err}") from err
            latency = time.monotonic() - start
            self.stats.latency_s.append(latency)
            if self.cache is not None:
                usage = {
                    k: v
                    for k, v in (
                        ("prompt_tokens", reply.prompt_tokens),
                        ("completion_tokens", reply.completion_tokens),
                    )
                    if v is not None
                }
                entry = CacheEntry(
                    "ok", question, self.config.model, reply.text, None, reply.request_id, usage
                )
                self.cache.put(key, entry)
            return _Fetched(reply, key, hit=False, latency_s=latency)

    def _fail(self, question: str, key: str, reason: str) -> None:
        if self.cache is not None:
            self.cache.put(key, CacheEntry("error", question, self.config.model, "", reason))

    def _record(self, question: str, key: str, **fields: Any) -> None:
        """One call-log line: the fields every line has around the outcome's own."""
        if self.log is not None:
            cfg = self.config
            head = {"question": question, "model": cfg.model, "provider": cfg.provider, "key": key}
            self.log.write({**head, **fields, "structured": self._structured, "fallback": None})

    def _log_failure(
        self, question: str, key: str, err: TransportError, latency: float, attempt: int
    ) -> None:
        self._record(
            question,
            key,
            latency_s=round(latency, 4),
            cache_hit=False,
            parse_status="error",
            error=err.kind,
            message=str(err),
            attempt=attempt,
        )

    def _log(
        self, question: str, got: _Fetched, status: str, error: str | None = None, reask: int = 0
    ) -> None:
        self._record(
            question,
            got.key,
            request_id=got.reply.request_id,
            latency_s=None if got.latency_s is None else round(got.latency_s, 4),
            prompt_tokens=got.reply.prompt_tokens,
            completion_tokens=got.reply.completion_tokens,
            cache_hit=got.hit,
            parse_status=status,
            error=error,
            reask=reask,
        )
