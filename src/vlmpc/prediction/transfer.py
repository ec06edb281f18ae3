"""Two-stage training across action spaces: re-map a checkpoint's action inputs to another world.

The paper pre-trains DMVFN-Act on broad data and adapts it on ~20 episodes of the target world
(Sec. IV-A). Our broad checkpoint is RoboDesk's (5 axes: dx, dy, dz, wrist, grip); the block
board has 2 (dx, dy). `remap_actions` builds a network for the target axes that keeps every
weight of the source and maps the action inputs **by axis name**:

- an axis of the target with a namesake in the source (board dx, dy -> RoboDesk dx, dy) takes
  that axis's input weights, in each of the three action slots a_{t-1}, a_t, a_{t+1};
- an axis without a namesake gets zero input weights (it starts without effect and is learnt);
- source axes without a target (dz, wrist, grip) are dropped.

Actions enter the network only as constant planes (the last 3·A input channels of each block's
coarse and fine convolutions and of the RGB head) and as the FiLM input (3·A features), so the
re-mapped network with target actions computes exactly what the source network computes with
those actions padded into their namesakes' slots and 0 in the others (normalised units; tested).
The target's normalisation comes from its own data (board: ±0.1 m -> ±1, the same range as
RoboDesk's normalised dx, dy). Caveat: the dropped RoboDesk grip was ±1 in its training data,
so its implicit 0 is a value the source never saw; adaptation absorbs it.

The convolutions are size-agnostic, so ``image_size`` may change too (it is only validated).

`grow` adds layers to a trained network (e.g. the RGB head's full-resolution stage): every
tensor it shares with the source is copied, and the new layers' zero-initialised outputs make
the grown network compute what the source computed (tested).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import torch

from vlmpc.prediction.dmvfn_act import NUM_ACTION_SLOTS, DMVFNAct

__all__ = ["action_mapping", "grow", "remap_actions"]


def action_mapping(source: Sequence[str], target: Sequence[str]) -> dict[str, str | None]:
    """Target axis -> the source axis of the same name, or None (zero-initialised)."""
    if not source or not target:
        raise ValueError(f"action names must be non-empty, got {list(source)} and {list(target)}")
    if len(set(target)) != len(target):
        raise ValueError(f"target action names must be distinct, got {list(target)}")
    return {name: (name if name in source else None) for name in target}


def _remap_columns(
    old: torch.Tensor, new_cols: int, old_dim: int, new_dim: int, index: list[int | None]
) -> torch.Tensor:
    """Re-maps dimension 1 of ``old`` whose last 3·old_dim entries are action inputs."""
    base = old.shape[1] - NUM_ACTION_SLOTS * old_dim
    if base < 0 or base + NUM_ACTION_SLOTS * new_dim != new_cols:
        raise ValueError(f"cannot re-map a tensor of shape {tuple(old.shape)} to {new_cols} inputs")
    shape = list(old.shape)
    shape[1] = new_cols
    out = old.new_zeros(shape)
    out[:, :base] = old[:, :base]
    for slot in range(NUM_ACTION_SLOTS):
        for k, j in enumerate(index):
            if j is not None:
                out[:, base + slot * new_dim + k] = old[:, base + slot * old_dim + j]
    return out


def remap_actions(
    model: DMVFNAct,
    source_names: Sequence[str],
    target_names: Sequence[str],
    image_size: int | None = None,
) -> tuple[DMVFNAct, dict[str, str | None]]:
    """A copy of ``model`` whose action inputs are ``target_names`` (see the module docstring).

    Args:
        model: the source network (its ``config.action_dim`` = len(source_names)).
        source_names: the source's action axis names, in order.
        target_names: the target world's axis names, in order.
        image_size: the target frame size (None keeps the source's).

    Returns:
        (network, mapping target axis -> source axis or None), the network on the CPU in eval mode.
    """
    old_dim = model.config.action_dim
    if len(source_names) != old_dim:
        raise ValueError(
            f"source_names has {len(source_names)} axes, the model's action_dim is {old_dim}"
        )
    mapping = action_mapping(source_names, target_names)
    if not any(v is not None for v in mapping.values()):
        raise ValueError(
            f"no target axis {list(target_names)} shares a name with the source's "
            f"{list(source_names)}: nothing to transfer (train from scratch instead)"
        )
    src = list(source_names)
    index = [None if v is None else src.index(v) for v in mapping.values()]
    new_dim = len(target_names)
    config = replace(
        model.config, action_dim=new_dim, image_size=image_size or model.config.image_size
    )
    net = DMVFNAct(config)
    old_state = {k: v.detach().to("cpu") for k, v in model.state_dict().items()}
    new_state = net.state_dict()
    for key, target in new_state.items():
        source = old_state[key]
        if source.shape == target.shape:
            new_state[key] = source.clone()
        elif source.ndim == target.ndim and source.shape[0] == target.shape[0]:
            new_state[key] = _remap_columns(source, target.shape[1], old_dim, new_dim, index)
        else:  # pragma: no cover - every action input is along dimension 1
            raise ValueError(f"unexpected shape change of {key}: {source.shape} -> {target.shape}")
    net.load_state_dict(new_state, strict=True)
    return net.eval(), mapping


def grow(model: DMVFNAct, **changes: Any) -> DMVFNAct:
    """A copy of ``model`` with ``DMVFNActConfig`` fields ``changes`` that only add layers.

    Raises ValueError if a changed field would reshape or drop one of the source's tensors.
    Returns the network on the CPU in eval mode.
    """
    net = DMVFNAct(replace(model.config, **changes))
    old_state = {k: v.detach().to("cpu") for k, v in model.state_dict().items()}
    new_state = net.state_dict()
    dropped = sorted(set(old_state) - set(new_state))
    reshaped = sorted(
        k for k in old_state if k in new_state and old_state[k].shape != new_state[k].shape
    )
    if dropped or reshaped:
        raise ValueError(
            f"grow({changes}) must only add layers; it drops {dropped[:3]} and reshapes "
            f"{reshaped[:3]}"
        )
    new_state.update({k: v.clone() for k, v in old_state.items()})
    net.load_state_dict(new_state, strict=True)
    return net.eval()
