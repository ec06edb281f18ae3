"""Frame quality metrics on float images in [0, 1] (PSNR and SSIM, per image) and box masks."""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["box_masks", "psnr", "ssim"]


def psnr(pred: torch.Tensor, target: torch.Tensor, eps: float = 1e-10) -> torch.Tensor:
    """PSNR in dB per image: (..., C, H, W) -> (...). Capped at 100 dB for identical images."""
    mse = (pred - target).pow(2).mean(dim=(-3, -2, -1))
    return (10.0 * torch.log10(1.0 / mse.clamp_min(eps))).clamp(max=100.0)


def _gaussian(size: int, sigma: float, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    x = torch.arange(size, dtype=dtype, device=device) - (size - 1) / 2
    g = torch.exp(-(x**2) / (2 * sigma**2))
    return g / g.sum()


def ssim(
    pred: torch.Tensor, target: torch.Tensor, window: int = 7, sigma: float = 1.5
) -> torch.Tensor:
    """Mean SSIM per image (Gaussian window, valid region): (..., C, H, W) -> (...).

    A 7-pixel window suits 64x64 frames (the usual 11 leaves little valid area).
    """
    lead = pred.shape[:-3]
    c, h, w = pred.shape[-3:]
    x = pred.reshape(-1, c, h, w)
    y = target.reshape(-1, c, h, w)
    g = _gaussian(window, sigma, x.dtype, x.device)
    kernel = (g[:, None] * g[None, :]).expand(c, 1, window, window)

    def filt(z: torch.Tensor) -> torch.Tensor:
        return F.conv2d(z, kernel, groups=c)

    c1, c2 = 0.01**2, 0.03**2
    mx, my = filt(x), filt(y)
    sxx = filt(x * x) - mx * mx
    syy = filt(y * y) - my * my
    sxy = filt(x * y) - mx * my
    num = (2 * mx * my + c1) * (2 * sxy + c2)
    den = (mx * mx + my * my + c1) * (sxx + syy + c2)
    return (num / den).mean(dim=(-3, -2, -1)).reshape(lead)


def box_masks(boxes: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(B, H, W) bool masks of the pixels whose centres lie in (B, 4) xyxy boxes (NaN: empty)."""
    ys = torch.arange(height, device=boxes.device, dtype=boxes.dtype) + 0.5
    xs = torch.arange(width, device=boxes.device, dtype=boxes.dtype) + 0.5
    x1, y1, x2, y2 = (boxes[:, i, None, None] for i in range(4))
    return (xs >= x1) & (xs < x2) & (ys[:, None] >= y1) & (ys[:, None] < y2)
