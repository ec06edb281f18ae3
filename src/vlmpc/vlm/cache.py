"""Content-addressed cache of VLM replies and the JSONL call log.

Cache key: SHA-256 of the canonical JSON of everything that decides a reply — model, prompt
template id (question + version), the message texts, each image's digest (SHA-256 of its shape and
raw uint8 bytes, after client-side resizing), the answer schema, the structured-output mode and the
sampling parameters. The key is never part of it. On disk (``root`` is a recording that
`vlmpc.vlm.replay.ReplayVLM` can serve)::

    root/
      manifest.json          backend description (model, box format, sampling...), no secrets
      entries/ab/abcd....json one reply per key: status "ok" with the raw text, or "error"

Error entries (timeouts, refusals) are written so that a replay reproduces the recorded run's
fallbacks; a live backend treats them as misses and overwrites them with the next good reply.

The call log is one JSON object per line (question, model, request id, latency, tokens, cache
hit, parse status, fallback...). Both writers redact any secret they were given (defence in depth:
backends never pass the key into a record in the first place).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vlmpc.atomic import write_text_atomic

__all__ = ["CacheEntry", "CallLog", "VLMCache", "image_digest", "request_key"]

_REDACTED = "[REDACTED]"


def image_digest(image: np.ndarray) -> str:
    """SHA-256 of an image's shape, dtype and bytes (the "image bytes hash" of the cache key)."""
    arr = np.ascontiguousarray(image)
    h = hashlib.sha256(f"{arr.shape}|{arr.dtype.str}|".encode())
    h.update(arr.tobytes())
    return h.hexdigest()


def request_key(payload: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a request description (images already digested)."""
    blob = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def _redact(text: str, secrets: Iterable[str]) -> str:
    for s in secrets:
        if s:
            text = text.replace(s, _REDACTED)
    return text


def _atomic_write(path: Path, text: str) -> None:
    write_text_atomic(path, text)


@dataclass(frozen=True)
class CacheEntry:
    """One recorded reply.

    Attributes:
        status: "ok" (``text`` is the raw reply) or "error" (``error`` names the failure kind).
        question: which question produced it ("direction", "localize", ...).
        model: the model that answered.
        text: raw reply text ("" for errors).
        error: failure reason tag ("timeout", "unavailable") or None.
        request_id: the server's request id, when it gave one.
        usage: {"prompt_tokens": int, "completion_tokens": int} when known.
    """

    status: str
    question: str
    model: str
    text: str = ""
    error: str | None = None
    request_id: str | None = None
    usage: dict[str, int] | None = None

    def __post_init__(self) -> None:
        if self.status not in ("ok", "error"):
            raise ValueError(f"CacheEntry.status must be 'ok' or 'error', got {self.status!r}")


class VLMCache:
    """Reply store addressed by `request_key`.

    Args:
        root: directory of the cache (created on first write).
        read_only: never write (replay).
        secrets: strings redacted from anything written.
        serve_errors: `get` returns error entries too (replay reproduces recorded failures).
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        read_only: bool = False,
        secrets: Iterable[str] = (),
        serve_errors: bool = False,
    ):
        self.root = Path(root)
        self.read_only = read_only
        self.serve_errors = serve_errors
        self._secrets = tuple(s for s in secrets if s)

    def add_secret(self, secret: str | None) -> None:
        """Registers a string to redact from everything this cache writes."""
        if secret:
            self._secrets = (*self._secrets, secret)

    def _path(self, key: str) -> Path:
        if len(key) < 8 or not all(c in "0123456789abcdef" for c in key):
            raise ValueError(f"cache key must be a hex digest, got {key!r}")
        return self.root / "entries" / key[:2] / f"{key}.json"

    def get(self, key: str, include_errors: bool | None = None) -> CacheEntry | None:
        """The entry for ``key``; error entries only when ``include_errors`` (default:
        ``serve_errors``)."""
        if include_errors is None:
            include_errors = self.serve_errors
        path = self._path(key)
        if not path.is_file():
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
        entry = CacheEntry(**{k: data[k] for k in CacheEntry.__dataclass_fields__ if k in data})
        if entry.status == "error" and not include_errors:
            return None
        return entry

    def put(self, key: str, entry: CacheEntry) -> None:
        """Stores ``entry``; a good reply is never overwritten by an error."""
        if self.read_only:
            return
        if entry.status == "error" and self.get(key, include_errors=False) is not None:
            return
        record = {"key": key, "time": time.time(), **asdict(entry)}
        _atomic_write(
            self._path(key), _redact(json.dumps(record, ensure_ascii=False), self._secrets)
        )

    def __len__(self) -> int:
        entries = self.root / "entries"
        return sum(1 for _ in entries.glob("*/*.json")) if entries.is_dir() else 0

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Describes the backend that filled this cache (what `ReplayVLM` rebuilds)."""
        if self.read_only:
            return
        text = json.dumps(manifest, indent=2, sort_keys=True)
        _atomic_write(self.root / "manifest.json", _redact(text, self._secrets))

    def read_manifest(self) -> dict[str, Any]:
        path = self.root / "manifest.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: {self.root} is not a recorded VLM run")
        data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
        return data


class CallLog:
    """Append-only JSONL log of VLM calls, one object per line, flushed per record.

    Args:
        path: the .jsonl file (parents created).
        secrets: strings redacted from every line.
    """

    def __init__(self, path: str | os.PathLike[str], secrets: Iterable[str] = ()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._secrets = tuple(s for s in secrets if s)

    def add_secret(self, secret: str | None) -> None:
        if secret:
            self._secrets = (*self._secrets, secret)

    def write(self, record: dict[str, Any]) -> None:
        line = json.dumps({"time": time.time(), **record}, ensure_ascii=False, default=str)
        with self.path.open("a", encoding="utf-8") as f:
            f.write(_redact(line, self._secrets) + "\n")

    def read(self) -> list[dict[str, Any]]:
        """All records so far (for tests and reports)."""
        if not self.path.is_file():
            return []
        with self.path.open(encoding="utf-8") as f:
            return [json.loads(line) for line in f if line.strip()]
