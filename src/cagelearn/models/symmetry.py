"""Averaging a network over the symmetries of the square (test-time symmetrisation).

C_cage membership and Q_cl do not change when the whole scene is turned by a quarter turn or
mirrored, and the network input's pixel grid is symmetric about the workspace centre, so
``torch.rot90`` / ``flip`` of an image is exactly the image of the turned or mirrored scene. A
network trained with quarter-turn augmentation is still not invariant (the shipped CageMaskNN's
logit varies by about 1.1 over the 8 views of one configuration, median), so the mean of its
raw outputs over the views is a better prediction than any one of them (docs/pretrained.md).

``views`` picks the subgroup: 1 (the image as it is), 2 (and its half turn), 4 (the four
quarter turns) or 8 (the quarter turns of the image and of its mirror: the dihedral group D4).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

SYMMETRY_VIEWS = (1, 2, 4, 8)
"""The subgroup sizes ``views`` may take (see the module docstring)."""

_TURNS = {1: ((False, 0),), 2: ((False, 0), (False, 2)),
          4: tuple((False, k) for k in range(4)),
          8: tuple((m, k) for m in (False, True) for k in range(4))}
"""Per subgroup size, its ``(mirror, counter-clockwise quarter turns)`` pairs."""


def check_views(views: int) -> int:
    """``views`` if it is one of :data:`SYMMETRY_VIEWS`; else ``ValueError`` naming it."""
    if isinstance(views, bool) or views not in SYMMETRY_VIEWS:
        raise ValueError(f"symmetry_views must be one of {SYMMETRY_VIEWS}, got {views!r}")
    return int(views)


def square_views(images: torch.Tensor, views: int) -> torch.Tensor:
    """The ``views`` symmetric copies of images ``(B, C, H, W)`` (``H == W``), stacked view
    by view: ``(views * B, C, H, W)``, the images as they are first."""
    copies = []
    for mirror, turns in _TURNS[check_views(views)]:
        x = images.flip(-1) if mirror else images
        copies.append(torch.rot90(x, turns, dims=(-2, -1)) if turns else x)
    return copies[0] if len(copies) == 1 else torch.cat(copies)


def symmetric_raw(raw: Callable[[torch.Tensor], torch.Tensor], images: torch.Tensor,
                  views: int) -> torch.Tensor:
    """The mean over the ``views`` symmetric copies of images ``(B, C, H, W)`` of ``raw``'s
    outputs ``(B,)`` (logits or scaled Q_cl), in one call of ``raw`` on all copies."""
    if views == 1:
        return raw(images)
    return raw(square_views(images, views)).reshape(views, images.shape[0]).mean(0)
