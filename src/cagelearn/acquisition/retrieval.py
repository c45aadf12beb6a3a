"""Retrieving the known objects closest to a query, each at its best rotation.

A metric turns the query's views (:class:`~cagelearn.acquisition.views.QueryViews`) into an
``(R, K)`` distance matrix; an object's distance is its smallest entry over the ``R``
rotations, and that rotation is kept: the query turned by it lines up with the object.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cagelearn.acquisition.distances import HammingIndex, HausdorffIndex, latent_matrix
from cagelearn.acquisition.known import KnownSet
from cagelearn.acquisition.views import QueryViews, binarize

METRICS = ("vae", "hausdorff", "hamming", "random")
"""Retrieval methods: the three distances of the paper and a random baseline."""

Encoder = Callable[[np.ndarray], np.ndarray]
"""Images ``(B, 256, 256)`` float32 in [0, 1] -> latent means ``(B, D)``
(:func:`cagelearn.models.vae.load_encoder`)."""


@dataclass(frozen=True)
class Retrieval:
    """The ``k`` closest known objects, closest first.

    Attributes:
        objects: ``(k,)`` positions in the :class:`~cagelearn.acquisition.known.KnownSet`.
        distances: ``(k,)`` their distances (the metric's units; NaN for random picks).
        angles: ``(k,)`` radians: the query turned counter-clockwise by ``angles[i]`` lines up
            with object ``objects[i]``.
    """

    objects: NDArray[np.int64]
    distances: NDArray[np.float64]
    angles: NDArray[np.float64]


class Metric(Protocol):
    """A shape distance between query views and every known object."""

    def distances(self, views: QueryViews) -> NDArray[np.float64]:
        """``(R, K)`` distances of the ``R`` views to the ``K`` known objects."""
        ...


class HausdorffMetric:
    """Hausdorff distance between disk centres (needs views with ``points``)."""

    def __init__(self, known: KnownSet) -> None:
        self.index = HausdorffIndex([d[:, :2] for d in known.disks])

    def distances(self, views: QueryViews) -> NDArray[np.float64]:
        if views.points is None:
            raise ValueError("the Hausdorff metric needs the query's disks, not only an image")
        return self.index.distances(views.points)


class HammingMetric:
    """Hamming distance between mean-subtracted binary object images."""

    def __init__(self, known: KnownSet) -> None:
        self.index = HammingIndex(binarize(known.images))

    def distances(self, views: QueryViews) -> NDArray[np.float64]:
        return self.index.distances(binarize(views.images))


class LatentMetric:
    """Euclidean distance between latent codes of an image encoder (the VAE's)."""

    def __init__(self, known: KnownSet, encoder: Encoder) -> None:
        self.encoder = encoder
        self.codes = np.asarray(encoder(known.images), dtype=np.float64)

    def distances(self, views: QueryViews) -> NDArray[np.float64]:
        return latent_matrix(self.encoder(np.clip(views.images, 0.0, 1.0)), self.codes)


def make_metric(name: str, known: KnownSet, encoder: Encoder | None = None) -> Metric:
    """The metric called ``name`` (``"vae"`` needs ``encoder``) over ``known``."""
    if name == "hausdorff":
        return HausdorffMetric(known)
    if name == "hamming":
        return HammingMetric(known)
    if name == "vae":
        if encoder is None:
            raise ValueError("metric 'vae' needs an encoder (a VAE checkpoint)")
        return LatentMetric(known, encoder)
    raise ValueError(f"unknown metric {name!r}; choose one of {METRICS[:3]} (or 'random')")


def closest(distances: NDArray[np.float64], angles: NDArray[np.float64], k: int) -> Retrieval:
    """The ``k`` objects of smallest distance over rotations in an ``(R, K)`` matrix (ties:
    lower object position, lower rotation)."""
    d = np.asarray(distances, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != len(angles):
        raise ValueError(f"distances must be (R, K) with R = {len(angles)}, got {d.shape}")
    if not 1 <= k <= d.shape[1]:
        raise ValueError(f"k must lie in [1, {d.shape[1]}], got {k}")
    best_rotation = np.argmin(d, axis=0)
    best = d[best_rotation, np.arange(d.shape[1])]
    objects = np.argsort(best, kind="stable")[:k]
    return Retrieval(objects=objects, distances=best[objects],
                     angles=np.asarray(angles)[best_rotation[objects]])


def random_retrieval(
    n_known: int, angles: NDArray[np.float64], k: int, rng: np.random.Generator
) -> Retrieval:
    """The baseline: ``k`` distinct known objects at random, each at a random rotation."""
    if not 1 <= k <= n_known:
        raise ValueError(f"k must lie in [1, {n_known}], got {k}")
    objects = rng.choice(n_known, size=k, replace=False)
    return Retrieval(objects=objects.astype(np.int64), distances=np.full(k, np.nan),
                     angles=np.asarray(angles)[rng.integers(len(angles), size=k)])
