"""Building blocks of the caging networks (paper Fig. 9), small modules with one job each.

Shapes use ``B`` for the batch, ``C`` for channels, ``H x W`` for the feature map. Images are
the network input of ``docs/conventions.md``: 2 channels (object, tools), 1 px = 1 workspace unit
at 64 x 64.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

FEATURE_SIZE = 4
"""Side of the feature map every resolution branch ends at (flattened into the head)."""


def channels_at(size: int, width: int) -> int:
    """Channels of a ``size x size`` feature map: ``width`` at 32 x 32, doubling per halving down
    to ``4 * width`` at 8 x 8, constant below."""
    return width * min(4, max(1, 32 // size))


class ConvStem(nn.Module):
    """3x3 convolution and ReLU: ``(B, C_in, H, W) -> (B, C_out, H/s, W/s)``.

    No normalisation: the input is pixel coverage in ``[0, 1]``, and BatchNorm over 8 channels
    at 32 x 32 took ~20 % of a CPU training step (docs/models.md).

    Args:
        in_channels, out_channels: ``C_in``, ``C_out``.
        stride: ``s`` (1 or 2; ``H`` and ``W`` divisible by ``s``).
    """

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1):
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 3, stride, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.conv(x), inplace=True)


class InceptionBlock(nn.Module):
    """Two parallel branches that halve the map, concatenated: an Inception reduction block.

    ``(B, C_in, H, W) -> (B, C_out, H/2, W/2)`` (``H``, ``W`` even). Branch ``conv``: a 3x3
    stride-2 convolution (sees 3 x 3 input pixels per output pixel). Branch ``pool``: 2x2 average
    pooling, then a 3x3 convolution (sees 6 x 6 input pixels, smoothed). ``C_out`` is split
    evenly (``conv`` takes the odd channel). Then optional BatchNorm over the concatenation and
    ReLU. Both branches compute at the output resolution: 4x fewer multiply-adds than
    convolving first and pooling after, and the strided convolution keeps the sub-pixel detail
    that clearances depend on.

    Args:
        in_channels, out_channels: ``C_in``, ``C_out >= 2``.
        norm: BatchNorm after the concatenation (the convolutions then have no bias).
    """

    def __init__(self, in_channels: int, out_channels: int, norm: bool = True):
        super().__init__()
        if out_channels < 2:
            raise ValueError(f"out_channels must be >= 2 (one per branch); got {out_channels}")
        pooled = out_channels // 2
        self.conv = nn.Conv2d(in_channels, out_channels - pooled, 3, stride=2, padding=1,
                              bias=not norm)
        self.pool = nn.Sequential(
            nn.AvgPool2d(2), nn.Conv2d(in_channels, pooled, 3, padding=1, bias=not norm)
        )
        self.norm = nn.BatchNorm2d(out_channels) if norm else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.cat([self.conv(x), self.pool(x)], dim=1)
        return F.relu(self.norm(y), inplace=True)


class ResolutionBranch(nn.Module):
    """One input resolution of Fig. 9: a stem, then Inception blocks down to 4 x 4, flattened.

    ``(B, 2, r, r) -> (B, out_features)`` with ``out_features = channels_at(4, width) * 16``.
    The stem has stride 2 for ``r > 16`` (so the 64 branch works from 32 x 32 on, the 32 branch
    from 16 x 16) and stride 1 for ``r = 16``; each block halves the map. Channels follow
    :func:`channels_at`, so every branch ends with the same feature size.

    Args:
        resolution: ``r``, a power of two in ``[8, 64]``.
        width: channels at 32 x 32 (see :func:`channels_at`).
        norm: BatchNorm in the Inception blocks.
    """

    def __init__(self, resolution: int, width: int, norm: bool = True):
        super().__init__()
        if resolution not in (8, 16, 32, 64):
            raise ValueError(f"resolution must be one of 8, 16, 32, 64; got {resolution}")
        stride = 2 if resolution > 16 else 1
        size = resolution // stride
        layers: list[nn.Module] = [ConvStem(2, channels_at(size, width), stride)]
        while size > FEATURE_SIZE:
            layers.append(
                InceptionBlock(channels_at(size, width), channels_at(size // 2, width), norm=norm)
            )
            size //= 2
        self.body = nn.Sequential(*layers)
        self.resolution = resolution
        self.out_features = channels_at(FEATURE_SIZE, width) * FEATURE_SIZE**2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x).flatten(1)


class MLPHead(nn.Module):
    """Fully connected head: ``(B, F) -> (B,)`` raw outputs.

    LayerNorm, Linear, ReLU, Dropout, Linear. The LayerNorm centres the (non-negative, post-ReLU)
    features: without it, Adam's first steps move every hidden unit's pre-activation by about
    ``lr * F * mean feature`` in one direction, and the hidden ReLUs can all die at once.

    Args:
        in_features: ``F``.
        hidden: units of the hidden layer.
        dropout: dropout probability after the hidden layer, in ``[0, 1)``.
    """

    def __init__(self, in_features: int, hidden: int, dropout: float = 0.0):
        super().__init__()
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1); got {dropout}")
        self.layers = nn.Sequential(
            nn.LayerNorm(in_features),
            nn.Linear(in_features, hidden),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(hidden, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x).squeeze(1)
