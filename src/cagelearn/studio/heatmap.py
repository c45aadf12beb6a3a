"""Where may the last tool go (the paper's Fig. 14/15) for the current formation.

One tool of the formation is moved over a ``size x size`` grid of placements
(:func:`cagelearn.evaluation.placement.placement_grid`: kind and angle kept, collisions left
out); the networks score every collision-free placement at once, and the grid labeller's
truth is then computed in the background so the page can outline the true region where it is
known: first the verified region (:func:`cagelearn.evaluation.verified_region.verify_region`,
grown from the predicted region over the neighbours of certified placements, so the true region
near the prediction is certified in a few hundred labels), then every other placement, the
highest ``p_cage`` first.
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.caging.grid import batch_clearance, grid_resolution
from cagelearn.evaluation.placement import placement_grid
from cagelearn.evaluation.region_rule import (
    WEAK_EXPECTED_IOU,
    expected_iou,
    expected_iou_region,
    placement_features,
    region_iou,
)
from cagelearn.evaluation.verified_region import label_arrays, robust_best, verify_region
from cagelearn.geometry import Disks
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.robustness import planner_robustness
from cagelearn.studio.formation import Formation
from cagelearn.studio.objects import BadInput
from cagelearn.studio.resources import Resources

DEFAULT_SIZE = 48
TRUTH_CHUNK = 64
"""Placements labelled between two looks at whether the heatmap was superseded."""
ROBUST_SEED = 0
"""The verified best placement's robustness is measured under the planner's poses of this seed
(the planner's default)."""


@dataclass
class Heatmap:
    """One heatmap: the grid's cell centres, the valid placements' flat indices ``idx`` (row 0
    at the top) with the networks' ``p_cage`` and Q_cl, the region model's ``P(C_cage)``
    (``region_probability``) and the labeller's truth so far, with the verified region once
    it is known (:func:`label_truth`)."""

    id: int
    size: int
    xs: NDArray[np.float64]
    ys: NDArray[np.float64]
    idx: NDArray[np.int64]
    p_cage: NDArray[np.float64]
    q_net: NDArray[np.float64]
    region_probability: NDArray[np.float64]
    threshold: float
    network_seconds: float
    tools: list[Disks]
    truth_order: NDArray[np.int64]
    true_in_cage: dict[int, bool] = field(default_factory=dict)
    verified: dict[str, Any] | None = None
    truth_seconds: float | None = None
    cancelled: threading.Event = field(default_factory=threading.Event)

    @cached_property
    def in_region(self) -> NDArray[np.bool_]:
        """Which of the ``idx`` placements form the predicted region: the highest expected IoU
        under the shipped region model (``task=placement``'s default rule)."""
        return expected_iou_region(self.region_probability)

    @property
    def region(self) -> NDArray[np.int64]:
        """Flat indices of the predicted region."""
        return self.idx[self.in_region]

    def summary(self) -> dict[str, Any]:
        """What the page draws first (JSON-ready); ``expected_iou`` is the region's expected
        IoU under the region model, ``weak`` whether it is below ``WEAK_EXPECTED_IOU``."""
        confidence = expected_iou(self.region_probability, self.in_region)
        return {"id": self.id, "size": self.size, "xs": self.xs.tolist(), "ys": self.ys.tolist(),
                "idx": self.idx.tolist(), "p_cage": np.round(self.p_cage, 4).tolist(),
                "region": self.region.tolist(), "expected_iou": round(confidence, 4),
                "weak": confidence < WEAK_EXPECTED_IOU,
                "q_cl": np.round(self.q_net, 3).tolist(), "threshold": self.threshold,
                "network_seconds": self.network_seconds, "labelled": 0,
                "total": int(self.idx.size)}

    def truth(self) -> dict[str, Any]:
        """The labeller's verdicts so far: flat indices in C_cage, how many are labelled, the
        verified region once it is known (``verified``: its certified flat indices, labels
        spent, whether it is closed, seconds, the best placement, its exact Q_cl and its
        robustness under the planner's perturbed poses; None before), and once all are
        labelled, the predicted region's IoU with the true one (None before, or where both are
        empty)."""
        found = dict(self.true_in_cage)
        done = len(found) == self.idx.size
        iou = None
        if done:
            true = np.array([found[int(k)] for k in self.idx], dtype=bool)
            iou = region_iou(self.in_region, true)
        return {"id": self.id, "labelled": len(found), "total": int(self.idx.size),
                "in_cage": sorted(k for k, v in found.items() if v),
                "done": done, "seconds": self.truth_seconds, "iou": iou,
                "verified": self.verified}


def network_heatmap(resources: Resources, object_disks: Disks, formation: Formation,
                    moved: int, size: int, heat_id: int) -> Heatmap:
    """The networks' heatmap of moving tool ``moved`` of ``formation``; ``BadInput`` without
    networks, for a bad tool index or grid size."""
    pipes = resources.pipelines
    if pipes is None:
        raise BadInput("the heatmap needs the networks (the server runs without them)")
    if not 0 <= moved < len(formation.kinds):
        raise BadInput(f"tool {moved} is not in the formation of {len(formation.kinds)}")
    if not 8 <= size <= 96:
        raise BadInput(f"heatmap size must be 8 to 96 placements per side, got {size}")
    start = time.perf_counter()
    kinds = [resources.kind(k) for k in formation.kinds]
    fixed = [k.disks(p) for j, (k, p) in enumerate(zip(kinds, formation.poses, strict=True))
             if j != moved]
    fixed_disks = np.concatenate(fixed) if fixed else np.zeros((0, 3))
    grid = placement_grid(object_disks, fixed_disks, kinds[moved],
                          float(formation.poses[moved, 2]), size)
    idx = np.flatnonzero(grid.valid.reshape(-1))
    pipe, every = pipes
    tools = [grid.tools[k] for k in idx]
    if tools:
        p_cage, q_net = resources.run_network(every.evaluate_batch, object_disks, tools)
        eps_col = batch_clearance(object_disks, tools)
        tolerance = np.full(idx.size, grid_resolution(object_disks).tolerance)
        probability = resources.region_model.probability(
            placement_features(p_cage, q_net, eps_col, tolerance))
    else:
        p_cage = q_net = probability = np.zeros(0)
    seconds = time.perf_counter() - start
    return Heatmap(heat_id, size, grid.xs, grid.ys, idx, p_cage, q_net, probability,
                   pipe.threshold, seconds, tools, np.argsort(-p_cage, kind="stable"))


class _Superseded(Exception):
    """The heatmap was replaced while its truth was being labelled."""


def label_truth(heat: Heatmap, labeller: ThreadedLabeller, object_disks: Disks) -> None:
    """Label ``heat``'s placements of ``object_disks`` ``(N, 3)`` until done or cancelled:
    first its verified region (the predicted region, most probable under the region model
    first, grown over the collision-free neighbours of every certified placement until it is
    closed) and its best placement (:func:`robust_best`; ``heat.verified``), then the rest, the
    highest ``p_cage`` first."""
    start = time.perf_counter()

    def label(positions: NDArray[np.int64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        if heat.cancelled.is_set():
            raise _Superseded
        labels = labeller.labels([heat.tools[int(i)] for i in positions])
        for i, lab in zip(positions, labels, strict=True):
            heat.true_in_cage[int(heat.idx[int(i)])] = bool(lab.in_cage)
        return label_arrays(labels)

    try:
        region = verify_region(heat.region_probability, heat.in_region, heat.idx, heat.size,
                               label, int(heat.idx.size))
        seconds = time.perf_counter() - start
        chosen = robust_best(region, lambda positions: planner_robustness(
            labeller, object_disks, [heat.tools[int(i)] for i in positions], ROBUST_SEED))
        heat.verified = {
            "certified": heat.idx[region.certified].tolist(), "labels": region.n_labels,
            "closed": region.closed, "seconds": seconds,
            "best": None if chosen is None else int(heat.idx[chosen.position]),
            "best_q_cl": None if chosen is None else float(region.q_cl[chosen.position]),
            "best_robustness": None if chosen is None else asdict(chosen.robustness)}
        rest = heat.truth_order[~region.labelled[heat.truth_order]]
        for begin in range(0, rest.size, TRUTH_CHUNK):
            label(rest[begin : begin + TRUTH_CHUNK])
    except _Superseded:
        return
    heat.truth_seconds = time.perf_counter() - start
