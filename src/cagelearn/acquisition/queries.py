"""Novel query objects: a dataset split's objects, topped up with fresh library shapes."""

from __future__ import annotations

from dataclasses import dataclass

from cagelearn.data.store import DatasetStore
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import Disks
from cagelearn.shapes import ShapeMix, library_shape


@dataclass(frozen=True)
class QueryObject:
    """A novel object: ``id``, shape ``family``, ``disks`` ``(N, 3)`` at its identity pose and
    their approximation error ``a_e``."""

    id: str
    family: str
    disks: Disks
    a_e: float = 0.0


def novel_queries(store: DatasetStore, n_queries: int | None = None, split: str = "test"
                  ) -> list[QueryObject]:
    """``n_queries`` novel objects (default: all of ``split``): the objects of ``split`` in
    dataset order, then library shapes the dataset does not hold (objects ``n_objects``,
    ``n_objects + 1``, ... of the library seed the dataset was generated from), approximated by
    disks like the dataset's."""
    split_objects = [QueryObject(r.id, r.family, r.disks, r.a_e) for r in store.objects
                     if r.split == split]
    n = len(split_objects) if n_queries is None else int(n_queries)
    if n < 1:
        raise ValueError(f"n_queries must be >= 1, got {n_queries!r}")
    if not split_objects and n_queries is None:
        raise ValueError(f"{store.root} has no object of split {split!r}")
    queries = split_objects[:n]
    params = store.manifest.params
    seed, start = int(params["seed"]), int(params["n_objects"])
    max_disks = int(params.get("max_disks", 100))
    mix = ShapeMix(float(params.get("mesh_fraction", 0.0)), str(params.get("mesh_slice",
                                                                           "projection")))
    for index in range(start, start + n - len(queries)):
        shape = library_shape(seed, index, mix)
        approximation = approximate_by_disks(shape.polygon, max_disks=max_disks)
        queries.append(QueryObject(shape.id, shape.family, approximation.disks,
                                   float(approximation.a_e)))
    return queries
