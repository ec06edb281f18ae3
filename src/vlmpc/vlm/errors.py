"""Errors raised by VLM backends, caught by `vlmpc.vlm.fallback.FallbackVLM`.

A bare backend (`OpenAICompatVLM`, `TwoStageVLM`) raises a `VLMError` subclass when a question
gets no usable answer; the fallback wrapper turns it into the documented fallback reply, so the
control loop never sees an exception. `ReplayMiss` is deliberately *not* a `VLMError`: asking a
recorded run for a request it never saw is a usage error, and it must stop the run.
"""

from __future__ import annotations

__all__ = [
    "ReplayMiss",
    "VLMError",
    "VLMInvalidReply",
    "VLMMalformedReply",
    "VLMTimeout",
    "VLMUnavailable",
]


class VLMError(RuntimeError):
    """A question got no usable answer. ``reason`` is a short tag for logs and counters."""

    reason = "error"


class VLMTimeout(VLMError):
    """The per-call deadline passed before a reply arrived."""

    reason = "timeout"


class VLMUnavailable(VLMError):
    """The server refused or failed (HTTP 429/5xx after the retry budget, auth, connection)."""

    reason = "unavailable"


class VLMMalformedReply(VLMUnavailable):
    """The server answered HTTP 200 with a body that is not a chat completion (not JSON, an HTML
    page from a proxy, JSON of another shape), after the retry budget.

    A kind of `VLMUnavailable`: the server failed, not the model's answer (that is
    `VLMInvalidReply`); its own ``reason`` keeps the two apart in logs and counters.
    """

    reason = "malformed"


class VLMInvalidReply(VLMError):
    """The reply could not be parsed into the typed answer, even after the bounded re-ask."""

    reason = "invalid"


class ReplayMiss(LookupError):
    """A replayed run has no recorded reply for this request."""
