"""`make_vlm(spec)`: the one place a VLM is built from a string (the CLI's ``--vlm SPEC``).

Specs::

    oracle                          privileged stand-in (default; no key, no network)
    synthetic:gpt4o                 offline VLM that sees only pixels and words, with the error
                                    rates of a preset: perfect, gpt4o, qwen25vl, or PRESETxK
                                    (e.g. qwen25vlx2); options ?seed=N (default 0) and
                                    any rate, e.g. ?center_jitter=0&scale_error=0
    openai:gpt-4o                   OpenAI (OPENAI_API_KEY)
    vllm:Qwen/Qwen2.5-VL-7B-Instruct@http://host:8000/v1   vLLM (VLLM_API_KEY or none)
    ollama:qwen2.5vl:7b             Ollama on localhost:11434 (model names may contain ':')
    dashscope:qwen-vl-max           Alibaba DashScope, OpenAI-compatible mode (DASHSCOPE_API_KEY)
    replay:runs/x/vlm               a recorded run (see `vlmpc.vlm.replay`)
    openai:gpt-4o+dashscope:qwen2.5-vl-72b-instruct   two-stage: reasoner + grounder

Options may follow a ``?``: ``box=pixel|norm1000``, ``multiple=28``, ``send=448|none``,
``timeout=5``, ``retries=1``, ``structured=json_schema|json_object|text``, ``base_url=URL``,
e.g. ``dashscope:qwen-vl-max?box=norm1000``. Without ``box`` the format follows the model name:
Qwen2.5-VL (and DashScope's qwen-vl-max/plus, which serve that generation) absolute pixels on a
client-side resized image with sides a multiple of 28; Qwen-VL, Qwen2-VL, Qwen3-VL 0–1000;
anything else pixels of the sent image.

Every network backend is wrapped in `FallbackVLM`, so what `make_vlm` returns never raises on a
bad or late reply. With ``cache_dir`` the backend caches replies there (a recording that
``replay:DIR`` serves); with ``log_path`` every call is appended to a JSONL log.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl

from vlmpc.vlm.base import VLM
from vlmpc.vlm.cache import CallLog, VLMCache
from vlmpc.vlm.fallback import FallbackVLM
from vlmpc.vlm.oracle import OracleVLM
from vlmpc.vlm.twostage import TwoStageVLM

__all__ = ["PRESETS", "box_format_for", "is_local", "make_vlm", "parse_spec", "reads_boxes"]

PRESETS: dict[str, dict[str, Any]] = {
    "openai": {"base_url": None, "api_key_env": "OPENAI_API_KEY", "structured": "json_schema"},
    "vllm": {
        "base_url": "http://localhost:8000/v1",
        "api_key_env": "VLLM_API_KEY",
        "api_key_default": "EMPTY",
        "structured": "json_schema",
    },
    "ollama": {
        "base_url": "http://localhost:11434/v1",
        "api_key_env": "OLLAMA_API_KEY",
        "api_key_default": "ollama",
        "structured": "json_schema",
    },
    "dashscope": {
        "base_url": "https://dashscope.aliyuncs.com/compatible-mode/v1",
        "api_key_env": "DASHSCOPE_API_KEY",
        "structured": "json_object",
    },
}


def box_format_for(model: str) -> tuple[str, int]:
    """(box_format, size_multiple) implied by a model name."""
    m = model.lower().replace("_", ".")
    if "qwen3-vl" in m or "qwen3vl" in m:
        return "norm1000", 1
    if any(t in m for t in ("qwen2.5-vl", "qwen2.5vl", "qwen25-vl", "qwen-vl-max", "qwen-vl-plus")):
        return "pixel", 28
    if "qwen-vl" in m or "qwen2-vl" in m or "qwen2vl" in m:
        return "norm1000", 1
    return "pixel", 1


def reads_boxes(spec: str) -> bool:
    """Whether the VLM a spec names reads the segmentation boxes a simulated world attaches
    (the oracle and the synthetic VLM): the world must then render them."""
    spec = spec.strip().lower()
    return spec == "oracle" or spec.startswith("synthetic:")


def is_local(spec: str) -> bool:
    """Whether the VLM a spec names answers in-process, without a network call or a cache (the
    oracle and the synthetic VLM): no concurrency cap and no reply cache are needed."""
    return reads_boxes(spec)


def _synthetic(rest: str, options: dict[str, str], world: str | None) -> VLM:
    from vlmpc.vlm.synthetic import SyntheticVLM
    from vlmpc.vlm.synthetic_errors import preset, with_rates

    if world is None:
        raise ValueError("--vlm synthetic:PRESET needs a simulated world (--env)")
    try:
        seed = int(options.get("seed", "0"))
    except ValueError:
        raise ValueError(
            f"synthetic VLM option seed must be an integer, got {options['seed']!r}"
        ) from None
    name = (rest or "perfect").strip().lower()
    changed = {k: v for k, v in options.items() if k != "seed"}
    rates = with_rates(preset(name), changed)
    if changed:  # the label keeps the changes, so that records name what ran
        name += "?" + "&".join(f"{k}={v}" for k, v in sorted(changed.items()))
    return SyntheticVLM(world, rates, seed=seed, name=name)


def parse_spec(spec: str) -> tuple[str, str, dict[str, str]]:
    """ "provider:MODEL[@URL][?opts]" -> (provider, rest, options)."""
    body, _, query = spec.partition("?")
    provider, sep, rest = body.partition(":")
    if not sep and provider != "oracle":
        raise ValueError(
            f"VLM spec {spec!r} must look like PROVIDER:MODEL; providers: oracle, synthetic, "
            "replay, " + ", ".join(PRESETS)
        )
    return provider.strip().lower(), rest.strip(), dict(parse_qsl(query))


def _openai_backend(
    provider: str,
    rest: str,
    options: dict[str, str],
    cache_dir: Path | None,
    log: CallLog | None,
    axis_hints: dict[str, str] | None,
    overrides: dict[str, Any],
) -> Any:
    from vlmpc.vlm.openai_compat import OpenAICompatConfig, OpenAICompatVLM

    if provider not in PRESETS:
        raise ValueError(
            f"unknown VLM provider {provider!r}; use oracle, synthetic, replay, "
            f"{', '.join(PRESETS)}"
        )
    preset = dict(PRESETS[provider])
    model = rest
    if provider in ("vllm", "ollama") and "@" in rest:
        model, _, url = rest.partition("@")
        preset["base_url"] = url
    if not model:
        raise ValueError(f"VLM spec {provider}:{rest!r} names no model")
    box, multiple = box_format_for(model)
    fields: dict[str, Any] = {
        **preset,
        "provider": provider,
        "model": model,
        "box_format": box,
        "size_multiple": multiple,
        "axis_hints": axis_hints,
    }
    converters: dict[str, tuple[str, Any]] = {
        "box": ("box_format", str),
        "multiple": ("size_multiple", int),
        "send": ("send_size", lambda v: None if v.lower() == "none" else int(v)),
        "timeout": ("timeout_s", float),
        "retries": ("max_retries", int),
        "structured": ("structured", str),
        "base_url": ("base_url", str),
    }
    for key, value in options.items():
        if key not in converters:
            raise ValueError(f"unknown VLM spec option {key!r}; options: {', '.join(converters)}")
        name, conv = converters[key]
        fields[name] = conv(value)
    fields.update(overrides)
    config = OpenAICompatConfig(**fields)
    cache = VLMCache(cache_dir) if cache_dir is not None else None
    return OpenAICompatVLM(config, cache=cache, log=log)


def _replay(root: Path, log: CallLog | None) -> Any:
    from vlmpc.vlm.replay import ReplayVLM

    manifest_path = root / "manifest.json"
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{manifest_path} is missing: {root} is not a recorded VLM run")
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    if manifest.get("backend") == "two_stage":
        return TwoStageVLM(ReplayVLM(root / "reasoner", log), ReplayVLM(root / "grounder", log))
    return ReplayVLM(root, log)


def _registered(world: str) -> tuple[dict[str, Any], dict[str, str] | None]:
    """The oracle table and axis wording a registered world brings (`vlmpc.worlds`), for
    callers that name a world instead of passing them."""
    from vlmpc.worlds import get_world, world_names

    if world not in world_names():
        return {}, None
    spec = get_world(world)
    hints = dict(spec.axis_hints) if spec.axis_hints is not None else None
    return ({world: spec.oracle} if spec.oracle is not None else {}), hints


def make_vlm(
    spec: str = "oracle",
    *,
    world: str | None = None,
    knowledge: Mapping[str, Mapping[str, Any]] | None = None,
    cache_dir: str | Path | None = None,
    log_path: str | Path | None = None,
    axis_hints: dict[str, str] | None = None,
    **overrides: Any,
) -> VLM:
    """Builds the VLM a spec names (see the module docstring).

    Args:
        spec: what to build, e.g. "oracle", "synthetic:gpt4o", "openai:gpt-4o", "replay:DIR".
        world: the simulated world's name, for the oracle's check and the synthetic VLM's
            sight table (``vlmpc.worlds.<world>.sight``).
        knowledge: the oracle's tables {world: {task: Guide | TaskKnowledge}}
            (`vlmpc.worlds.World.oracle`).
        cache_dir: reply cache / recording directory for network backends.
        log_path: JSONL call log.
        axis_hints: image-terms axis wording (`vlmpc.worlds.World.axis_hints`), or None.
        **overrides: `OpenAICompatConfig` fields (e.g. timeout_s=3.0) for network backends.
    """
    spec = spec.strip()
    if spec != "oracle" and spec.lower().partition("?")[0].partition(":")[0].strip() == "oracle":
        # the oracle has no model and no options: "oracle:x" would run the oracle under a
        # model's name, "oracle?noise=0.3" the noise-free oracle under a noisy one's
        raise ValueError(f"--vlm {spec!r}: the oracle takes no model or options; use --vlm oracle")
    if world is not None and (knowledge is None or axis_hints is None):
        known, hints = _registered(world)
        knowledge = known if knowledge is None else knowledge
        axis_hints = hints if axis_hints is None else axis_hints
    if spec == "oracle":
        return OracleVLM(world=world, knowledge=knowledge)
    if spec.lower().startswith("synthetic:"):
        _, rest, options = parse_spec(spec)
        return _synthetic(rest, options, world)
    log = CallLog(log_path) if log_path is not None else None
    hints = axis_hints
    cache_root = Path(cache_dir) if cache_dir is not None else None
    inner: Any
    if spec.startswith("replay:"):
        inner = _replay(Path(spec[len("replay:") :]), log)
    elif "+" in spec:
        first, _, second = spec.partition("+")
        if cache_root is not None:
            cache_root.mkdir(parents=True, exist_ok=True)
            (cache_root / "manifest.json").write_text(
                json.dumps({"backend": "two_stage", "spec": spec})
            )
        parts = []
        for sub, role in ((first, "reasoner"), (second, "grounder")):
            provider, rest, options = parse_spec(sub)
            sub_cache = cache_root / role if cache_root is not None else None
            parts.append(_openai_backend(provider, rest, options, sub_cache, log, hints, overrides))
        inner = TwoStageVLM(parts[0], parts[1])
    else:
        provider, rest, options = parse_spec(spec)
        inner = _openai_backend(provider, rest, options, cache_root, log, hints, overrides)
    return FallbackVLM(inner, log=log)
