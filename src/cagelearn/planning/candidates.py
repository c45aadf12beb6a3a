"""Candidate cages for the planner: sampled around the query, transferred, or perturbed.

Every candidate keeps the sampler's collision rules (:mod:`cagelearn.sampling`): its tools are
of the given kinds, keep a clearance ``> SAFETY_MARGIN`` from the object and from each other,
and all their disks lie inside the workspace. Sampled candidates also have their reference
points in the grasping band; transferred and refined ones need not. Poses are float32 like the
datasets'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from cagelearn.acquisition.known import KnownSet
from cagelearn.acquisition.retrieval import Metric, closest, make_metric
from cagelearn.acquisition.scoring import acquired_cages
from cagelearn.acquisition.views import query_views
from cagelearn.geometry import Disks, bounding_radius
from cagelearn.moves import normalize_theta
from cagelearn.planning.result import Provenance
from cagelearn.sampling import MAX_TOOLS, Configurations
from cagelearn.tools import ToolKind


@dataclass
class CandidatePool:
    """The planner's candidates, in the order they were made (an index names a candidate).

    Attributes:
        configs: all candidates' tools.
        provenance: where each came from.
    """

    configs: Configurations
    provenance: list[Provenance]

    @staticmethod
    def empty() -> CandidatePool:
        """A pool with no candidate."""
        return CandidatePool(Configurations.concat([]), [])

    def __len__(self) -> int:
        return len(self.provenance)

    def add(self, configs: Configurations, provenance: Sequence[Provenance]) -> NDArray[np.int64]:
        """Append candidates; returns their indices."""
        if len(configs) != len(provenance):
            raise ValueError(f"{len(configs)} configurations but {len(provenance)} provenances")
        start = len(self)
        self.configs = Configurations.concat([self.configs, configs])
        self.provenance.extend(provenance)
        return np.arange(start, len(self), dtype=np.int64)

    def tool_disks(self, index: int, kinds: Sequence[ToolKind]) -> Disks:
        """Candidate ``index``'s tool disks ``(M, 3)``."""
        return self.configs.tool_disks(int(index), kinds)


def radial_moves(parent: Configurations, object_disks: Disks, kinds: Sequence[ToolKind],
                 step: float) -> Configurations:
    """Copies of the single configuration ``parent`` with one tool moved ``step`` units straight
    away from the object and, in other copies, straight towards it (along the line from the
    object point nearest to the tool's nearest disk), one copy per tool and direction: moving
    away widens the collision offset of a complete cage, moving in narrows a gate."""
    if len(parent) != 1:
        raise ValueError(f"radial_moves takes one parent configuration, got {len(parent)}")
    ids, poses = parent.kind_ids[0], parent.poses[0].astype(np.float64)
    children = []
    for slot in np.flatnonzero(ids >= 0):
        disks = kinds[ids[slot]].disks(poses[slot])
        gap = (np.hypot(disks[:, None, 0] - object_disks[None, :, 0],
                        disks[:, None, 1] - object_disks[None, :, 1])
               - disks[:, None, 2] - object_disks[None, :, 2])
        i, j = np.unravel_index(np.argmin(gap), gap.shape)
        away = disks[i, :2] - object_disks[j, :2]
        away /= max(float(np.hypot(*away)), 1e-12)
        for sign in (1.0, -1.0):
            moved = poses.copy()
            moved[slot, :2] += sign * step * away
            children.append(moved)
    n = len(children)
    return Configurations(np.repeat(parent.kind_ids, n, axis=0),
                          normalize_theta(np.array(children, dtype=np.float32)))


def gate_moves(parent: Configurations, centre: NDArray[np.float64], kinds: Sequence[ToolKind],
               shrinks: Sequence[float]) -> Configurations:
    """Copies of the single configuration ``parent`` with one of its gates narrowed: for each
    two tools next to each other in angle about the object's ``centre`` (``(2,)``), and each
    gap shrink ``d`` of ``shrinks`` (units), three copies: both tools moved ``d / 2`` towards
    each other, or one of them moved ``d``, along the line between their nearest disks. A
    partial cage's object escapes between two tools; inflating the tools by its Q_cl closes
    that gap, so a shrink of about ``2 Q_cl`` closes it (a complete cage, unless another gate
    is next)."""
    if len(parent) != 1:
        raise ValueError(f"gate_moves takes one parent configuration, got {len(parent)}")
    ids, poses = parent.kind_ids[0], parent.poses[0].astype(np.float64)
    slots = np.flatnonzero(ids >= 0)
    if slots.size < 2:
        return Configurations.concat([])
    angles = np.arctan2(poses[slots, 1] - centre[1], poses[slots, 0] - centre[0])
    ring = slots[np.argsort(angles, kind="stable")]
    pairs = [(ring[k], ring[(k + 1) % ring.size]) for k in range(ring.size if ring.size > 2
                                                                  else 1)]
    children = []
    for a, b in pairs:
        disks_a, disks_b = kinds[ids[a]].disks(poses[a]), kinds[ids[b]].disks(poses[b])
        apart = np.hypot(disks_a[:, None, 0] - disks_b[None, :, 0],
                         disks_a[:, None, 1] - disks_b[None, :, 1])
        i, j = np.unravel_index(np.argmin(apart), apart.shape)
        towards_b = disks_b[j, :2] - disks_a[i, :2]
        towards_b /= max(float(np.hypot(*towards_b)), 1e-12)
        for d in shrinks:
            for share_a in (0.5, 1.0, 0.0):
                moved = poses.copy()
                moved[a, :2] += share_a * d * towards_b
                moved[b, :2] -= (1.0 - share_a) * d * towards_b
                children.append(moved)
    return Configurations(np.repeat(parent.kind_ids, len(children), axis=0),
                          normalize_theta(np.array(children, dtype=np.float32)))


class TransferSource:
    """Known objects whose cages seed the planner, retrieved by a shape distance.

    Args:
        known: the known objects and their partial cages (e.g. a dataset's training split).
        metric: the retrieval distance's name (``"hamming"``, ``"hausdorff"``) or a built
            :class:`~cagelearn.acquisition.retrieval.Metric` (e.g. the VAE's).
        n_rotations: rotations the query is compared in.
    """

    def __init__(self, known: KnownSet, metric: str | Metric = "hamming",
                 n_rotations: int = 360) -> None:
        self.known = known
        self.metric = make_metric(metric, known) if isinstance(metric, str) else metric
        self.n_rotations = n_rotations

    def candidates(self, query_disks: Disks, kinds: Sequence[ToolKind], n_objects: int,
                   n_cages: int, centre: NDArray[np.float64]) -> tuple[Configurations,
                                                                    list[Provenance]]:
        """The best ``n_cages`` cages (of tools in ``kinds``) of each of the ``n_objects``
        closest known objects, turned into the query's frame about its ``centre`` (``(2,)``; the
        known objects are centred on the origin), as they are and with their tool positions
        scaled by the ratio of the query's circumradius to the known object's (when it differs
        by > 5 %). Not yet checked against the query."""
        local = np.column_stack([query_disks[:, :2] - centre, query_disks[:, 2]])
        views = query_views(local, n_rotations=self.n_rotations)
        found = closest(self.metric.distances(views), views.angles,
                        min(n_objects, len(self.known)))
        remap = _kind_remap(self.known.tool_kinds, kinds)
        by_object = list(self.known.cages)
        for obj in found.objects:  # keep the cages whose tools are all of ``kinds``
            c = by_object[obj]
            usable = np.all((remap[np.maximum(c.kind_ids, 0)] >= 0) | (c.kind_ids < 0), axis=1)
            by_object[obj] = c.take(np.flatnonzero(usable))
        cages, ranks = acquired_cages(replace(self.known, cages=by_object), found, n_objects,
                                      n_cages)
        ids = np.where(cages.kind_ids >= 0, remap[np.maximum(cages.kind_ids, 0)], -1)
        query_radius = bounding_radius(local)
        parts: list[Configurations] = []
        provenance: list[Provenance] = []
        for rank, (obj, angle) in enumerate(zip(found.objects, found.angles, strict=True)):
            rows = np.flatnonzero(ranks == rank)
            scale = query_radius / bounding_radius(self.known.disks[obj])
            for factor in [1.0] + ([scale] if abs(scale - 1.0) > 0.05 else []):
                poses = cages.poses[rows].copy()
                poses[..., :2] = poses[..., :2] * factor + centre
                poses[ids[rows] < 0] = 0.0
                parts.append(Configurations(_padded_ids(ids[rows]), _padded_poses(poses)))
                provenance += [Provenance("transferred", source_object=self.known.ids[obj],
                                          rotation_deg=float(np.degrees(angle)),
                                          scale=float(factor))] * len(rows)
        return Configurations.concat(parts), provenance


def _kind_remap(source: Sequence[ToolKind], target: Sequence[ToolKind]) -> NDArray[np.int64]:
    """For each kind of ``source``, the index of the equal kind in ``target`` (-1 if none)."""
    return np.array([next((j for j, t in enumerate(target) if t == s), -1) for s in source],
                    dtype=np.int64)


def _padded_ids(ids: NDArray) -> NDArray[np.int8]:
    out = np.full((ids.shape[0], MAX_TOOLS), -1, dtype=np.int8)
    out[:, : ids.shape[1]] = ids[:, :MAX_TOOLS]
    return out


def _padded_poses(poses: NDArray) -> NDArray[np.float32]:
    out = np.zeros((poses.shape[0], MAX_TOOLS, 3), dtype=np.float32)
    out[:, : poses.shape[1]] = poses[:, :MAX_TOOLS]
    return normalize_theta(out)
