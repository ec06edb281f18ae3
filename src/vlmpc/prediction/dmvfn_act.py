"""DMVFN-Act: the dynamic multi-scale voxel flow network conditioned on actions (paper eqs. 4-6).

DMVFN (Hu et al., CVPR 2023) predicts O_{t+1} from (O_{t-1}, O_t) with 9 multi-scale voxel-flow
blocks (MVFB). Each block refines two backward flows (f0 for O_{t-1}, f1 for O_t) and a mask
logit m; the prediction is

    Ô_{t+1} = σ(m)·warp(O_{t-1}, f0) + (1 − σ(m))·warp(O_t, f1),  clamped to [0, 1].

DMVFN-Act (eq. 5) concatenates the normalised actions a_{t-1}, a_t, a^n_{t+1}, broadcast to
constant planes, to each block's input. Because the planes are constant they are built directly at
each path's resolution, which equals resizing full-size planes. Optional switches (all off = the
paper's network):

- ``film``: each block's coarse features are also scaled and shifted by a linear map of the action
  vector (zero-initialised, so it starts as the identity);
- ``rgb_head``: a small residual synthesis head after the last block, able to draw colours that
  warping cannot (zero-initialised output layer, so it starts as pure warping). Everything
  before it works at H/2 at most; ``rgb_full_res_width`` > 0 adds two convolutions at full
  resolution after it (zero-initialised output too, so a grown network starts where it was);
- ``use_router``: DMVFN's routing module; per-sample Bernoulli gates with a straight-through
  gradient in training, deterministic per-sample gates (p > 0.5) at inference.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from vlmpc.prediction.layout import concat_channels, is_channels_last
from vlmpc.prediction.warp import backward_warp

__all__ = ["DMVFNAct", "DMVFNActConfig", "DMVFNOutput"]

NUM_ACTION_SLOTS = 3  # a_{t-1}, a_t, a_{t+1} (eq. 5)
_IMAGE_CHANNELS = 13  # O_{t-1}, O_t, both warped frames (4 x 3) + mask logit (1)
_FLOW_CHANNELS = 4


@dataclass(frozen=True)
class DMVFNActConfig:
    """Architecture of DMVFN-Act.

    Attributes:
        action_dim: A, length of one action vector.
        image_size: H = W of the frames; a multiple of 4 x the largest block scale.
        width: multiplier on the block widths (1.0 = DMVFN's 160/80/44); lighter variants < 1.
        scales: downscale factor of each block's coarse path (DMVFN: 4,4,4,2,2,2,1,1,1).
        base_widths: feature width of each block at ``width`` 1.0.
        use_router: DMVFN's routing module selects blocks per sample.
        film: FiLM of each block's coarse features from the action vector.
        rgb_head: residual RGB synthesis head after the last block.
        rgb_head_width: channels of the RGB head.
        rgb_full_res_width: channels of the RGB head's full-resolution stage (0 = none).
        router_target: expected number of active blocks (DMVFN normalises gates to sum 4.5).
    """

    action_dim: int = 5
    image_size: int = 64
    width: float = 1.0
    scales: tuple[int, ...] = (4, 4, 4, 2, 2, 2, 1, 1, 1)
    base_widths: tuple[int, ...] = (160, 160, 160, 80, 80, 80, 44, 44, 44)
    use_router: bool = False
    film: bool = True
    rgb_head: bool = True
    rgb_head_width: int = 32
    rgb_full_res_width: int = 0
    router_target: float = 4.5

    def __post_init__(self) -> None:
        if not 1 <= self.action_dim <= 64:
            raise ValueError(f"action_dim must be in [1, 64], got {self.action_dim}")
        if not 0.1 <= self.width <= 4.0:
            raise ValueError(f"width must be in [0.1, 4.0], got {self.width}")
        if len(self.scales) == 0 or len(self.scales) != len(self.base_widths):
            raise ValueError(
                f"scales and base_widths need the same non-zero length, got "
                f"{len(self.scales)} and {len(self.base_widths)}"
            )
        if any(s not in (1, 2, 4, 8) for s in self.scales):
            raise ValueError(f"scales must each be 1, 2, 4 or 8, got {self.scales}")
        step = 4 * max(self.scales)
        if self.image_size < step or self.image_size % step != 0:
            raise ValueError(
                f"image_size must be a positive multiple of {step} (4 x largest scale), "
                f"got {self.image_size}"
            )
        if not 4 <= self.rgb_head_width <= 256:
            raise ValueError(f"rgb_head_width must be in [4, 256], got {self.rgb_head_width}")
        if not (self.rgb_full_res_width == 0 or 4 <= self.rgb_full_res_width <= 128):
            raise ValueError(
                f"rgb_full_res_width must be 0 or in [4, 128], got {self.rgb_full_res_width}"
            )
        if self.rgb_full_res_width and not self.rgb_head:
            raise ValueError("rgb_full_res_width needs rgb_head")
        if not 0 < self.router_target <= len(self.scales):
            raise ValueError(
                f"router_target must be in (0, {len(self.scales)}], got {self.router_target}"
            )
        object.__setattr__(self, "scales", tuple(int(s) for s in self.scales))
        object.__setattr__(self, "base_widths", tuple(int(w) for w in self.base_widths))

    @property
    def num_blocks(self) -> int:
        return len(self.scales)

    @property
    def widths(self) -> tuple[int, ...]:
        """Block widths after the multiplier, rounded to a multiple of 4 (>= 8)."""
        return tuple(max(8, 4 * round(w * self.width / 4)) for w in self.base_widths)

    @property
    def action_planes(self) -> int:
        return NUM_ACTION_SLOTS * self.action_dim

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["scales"] = list(self.scales)
        out["base_widths"] = list(self.base_widths)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DMVFNActConfig:
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown DMVFNActConfig fields {sorted(unknown)}")
        kwargs = dict(data)
        for key in ("scales", "base_widths"):
            if key in kwargs:
                kwargs[key] = tuple(kwargs[key])
        return cls(**kwargs)


@dataclass
class DMVFNOutput:
    """What one forward pass produced.

    Attributes:
        final: (B, 3, H, W) the prediction in [0, 1] (RGB head output when enabled).
        blocks: per-block merged predictions (B, 3, H, W), only when requested (training).
        gates: (B, num_blocks) gates used (1 = block ran), or None without a router.
    """

    final: torch.Tensor
    blocks: list[torch.Tensor]
    gates: torch.Tensor | None


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1), nn.PReLU(cout))


def _zero(layer: nn.Conv2d | nn.ConvTranspose2d) -> None:
    nn.init.zeros_(layer.weight)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)


class VoxelFlowBlock(nn.Module):
    """One MVFB: a coarse path at 1/scale and a fine path at 1/2, fused by a transposed conv.

    Returns increments of the flow (4 ch) and the mask logit (1 ch) at full resolution.
    """

    def __init__(self, in_channels: int, width: int, scale: int, action_planes: int, film: bool):
        super().__init__()
        self.scale = scale
        self.down = nn.Sequential(_conv(in_channels, width // 2, 2), _conv(width // 2, width, 2))
        self.body = nn.Sequential(_conv(width, width), _conv(width, width), _conv(width, width))
        self.squeeze = _conv(width, width // 4)
        self.fine = nn.Sequential(_conv(in_channels, 8, 2), _conv(8, 8))
        self.head = nn.ConvTranspose2d(width // 4 + 8, 5, 4, 2, 1)
        self.film: nn.Linear | None = None
        if film:
            self.film = nn.Linear(action_planes, 2 * width)
            nn.init.zeros_(self.film.weight)
            nn.init.zeros_(self.film.bias)

    def uses_channels_last(self) -> bool:
        """Whether the weights are channels-last (the layout to build the inputs in)."""
        return is_channels_last(self.head.weight)

    def forward(
        self, full: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Args: full (B, 13 + 4 + 3A, H, W) = image, flow, action planes; actions (B, 3A).

        Returns Δflow (B, 4, H, W), Δmask (B, 1, H, W).
        """
        _, _, height, width = full.shape
        nhwc = self.uses_channels_last()
        if self.scale == 1:
            coarse = full
        else:
            # Resizing the constant action planes returns them exactly (bilinear weights of a
            # 2x or 4x reduction are halves), and dividing by a power of two commutes exactly
            # with the resize: the same values as resizing image and flow apart, in one pass.
            h, w = height // self.scale, width // self.scale
            coarse = F.interpolate(full, size=(h, w), mode="bilinear", align_corners=False)
            coarse[:, _IMAGE_CHANNELS : _IMAGE_CHANNELS + _FLOW_CHANNELS] /= self.scale
        feat = self.down(coarse)  # (B, c, h/4, w/4)
        if self.film is not None:
            gamma, beta = self.film(actions).chunk(2, dim=1)
            feat = feat * (1.0 + gamma[:, :, None, None]) + beta[:, :, None, None]
        feat = self.body(feat) + feat
        feat = self.squeeze(feat)
        feat = F.interpolate(
            feat, size=(height // 2, width // 2), mode="bilinear", align_corners=False
        )
        fine = self.fine(full)  # (B, 8, H/2, W/2)
        out = self.head(concat_channels([feat, fine], height // 2, width // 2, nhwc))
        return out[:, :4], out[:, 4:5]  # (B, 5, H, W) split


class Router(nn.Module):
    """DMVFN's routing module: which blocks to run for each sample, from the two frames."""

    def __init__(self, num_blocks: int, target: float):
        super().__init__()
        self.target = target
        self.features = nn.Sequential(_conv(6, 16, 2), _conv(16, 32, 2), _conv(32, 32, 2))
        self.fc = nn.Linear(32, num_blocks)

    def forward(self, prev: torch.Tensor, cur: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) x 2 -> probabilities (B, num_blocks) in [0, 1] summing to ~target."""
        feat = self.features(torch.cat((prev, cur), dim=1)).mean(dim=(2, 3))  # (B, 32)
        score = torch.sigmoid(self.fc(feat))
        prob = score * self.target / score.sum(dim=1, keepdim=True).clamp_min(1e-6)
        return prob.clamp(0.0, 1.0)


class RGBHead(nn.Module):
    """Residual synthesis: adds a learned RGB correction to the warped prediction.

    A correction at H/2 (upsampled by a transposed conv), then optionally a second one computed
    at full resolution from the first's result, for detail finer than two pixels.
    """

    def __init__(self, action_planes: int, width: int, full_res_width: int = 0):
        super().__init__()
        cin = 3 + 3 + 1 + _FLOW_CHANNELS + action_planes  # merged, O_t, mask, flow, actions
        self.down = _conv(cin, width, 2)
        self.body = nn.Sequential(_conv(width, width), _conv(width, width))
        self.up = nn.ConvTranspose2d(width, 3, 4, 2, 1)
        _zero(self.up)
        self.full: nn.Sequential | None = None
        if full_res_width:
            out = nn.Conv2d(full_res_width, 3, 3, 1, 1)
            _zero(out)
            self.full = nn.Sequential(
                _conv(3 + cin, full_res_width), _conv(full_res_width, full_res_width), out
            )

    def forward(
        self,
        merged: torch.Tensor,
        cur: torch.Tensor,
        mask: torch.Tensor,
        flow: torch.Tensor,
        actions: torch.Tensor,
    ) -> torch.Tensor:
        _, _, height, width = merged.shape
        nhwc = is_channels_last(self.up.weight)
        x = concat_channels([merged, cur, mask, flow, actions], height, width, nhwc)
        feat = self.down(x)
        feat = self.body(feat) + feat
        out = merged + self.up(feat)
        if self.full is not None:
            out = out + self.full(concat_channels([out, x], height, width, nhwc))
        return out.clamp(0.0, 1.0)


class DMVFNAct(nn.Module):
    """DMVFN-Act: predicts one frame per call from two frames and three actions (eqs. 5-6)."""

    def __init__(self, config: DMVFNActConfig):
        super().__init__()
        self.config = config
        in_channels = _IMAGE_CHANNELS + _FLOW_CHANNELS + config.action_planes
        self.blocks = nn.ModuleList(
            VoxelFlowBlock(in_channels, w, s, config.action_planes, config.film)
            for w, s in zip(config.widths, config.scales, strict=True)
        )
        self.router = Router(config.num_blocks, config.router_target) if config.use_router else None
        self.rgb = (
            RGBHead(config.action_planes, config.rgb_head_width, config.rgb_full_res_width)
            if config.rgb_head
            else None
        )

    def gates(
        self, prev: torch.Tensor, cur: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor | None:
        """Per-sample block gates (B, num_blocks), or None without a router.

        Training: Bernoulli samples with a straight-through gradient to the router. Inference:
        deterministic, p > 0.5, computed per sample (never shared across the batch).
        """
        if self.router is None:
            return None
        prob = self.router(prev, cur)
        if self.training:
            sample = torch.bernoulli(prob.detach(), generator=generator)
            return sample + prob - prob.detach()
        return (prob > 0.5).to(prob.dtype)

    def forward(
        self,
        prev: torch.Tensor,
        cur: torch.Tensor,
        actions: torch.Tensor,
        *,
        return_blocks: bool = False,
        run_all_blocks: bool = False,
        generator: torch.Generator | None = None,
    ) -> DMVFNOutput:
        """Predicts O_{t+1}.

        Args:
            prev: O_{t-1}, (B, 3, H, W) float in [0, 1].
            cur: O_t, (B, 3, H, W) float in [0, 1].
            actions: normalised (a_{t-1}, a_t, a_{t+1}), (B, 3, A) or flattened (B, 3A).
            return_blocks: also return every block's merged prediction (for the loss).
            run_all_blocks: ignore the router and run every block.
            generator: randomness of the router's Bernoulli gates in training.

        Returns:
            DMVFNOutput with ``final`` (B, 3, H, W).
        """
        batch = prev.shape[0]
        acts = actions.reshape(batch, -1)  # (B, 3A)
        if acts.shape[1] != self.config.action_planes:
            raise ValueError(
                f"actions must hold 3 x action_dim = {self.config.action_planes} values per "
                f"sample, got {acts.shape[1]}"
            )
        acts = acts.to(prev.dtype)
        _, _, height, width = prev.shape
        gates = None if run_all_blocks else self.gates(prev, cur, generator)
        flow = prev.new_zeros(batch, _FLOW_CHANNELS, height, width)
        mask = prev.new_zeros(batch, 1, height, width)
        warped_prev, warped_cur = prev, cur
        blocks: list[torch.Tensor] = []
        # Every block's input, built once in the weights' layout (vlmpc.prediction.layout); per
        # block only the warps, mask and flow (11 channels) are rewritten, frames and planes stay.
        first = self.blocks[0]
        assert isinstance(first, VoxelFlowBlock)
        nhwc = first.uses_channels_last()
        parts = [prev, cur, warped_prev, warped_cur, mask, flow, acts]
        base = concat_channels(parts, height, width, nhwc)
        fresh = True  # base holds the current warps, mask and flow
        for k, block in enumerate(self.blocks):
            gate = None
            if gates is not None:
                gate = gates[:, k]
                if not self.training and not bool(gate.any()):
                    if return_blocks:
                        blocks.append(self._merge(warped_prev, warped_cur, mask))
                    continue
            # with autograd an earlier block's input must stay as it was: write into a copy
            full = base.clone() if torch.is_grad_enabled() else base
            if not fresh:
                full[:, 6:9] = warped_prev
                full[:, 9:12] = warped_cur
                full[:, 12:13] = mask
                full[:, 13:17] = flow
            fresh = False
            d_flow, d_mask = block(full, acts)
            if gate is not None:
                g = gate[:, None, None, None]
                d_flow, d_mask = d_flow * g, d_mask * g
            flow = flow + d_flow
            mask = mask + d_mask
            warped_prev = backward_warp(prev, flow[:, :2])
            warped_cur = backward_warp(cur, flow[:, 2:])
            if return_blocks:
                blocks.append(self._merge(warped_prev, warped_cur, mask))
        merged = blocks[-1] if blocks else self._merge(warped_prev, warped_cur, mask)
        final = merged if self.rgb is None else self.rgb(merged, cur, mask, flow, acts)
        return DMVFNOutput(final=final, blocks=blocks, gates=gates)

    @staticmethod
    def _merge(warped_prev: torch.Tensor, warped_cur: torch.Tensor, mask: torch.Tensor):
        alpha = torch.sigmoid(mask)
        return (alpha * warped_prev + (1.0 - alpha) * warped_cur).clamp(0.0, 1.0)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())


def block_loss_weights(num_blocks: int, decay: float = 0.8) -> list[float]:
    """DMVFN's per-block loss weights decay^(K-1-k), k = 0..K-1 (0.8^(8-k) for 9 blocks)."""
    if not 0.0 < decay <= 1.0:
        raise ValueError(f"decay must be in (0, 1], got {decay}")
    return [math.pow(decay, num_blocks - 1 - k) for k in range(num_blocks)]
