"""DMVFN-Act checkpoints: self-describing directories, safetensors + JSON only (never pickle).

Layout::

    <dir>/
      config.json          {"format_version": 1, "kind": "dmvfn_act", "model": {...DMVFNActConfig},
                            "step": int, "meta": {...}}
      model.safetensors    the network weights (metadata carries format_version and step)
      action_norm.json     ActionNorm: center/scale per action axis, axis names

Every file is written to a temporary name in the same directory and moved into place with
``os.replace`` (`vlmpc.atomic`), so a reader never sees a half-written file. A training run adds
its own resume files beside these (see ``vlmpc.training.state``).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from vlmpc.atomic import atomic_write, write_text_atomic
from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.normalization import ActionNorm

__all__ = [
    "CONFIG_FILE",
    "FORMAT_VERSION",
    "NORM_FILE",
    "REQUIRED_MODEL_KEYS",
    "WEIGHTS_FILE",
    "Checkpoint",
    "architecture_mismatch",
    "atomic_save_tensors",
    "atomic_write_json",
    "checkpoint_identity",
    "load_checkpoint",
    "load_tensors",
    "read_json",
    "save_checkpoint",
]

FORMAT_VERSION = 1
KIND = "dmvfn_act"
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
NORM_FILE = "action_norm.json"
# The architecture keys a checkpoint must state: each changes the network (or the frames it
# takes), and a silent default for them has run checkpoints as something they were not.
REQUIRED_MODEL_KEYS = ("action_dim", "image_size", "base_widths")


@dataclass
class Checkpoint:
    """A loaded checkpoint.

    Attributes:
        model: the network, in eval mode, on the requested device.
        action_norm: the normalisation the network was trained with.
        config: the architecture.
        step: training step it was saved at.
        meta: free-form provenance (data root, action names, world, training arguments).
    """

    model: DMVFNAct
    action_norm: ActionNorm
    config: DMVFNActConfig
    step: int = 0
    meta: dict[str, Any] = field(default_factory=dict)


def atomic_write_json(path: Path, data: dict[str, Any]) -> None:
    """Writes ``data`` as JSON to ``path`` atomically (`vlmpc.atomic`)."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True))


def atomic_save_tensors(
    path: Path, tensors: dict[str, torch.Tensor], metadata: dict[str, str] | None = None
) -> None:
    """Writes tensors as safetensors to ``path`` atomically (`vlmpc.atomic`)."""
    from safetensors.torch import save_file

    cpu = {k: v.detach().to("cpu").contiguous() for k, v in tensors.items()}
    atomic_write(path, lambda tmp: save_file(cpu, str(tmp), metadata=metadata))


def read_json(path: Path) -> dict[str, Any]:
    """Reads a JSON object; a clear ValueError when missing or corrupt."""
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint file {path} is missing")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"checkpoint file {path} is corrupt: {err}") from None
    if not isinstance(data, dict):
        raise ValueError(f"checkpoint file {path} must hold a JSON object")
    return data


def load_tensors(path: Path, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """Reads a safetensors file; a clear ValueError when missing or corrupt."""
    from safetensors.torch import load_file

    if not path.is_file():
        raise FileNotFoundError(f"checkpoint file {path} is missing")
    try:
        return load_file(str(path), device=str(device))
    except Exception as err:  # safetensors raises its own error types for bad headers
        raise ValueError(f"checkpoint file {path} is corrupt or not safetensors: {err}") from None


def save_checkpoint(
    directory: str | Path,
    model: DMVFNAct,
    action_norm: ActionNorm,
    *,
    step: int = 0,
    meta: dict[str, Any] | None = None,
) -> Path:
    """Saves an inference checkpoint (weights, config, normalisation) into ``directory``."""
    out = Path(directory)
    if action_norm.dim != model.config.action_dim:
        raise ValueError(
            f"action_norm has {action_norm.dim} axes but the model expects "
            f"action_dim={model.config.action_dim}"
        )
    state = model.state_dict()
    atomic_save_tensors(
        out / WEIGHTS_FILE,
        state,
        metadata={"format_version": str(FORMAT_VERSION), "kind": KIND, "step": str(step)},
    )
    atomic_write_json(out / NORM_FILE, action_norm.to_dict())
    atomic_write_json(
        out / CONFIG_FILE,
        {
            "format_version": FORMAT_VERSION,
            "kind": KIND,
            "model": model.config.to_dict(),
            "step": int(step),
            "meta": meta or {},
        },
    )
    return out


def _names(names: list[str], shown: int) -> str:
    more = f", … {len(names) - shown} more" if len(names) > shown else ""
    return ", ".join(names[:shown]) + more


def architecture_mismatch(
    expected: Mapping[str, torch.Tensor], found: Mapping[str, torch.Tensor], shown: int = 3
) -> str | None:
    """A one-line summary of how a set of weights differs from a network's, or None.

    Args:
        expected: the network's tensors by name (``model.state_dict()``).
        found: the checkpoint's tensors by name.
        shown: how many names to list per kind of difference.

    Returns:
        E.g. ``"12 tensor(s) wrong shape (blocks.0.conv0.0.weight expects (40, 6, 3, 3), found
        (80, 6, 3, 3), …); 2 missing (film.0.weight, film.0.bias)"``, or None when names and
        shapes all agree.
    """
    missing = sorted(set(expected) - set(found))
    unexpected = sorted(set(found) - set(expected))
    wrong = [
        f"{k} expects {tuple(expected[k].shape)}, found {tuple(found[k].shape)}"
        for k in sorted(set(expected) & set(found))
        if tuple(expected[k].shape) != tuple(found[k].shape)
    ]
    parts = []
    if wrong:
        parts.append(f"{len(wrong)} tensor(s) wrong shape ({_names(wrong, shown)})")
    if missing:
        parts.append(f"{len(missing)} missing ({_names(missing, shown)})")
    if unexpected:
        parts.append(f"{len(unexpected)} unexpected ({_names(unexpected, shown)})")
    if not parts:
        return None
    return "; ".join(parts) + f" of {len(expected)} the network has"


def load_checkpoint(directory: str | Path, device: str | torch.device = "cpu") -> Checkpoint:
    """Loads a checkpoint directory strictly.

    Raises:
        FileNotFoundError: the directory or one of its files is missing.
        ValueError: wrong format version or kind, corrupt files, a config.json that does not
            state the architecture (``REQUIRED_MODEL_KEYS``), or weights that do not match it;
            always a one-line message.
    """
    root = Path(directory)
    if not root.is_dir():
        raise FileNotFoundError(f"checkpoint directory {root} does not exist")
    cfg = read_json(root / CONFIG_FILE)
    version = cfg.get("format_version")
    if version != FORMAT_VERSION:
        raise ValueError(
            f"checkpoint {root} has format_version {version!r}; this vlmpc reads "
            f"format_version {FORMAT_VERSION}"
        )
    if cfg.get("kind") != KIND:
        raise ValueError(f"checkpoint {root} holds kind {cfg.get('kind')!r}, expected {KIND!r}")
    model_cfg = cfg.get("model")
    if not isinstance(model_cfg, dict):
        raise ValueError(f"checkpoint {root}: config.json has no 'model' object")
    # Without these the network would be built from DMVFNActConfig's defaults, which may or may
    # not be what the weights were trained as; refuse rather than guess.
    missing = [k for k in REQUIRED_MODEL_KEYS if k not in model_cfg]
    if missing:
        raise ValueError(
            f"checkpoint {root}: config.json's 'model' lacks {', '.join(missing)}; "
            "add the value(s) the checkpoint was trained with (no default is assumed)"
        )
    try:
        config = DMVFNActConfig.from_dict(dict(model_cfg))
    except (TypeError, ValueError) as err:
        raise ValueError(f"checkpoint {root}: config.json has no valid 'model': {err}") from None
    norm = ActionNorm.from_dict(read_json(root / NORM_FILE))
    if norm.dim != config.action_dim:
        raise ValueError(
            f"checkpoint {root}: action_norm has {norm.dim} axes, model action_dim is "
            f"{config.action_dim}"
        )
    model = DMVFNAct(config)
    tensors = load_tensors(root / WEIGHTS_FILE)
    summary = architecture_mismatch(model.state_dict(), tensors)
    if summary is not None:
        raise ValueError(
            f"checkpoint {root}: weights do not match the architecture in config.json "
            f"(width {config.width}, base_widths {list(config.base_widths)}, action_dim "
            f"{config.action_dim}): {summary}"
        )
    try:
        model.load_state_dict(tensors, strict=True)
    except RuntimeError as err:  # names and shapes agree, so this is rare: keep it one line
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(
            f"checkpoint {root}: weights do not match the stored architecture: {first}"
        ) from None
    model.to(device).eval()
    return Checkpoint(
        model=model,
        action_norm=norm,
        config=config,
        step=int(cfg.get("step", 0)),
        meta=dict(cfg.get("meta", {})),
    )


def checkpoint_identity(directory: str | Path) -> dict[str, Any]:
    """What tells one checkpoint from another in a result file (weights read, not built).

    Returns:
        ``{"weights_sha256", "step", "world", "init", "train_episodes"}``: the first 16 hex
        digits of a SHA-256 over the weights' names, shapes and values, the training step, and
        the provenance recorded in the checkpoint's meta (None where absent).
    """
    root = Path(directory)
    hasher = hashlib.sha256()  # over the tensors: safetensors' header order is not stable
    for name, tensor in sorted(load_tensors(root / WEIGHTS_FILE).items()):
        hasher.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)}".encode())
        hasher.update(tensor.contiguous().numpy().tobytes())
    digest = hasher.hexdigest()[:16]
    cfg = read_json(root / CONFIG_FILE)
    meta = cfg.get("meta", {})
    return {
        "weights_sha256": digest,
        "step": int(cfg.get("step", 0)),
        "world": meta.get("world"),
        "init": meta.get("init"),
        "train_episodes": meta.get("train_episodes"),
    }
