"""Figures drawn straight into pixels with OpenCV: the query command's ``proposals.png``.

Its panels need only disks, filled or outlined, on a photo or on the workspace, and a caption:
matplotlib's import and a tight-layout figure took ~0.45 s of the command here, these panels
take milliseconds. Images are ``(H, W, 3)`` uint8 RGB; the colours are
:mod:`cagelearn.plotting.scene`'s.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import WORKSPACE_HALF, Disks

if TYPE_CHECKING:
    from cagelearn.acquisition.photo import PhotoQuery

Image = NDArray[np.uint8]
"""An ``(H, W, 3)`` uint8 RGB image."""

OBJECT_RGB = (0x1F, 0x5F, 0xBF)
TOOL_RGB = (0x2C, 0xA0, 0x2C)
PROPOSAL_RGB = (0xD6, 0x27, 0x28)  # tools on a photo
FRAME_RGB = (0, 0, 0)

PANEL_PX = 360
"""A panel's longer side, pixels."""

_SHIFT = 4  # cv2 draws at 1/16 pixel
_FONT = cv2.FONT_HERSHEY_SIMPLEX
_FONT_SCALE = 0.42
_LINE_PX = 16
_GAP_PX = 12


def draw_disks(image: Image, centres_px: NDArray[np.float64], radii_px: NDArray[np.float64],
               colour: tuple[int, int, int], alpha: float, fill: bool = True) -> None:
    """Disks (centres ``(N, 2)`` as ``(col, row)``, radii ``(N,)``, pixels) drawn on ``image`` in
    place, filled or outlined, their union blended at ``alpha``."""
    layer = image.copy()
    scale = 1 << _SHIFT
    for (u, v), r in zip(centres_px, radii_px, strict=True):
        cv2.circle(layer, (round(float(u) * scale), round(float(v) * scale)),
                   max(round(float(r) * scale), 1), colour,
                   -1 if fill else 1, cv2.LINE_AA, _SHIFT)
    cv2.addWeighted(layer, alpha, image, 1.0 - alpha, 0.0, dst=image)


def workspace_panel(object_disks: Disks, tool_disks: Disks | None,
                    half: float = WORKSPACE_HALF, size: int = PANEL_PX) -> Image:
    """The workspace ``[-half, half]^2`` (units): object disks (blue), tools (green)."""
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    per_unit = size / (2 * half)

    def pixels(disks: Disks) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = np.asarray(disks, dtype=np.float64).reshape(-1, 3)
        return (np.column_stack([(d[:, 0] + half), (half - d[:, 1])]) * per_unit,
                d[:, 2] * per_unit)

    draw_disks(image, *pixels(object_disks), OBJECT_RGB, alpha=0.6)
    if tool_disks is not None and len(tool_disks):
        draw_disks(image, *pixels(tool_disks), TOOL_RGB, alpha=0.9)
    cv2.rectangle(image, (0, 0), (size - 1, size - 1), FRAME_RGB, 1)
    return image


def photo_extent(photo: PhotoQuery, tool_disks: Sequence[Disks]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The photo's pixel box ``(lo, hi)`` (``(col, row)`` each), widened where tools reach past
    its border."""
    height, width = photo.image.shape[:2]
    lo, hi = np.array([0.0, 0.0]), np.array([width, height], dtype=np.float64)
    for tools in tool_disks:
        centres = photo.to_pixels(np.asarray(tools)[:, :2])
        reach = np.asarray(tools)[:, 2:] * photo.pixels_per_unit
        lo = np.minimum(lo, (centres - reach).min(axis=0))
        hi = np.maximum(hi, (centres + reach).max(axis=0))
    return lo, hi


def photo_panel(photo: PhotoQuery, tool_disks: Disks, lo: NDArray[np.float64],
                hi: NDArray[np.float64], size: int = PANEL_PX) -> Image:
    """The photo's box ``lo``..``hi`` (:func:`photo_extent`) scaled to ``size`` pixels on its
    longer side: the photo, the object's disks outlined (blue), the tools filled (red)."""
    scale = size / float(np.max(hi - lo))
    width, height = (int(np.ceil(v)) for v in (hi - lo) * scale)
    image = np.full((height, width, 3), 255, dtype=np.uint8)
    h, w = photo.image.shape[:2]
    shown = cv2.resize(photo.image, (max(round(w * scale), 1), max(round(h * scale), 1)),
                       interpolation=cv2.INTER_AREA)
    col, row = (round(float(v)) for v in -lo * scale)
    rows, cols = min(shown.shape[0], height - row), min(shown.shape[1], width - col)
    image[row:row + rows, col:col + cols] = shown[:rows, :cols]

    def pixels(disks: Disks) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = np.asarray(disks, dtype=np.float64).reshape(-1, 3)
        return ((photo.to_pixels(d[:, :2]) - lo) * scale,
                d[:, 2] * photo.pixels_per_unit * scale)

    draw_disks(image, *pixels(photo.disks), OBJECT_RGB, alpha=0.85, fill=False)
    if len(tool_disks):
        draw_disks(image, *pixels(tool_disks), PROPOSAL_RGB, alpha=0.85)
    cv2.rectangle(image, (0, 0), (width - 1, height - 1), FRAME_RGB, 1)
    return image


def captioned(panel: Image, caption: str) -> Image:
    """``panel`` under its caption (lines split at ``\\n``, centred)."""
    lines = caption.splitlines() or [""]
    band = np.full((_LINE_PX * len(lines) + 6, panel.shape[1], 3), 255, dtype=np.uint8)
    for i, line in enumerate(lines):
        (text_w, _), _ = cv2.getTextSize(line, _FONT, _FONT_SCALE, 1)
        cv2.putText(band, line, (max((panel.shape[1] - text_w) // 2, 0), _LINE_PX * (i + 1)),
                    _FONT, _FONT_SCALE, FRAME_RGB, 1, cv2.LINE_AA)
    return np.concatenate([band, panel])


def side_by_side(panels: Sequence[Image]) -> Image:
    """``panels`` in a row on white, top-aligned, with a margin."""
    height = max(p.shape[0] for p in panels) + 2 * _GAP_PX
    width = sum(p.shape[1] for p in panels) + _GAP_PX * (len(panels) + 1)
    image = np.full((height, width, 3), 255, dtype=np.uint8)
    col = _GAP_PX
    for p in panels:
        image[_GAP_PX:_GAP_PX + p.shape[0], col:col + p.shape[1]] = p
        col += p.shape[1] + _GAP_PX
    return image


def write_png(image: Image, path: str | os.PathLike) -> Path:
    """``image`` (RGB) as a PNG at ``path`` (parents created); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(os.fspath(out), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {out}")
    return out
