"""Channel concatenation that builds its result in the convolutions' memory layout.

With channels-last weights a convolution converts every NCHW input to channels-last first.
``torch.cat`` of NCHW frames with the broadcast action planes produces NCHW, so each DMVFN-Act
block paid a full-resolution ``cat`` and then a transposing copy of it (a profile of an N = 200
rollout: 41-52 % of the CPU time in those copies, against 17-26 % in the convolutions).
`concat_channels` writes each part straight into a channels-last buffer instead: one pass, and
the constant action planes are a broadcast of a (B, P) vector along the contiguous axis.
"""

from __future__ import annotations

import torch

__all__ = ["concat_channels", "is_channels_last"]


def is_channels_last(weight: torch.Tensor) -> bool:
    """Whether a 4-D convolution weight is stored channels-last (and not also contiguous)."""
    return weight.is_contiguous(memory_format=torch.channels_last) and not weight.is_contiguous()


def concat_channels(
    parts: list[torch.Tensor], height: int, width: int, channels_last: bool
) -> torch.Tensor:
    """Concatenates along channels: maps (B, C_i, H, W) and vectors (B, P) as constant planes.

    Args:
        parts: maps (B, C_i, H, W) in any layout, or (B, P) vectors broadcast to P planes.
        height: H of the maps (also the planes' size).
        width: W of the maps.
        channels_last: build the result channels-last (the same values, another layout).

    Returns:
        (B, sum C_i, H, W), channels-last when asked, contiguous NCHW otherwise.
    """
    if not channels_last:
        maps = [
            p if p.ndim == 4 else p[:, :, None, None].expand(-1, -1, height, width) for p in parts
        ]
        return torch.cat(maps, dim=1)
    first = parts[0]
    channels = sum(p.shape[1] for p in parts)
    dtype = first.dtype
    for part in parts[1:]:  # the dtype torch.cat gives mixed inputs (bf16 autocast)
        dtype = torch.promote_types(dtype, part.dtype)
    out = first.new_empty((first.shape[0], height, width, channels), dtype=dtype)  # NHWC storage
    start = 0
    for part in parts:
        stop = start + part.shape[1]
        if part.ndim == 4:
            out[..., start:stop] = part.permute(0, 2, 3, 1)
        else:
            out[..., start:stop] = part[:, None, None, :]
        start = stop
    return out.permute(0, 3, 1, 2)  # a (B, C, H, W) view whose strides are channels-last
