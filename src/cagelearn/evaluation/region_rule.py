"""The fitted region rule of ``task=placement`` (``threshold_mode=fitted``).

One threshold on ``p_cage`` fits no placement heatmap well: the level of ``p_cage`` varies from
object to object while each heatmap still orders its placements almost perfectly. The fitted
rule adds what the geometry of a placement says about C_cage membership, which holds iff the
tools' clearance ``eps_col`` exceeds Q_cl by more than the labeller's error bound. The
clearance ``eps_col`` and the bound come from the disks alone (no labelling), Q_cl from
CageClearanceNN. A logistic model of C_cage on four features is fit on the tuning heatmaps'
placements, and the region is its probability at or above the threshold with the best mean IoU
there. The features, per placement:

* ``logit_p``: logit of the calibrated ``p_cage``;
* ``logit_p_below_top``: that logit minus the heatmap's highest (``<= 0``);
* ``eps_col``: the object-tool clearance (workspace units);
* ``margin``: ``eps_col - max(q_net, 0) - tolerance`` (workspace units), positive where the
  predicted Q_cl would put the placement in C_cage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.calibration import logit, sigmoid

FEATURE_NAMES = ("logit_p", "logit_p_below_top", "eps_col", "margin")
L2 = 1e-3  # ridge on the standardised weights (not the bias), per placement
NEWTON_STEPS = 50
NEWTON_TOLERANCE = 1e-10  # on the largest change of a weight


def placement_features(p_cage: NDArray[np.float64], q_net: NDArray[np.float64],
                       eps_col: NDArray[np.float64], tolerance: NDArray[np.float64],
                       ) -> NDArray[np.float64]:
    """The features ``(B, 4)`` (:data:`FEATURE_NAMES`) of one heatmap's ``B`` placements."""
    if p_cage.size == 0:
        raise ValueError("a heatmap without collision-free placements has no features")
    z = logit(p_cage)
    return np.stack([z, z - z.max(), eps_col, eps_col - np.maximum(q_net, 0) - tolerance], 1)


@dataclass(frozen=True, eq=False)
class FittedRegionRule:
    """``P(C_cage) = sigmoid(weights . (x - mean) / scale + bias)`` on the features ``x``; the
    region is ``P >= threshold``."""

    mean: NDArray[np.float64]
    scale: NDArray[np.float64]
    weights: NDArray[np.float64]
    bias: float
    threshold: float

    def probability(self, features: NDArray[np.float64]) -> NDArray[np.float64]:
        """``P(C_cage)`` ``(B,)`` of placements with ``features`` ``(B, 4)``."""
        return sigmoid((features - self.mean) / self.scale @ self.weights + self.bias)

    def to_dict(self) -> dict[str, Any]:
        """The rule as plain numbers (``results.json``)."""
        return {"features": list(FEATURE_NAMES), "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "weights": self.weights.tolist(),
                "bias": self.bias, "threshold": self.threshold}


def fit_logistic(x: NDArray[np.float64], y: NDArray[np.bool_], l2: float = L2,
                 ) -> tuple[NDArray[np.float64], float]:
    """Weights ``(F,)`` and bias of the ridge-penalised logistic regression of ``y`` on the
    standardised ``x`` ``(n, F)``: mean log loss + ``l2 * |w|^2``, by Newton's method (strictly
    convex, so the minimum is unique and the result deterministic)."""
    if not y.any() or y.all():
        raise ValueError(f"the fitted region rule needs placements of both classes, got "
                         f"{int(y.sum())} in C_cage of {y.size}")
    n, f = x.shape
    design = np.hstack([x, np.ones((n, 1))])
    penalty = np.diag([2 * l2] * f + [0.0])
    theta = np.zeros(f + 1)
    for _ in range(NEWTON_STEPS):
        p = sigmoid(design @ theta)
        gradient = design.T @ (p - y) / n + penalty @ theta
        hessian = (design * (p * (1 - p))[:, None]).T @ design / n + penalty
        step = np.linalg.solve(hessian, gradient)
        theta -= step
        if np.max(np.abs(step)) < NEWTON_TOLERANCE:
            break
    return theta[:f], float(theta[f])


def fit_region_rule(features: list[NDArray[np.float64]], truths: list[NDArray[np.bool_]],
                    choose_threshold: Callable[[list[NDArray[np.float64]],
                                               list[NDArray[np.bool_]]], float],
                    ) -> FittedRegionRule:
    """The rule fit on tuning heatmaps (``features`` ``(B_i, 4)`` and C_cage ``truths``
    ``(B_i,)`` per heatmap); its threshold is ``choose_threshold(probabilities, truths)``
    (one array per heatmap)."""
    x = np.concatenate(features)
    mean, scale = x.mean(0), x.std(0)
    scale = np.where(scale > 0, scale, 1.0)
    weights, bias = fit_logistic((x - mean) / scale, np.concatenate(truths))
    rule = FittedRegionRule(mean, scale, weights, bias, threshold=0.5)
    threshold = choose_threshold([rule.probability(f) for f in features], truths)
    return replace(rule, threshold=float(threshold))
