"""A photo or mask as a query (paper Sec. 9.3, Fig. 21).

:func:`cagelearn.shapes.shape_from_image` thresholds the image (Otsu; dark-on-light or the
reverse, told by the image border), drops specks and refuses an empty silhouette or several
large pieces; the object it returns is normalised (centroid at the origin, circumradius
``DEFAULT_CIRCUMRADIUS`` workspace units) and approximated here by disks. The similarity that
maps workspace units back onto the image's pixels is kept, so that cages can be drawn on it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import Disks
from cagelearn.shapes import ShapeRecord, shape_from_image
from cagelearn.shapes.io import mask_to_polygon, silhouette_mask
from cagelearn.shapes.record import polygon_frame


@dataclass(frozen=True)
class PhotoQuery:
    """A query read from an image file.

    Attributes:
        record: the normalised object (workspace units).
        disks: its disk approximation ``(N, 3)`` (workspace units).
        a_e: the approximation's error ``(A_org - A_app) / A_org``.
        image: the image, ``(H, W, 3)`` uint8 RGB.
        origin: ``(col, row)`` pixel coordinates of the workspace origin (the object's centroid).
        pixels_per_unit: image pixels per workspace unit.
    """

    record: ShapeRecord
    disks: Disks
    a_e: float
    image: NDArray[np.uint8]
    origin: tuple[float, float]
    pixels_per_unit: float

    def to_pixels(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Workspace points ``(..., 2)`` as image ``(col, row)`` pixel coordinates."""
        p = np.asarray(xy, dtype=np.float64)
        return np.stack([self.origin[0] + p[..., 0] * self.pixels_per_unit,
                         self.origin[1] - p[..., 1] * self.pixels_per_unit], axis=-1)


def read_photo(path: str | os.PathLike, max_disks: int = 100) -> PhotoQuery:
    """The query in the PNG/JPG at ``path``; ``ValueError`` for an unreadable file, an empty
    silhouette or one in several large pieces (from ``shape_from_image``)."""
    record = shape_from_image(path)
    bgr = cv2.imread(os.fspath(path), cv2.IMREAD_COLOR)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    outline = mask_to_polygon(silhouette_mask(gray))  # pixel units, (col, -row)
    centre, extent = polygon_frame(outline)
    approximation = approximate_by_disks(record.polygon, max_disks=max_disks)
    return PhotoQuery(
        record=record,
        disks=approximation.disks,
        a_e=float(approximation.a_e),
        image=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB),
        origin=(float(centre[0]), float(-centre[1])),
        pixels_per_unit=float(extent / record.circumradius),
    )
