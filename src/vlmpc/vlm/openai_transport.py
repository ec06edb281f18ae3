"""Sending one chat-completions request: the transport contract and its `openai` client.

A transport turns one request into a `ChatReply` or a `TransportError` whose ``kind`` tells the
backend (`vlmpc.vlm.openai_compat`) what to do next:

- ``"timeout"``: the attempt's deadline passed; retried while the question's deadline allows;
- ``"retryable"``: HTTP 429/5xx/408/409 or a connection error; retried likewise;
- ``"malformed"``: HTTP 200 whose body is not a chat completion (not JSON, an HTML page from a
  proxy, JSON of another shape, no message); retried likewise, since a proxy or a loaded server
  answers so intermittently;
- ``"structured"``: HTTP 400 to a request with ``response_format``; the backend downgrades it;
- ``"fatal"``: anything else (auth, 404, 400 without ``response_format``); not retried.

``import openai`` happens inside `OpenAITransport`; without it the backend raises an ImportError
naming ``pip install vlmpc[openai]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from vlmpc.vlm.errors import VLMError

__all__ = ["ChatReply", "ChatTransport", "OpenAITransport", "TransportError", "completion_reply"]


@dataclass(frozen=True)
class ChatReply:
    """What a transport returns for one request."""

    text: str
    request_id: str | None = None
    prompt_tokens: int | None = None
    completion_tokens: int | None = None


class TransportError(VLMError):
    """A failed request. ``kind``: "timeout", "retryable", "malformed" (HTTP 200, no completion),
    "structured" (400 with response_format) or "fatal"; see the module docstring."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


class ChatTransport(Protocol):
    """Sends one chat-completions request (``kwargs`` of ``chat.completions.create``)."""

    def __call__(self, request: dict[str, Any], timeout_s: float) -> ChatReply: ...


class OpenAITransport:
    """`ChatTransport` on the official ``openai`` client, with the SDK's retries switched off."""

    def __init__(self, base_url: str | None, api_key: str):
        try:
            import openai
        except ImportError as err:  # pragma: no cover - depends on the environment
            raise ImportError(
                "the openai backend needs the openai package: pip install vlmpc[openai]"
            ) from err
        self._openai = openai
        self._client = openai.OpenAI(
            api_key=api_key, base_url=base_url, max_retries=0, timeout=60.0
        )

    def __call__(self, request: dict[str, Any], timeout_s: float) -> ChatReply:
        oa = self._openai
        try:
            completion = self._client.chat.completions.create(**request, timeout=timeout_s)
        except oa.APITimeoutError as err:
            raise TransportError("timeout", f"no reply within {timeout_s:.2f} s") from err
        except oa.BadRequestError as err:
            kind = "structured" if "response_format" in request else "fatal"
            raise TransportError(kind, f"HTTP 400: {err.message}") from err
        except (oa.RateLimitError, oa.InternalServerError, oa.APIConnectionError) as err:
            raise TransportError("retryable", f"{type(err).__name__}: {err}") from err
        except oa.APIStatusError as err:
            retry = err.status_code in (408, 409) or err.status_code >= 500
            raise TransportError(
                "retryable" if retry else "fatal", f"HTTP {err.status_code}"
            ) from err
        except oa.APIResponseValidationError as err:
            raise TransportError(
                "malformed", f"HTTP 200 with an invalid completion: {err}"
            ) from err
        except ValueError as err:  # the SDK's json.loads of a body that is not JSON
            raise TransportError(
                "malformed", f"HTTP 200 whose body is not JSON ({_one_line(str(err))})"
            ) from err
        return completion_reply(completion)


def _one_line(text: str, limit: int = 80) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 1] + "…"


def _int_or_none(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def completion_reply(completion: object) -> ChatReply:
    """The `ChatReply` of a parsed chat completion, checking its shape on the way.

    The SDK hands back whatever an HTTP 200 body decoded to: a string when the body was not
    declared JSON (an HTML error page from a proxy), a list, or a model built without validation
    from JSON of another shape. Each is a `TransportError` of kind "malformed" here rather than
    an AttributeError further down.

    Args:
        completion: what ``chat.completions.create`` returned.

    Returns:
        The assistant text ("" for a message without text content), request id and token counts.

    Raises:
        TransportError: kind "malformed" when ``completion`` has no first choice with a message.
    """
    choices = getattr(completion, "choices", None)
    if isinstance(completion, str | bytes | list | dict) or choices is None:
        raise TransportError(
            "malformed",
            f"HTTP 200 whose body is not a chat completion (a {type(completion).__name__}: "
            f"{_one_line(repr(completion))})",
        )
    if not isinstance(choices, list | tuple) or not choices:
        raise TransportError("malformed", f"HTTP 200 completion without choices ({choices!r:.60})")
    message = getattr(choices[0], "message", None)
    content = getattr(message, "content", None)
    if message is None or not (content is None or isinstance(content, str)):
        raise TransportError(
            "malformed",
            f"HTTP 200 completion whose first choice has no text message ({message!r:.60})",
        )
    usage = getattr(completion, "usage", None)
    request_id = getattr(completion, "_request_id", None) or getattr(completion, "id", None)
    return ChatReply(
        text=content or "",
        request_id=request_id if isinstance(request_id, str) else None,
        prompt_tokens=_int_or_none(getattr(usage, "prompt_tokens", None)),
        completion_tokens=_int_or_none(getattr(usage, "completion_tokens", None)),
    )
