"""CageMaskNN / CageClearanceNN networks (paper §6.2, Fig. 9) and the single-res ablation.

Both tasks use the same architecture; only the output's meaning differs (the LightningModule in
:mod:`cagelearn.models.lit` applies the sigmoid or the label scale). Every net maps images
``(B, 2, 64, 64)`` float32 to raw outputs ``(B,)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from cagelearn.models.blocks import MLPHead, ResolutionBranch
from cagelearn.render import NETWORK_INPUT_SIZE

DEFAULT_WIDTH = 8
"""Channels at 32 x 32 of the default nets (sized for >= 2,000 training samples/s on 2 CPU
cores at batch 100; see docs/models.md)."""

HIDDEN_PER_WIDTH = 16
"""Hidden units of the fully connected head per unit of ``width``."""


class CageNet(nn.Module):
    """Resolution branches on average-pooled copies of the input, concatenated, then a head.

    ``(B, 2, 64, 64) -> (B,)``. The input at resolution ``r`` is the 64 x 64 image average-pooled
    by ``64 / r`` (coverage stays a fraction of the coarser pixel).

    Args:
        resolutions: input sides, a decreasing sequence of distinct powers of two in ``[8, 64]``
            starting with 64.
        width: channels at 32 x 32 (see :func:`cagelearn.models.blocks.channels_at`), >= 1.
        dropout: dropout probability in the head, in ``[0, 1)``.
        norm: BatchNorm in the Inception blocks.
    """

    def __init__(
        self,
        resolutions: Sequence[int],
        width: int = DEFAULT_WIDTH,
        dropout: float = 0.0,
        norm: bool = True,
    ):
        super().__init__()
        res = tuple(resolutions)
        if not res or res[0] != NETWORK_INPUT_SIZE or list(res) != sorted(set(res), reverse=True):
            raise ValueError(
                f"resolutions must be distinct, decreasing and start with {NETWORK_INPUT_SIZE}; "
                f"got {res}"
            )
        if not isinstance(width, int) or width < 1:
            raise ValueError(f"width must be a positive int; got {width!r}")
        self.resolutions = res
        self.branches = nn.ModuleList(ResolutionBranch(r, width, norm) for r in res)
        features = sum(branch.out_features for branch in self.branches)
        self.head = MLPHead(features, HIDDEN_PER_WIDTH * width, dropout)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Raw outputs ``(B,)`` of images ``(B, 2, 64, 64)``."""
        n = NETWORK_INPUT_SIZE
        if images.ndim != 4 or tuple(images.shape[1:]) != (2, n, n):
            raise ValueError(f"images must have shape (B, 2, {n}, {n}); got {tuple(images.shape)}")
        features = []
        x, size = images, n
        for r, branch in zip(self.resolutions, self.branches, strict=True):
            if r != size:
                x, size = F.avg_pool2d(x, size // r), r
            features.append(branch(x))
        return self.head(torch.cat(features, dim=1))


class MultiResCageNet(CageNet):
    """The paper's multi-resolution net: branches at 64, 32 and 16 (Fig. 9)."""

    def __init__(self, width: int = DEFAULT_WIDTH, dropout: float = 0.0, norm: bool = True):
        super().__init__((64, 32, 16), width, dropout, norm)


class SingleResCageNet(CageNet):
    """The single-res ablation (paper §7): the 64 x 64 branch only, same head."""

    def __init__(self, width: int = DEFAULT_WIDTH, dropout: float = 0.0, norm: bool = True):
        super().__init__((64,), width, dropout, norm)


ARCHS: dict[str, type[CageNet]] = {"multires": MultiResCageNet, "singleres": SingleResCageNet}


def build_net(arch: str, **kwargs: object) -> CageNet:
    """The net ``arch`` (``"multires"`` or ``"singleres"``) built with ``kwargs``."""
    if arch not in ARCHS:
        raise ValueError(f"unknown arch {arch!r}; choose one of {tuple(ARCHS)}")
    return ARCHS[arch](**kwargs)


def count_parameters(net: nn.Module) -> int:
    """Number of trainable parameters of ``net``."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)
