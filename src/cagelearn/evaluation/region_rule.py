"""The region rules of ``task=placement``: how a heatmap's scores become its predicted C_cage
region, each rule tuned on tuning heatmaps and scored on test ones (:data:`THRESHOLD_MODES`):
``absolute`` and ``relative`` thresholds on ``p_cage``, and two rules on a region model.

One threshold on ``p_cage`` fits no placement heatmap well: the level of ``p_cage`` varies from
object to object while each heatmap still orders its placements almost perfectly. The region
model adds what the geometry of a placement says about C_cage membership, which holds iff the
tools' clearance ``eps_col`` exceeds Q_cl by more than the labeller's error bound. The
clearance ``eps_col`` and the bound come from the disks alone (no labelling), Q_cl from
CageClearanceNN. A logistic model of C_cage on four features is fit on the tuning heatmaps'
placements (:class:`RegionModel`). Its probability gives the region in one of two ways:

* ``fitted``: the probability at or above the threshold with the best mean IoU on the tuning
  heatmaps;
* ``expected_iou``: per heatmap, the placements that maximise the expected IoU under the
  model's probabilities (:func:`expected_iou_region`): no threshold, so the region follows each
  heatmap's own level.

The features, per placement:

* ``logit_p``: logit of the calibrated ``p_cage``;
* ``logit_p_below_top``: that logit minus the heatmap's highest (``<= 0``);
* ``eps_col``: the object-tool clearance (workspace units);
* ``margin``: ``eps_col - max(q_net, 0) - tolerance`` (workspace units), positive where the
  predicted Q_cl would put the placement in C_cage.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from cagelearn.calibration import logit, sigmoid

log = logging.getLogger(__name__)

FEATURE_NAMES = ("logit_p", "logit_p_below_top", "eps_col", "margin")
L2 = 1e-3  # ridge on the standardised weights (not the bias), per placement
NEWTON_STEPS = 50
NEWTON_TOLERANCE = 1e-10  # on the largest change of a weight
THRESHOLD_MODES = ("absolute", "relative", "fitted", "expected_iou")
MODEL_MODES = ("fitted", "expected_iou")  # the rules on the region model (fit on tuning heatmaps)


class PlacementScores(Protocol):
    """What a region rule reads of one heatmap, each ``(B,)`` over its ``B`` collision-free
    placements: the pipeline's ``p_cage`` and ``q_net``, the tools' clearance ``eps_col`` and the
    labeller's ``tolerance`` (workspace units), and the labeller's ``in_cage``."""

    @property
    def p_cage(self) -> NDArray[np.float64]: ...
    @property
    def q_net(self) -> NDArray[np.float64]: ...
    @property
    def eps_col(self) -> NDArray[np.float64]: ...
    @property
    def tolerance(self) -> NDArray[np.float64]: ...
    @property
    def in_cage(self) -> NDArray[np.bool_]: ...


def placement_features(p_cage: NDArray[np.float64], q_net: NDArray[np.float64],
                       eps_col: NDArray[np.float64], tolerance: NDArray[np.float64],
                       ) -> NDArray[np.float64]:
    """The features ``(B, 4)`` (:data:`FEATURE_NAMES`) of one heatmap's ``B`` placements."""
    if p_cage.size == 0:
        raise ValueError("a heatmap without collision-free placements has no features")
    z = logit(p_cage)
    return np.stack([z, z - z.max(), eps_col, eps_col - np.maximum(q_net, 0) - tolerance], 1)


@dataclass(frozen=True, eq=False)
class RegionModel:
    """``P(C_cage) = sigmoid(weights . (x - mean) / scale + bias)`` on the features ``x``."""

    mean: NDArray[np.float64]
    scale: NDArray[np.float64]
    weights: NDArray[np.float64]
    bias: float

    def probability(self, features: NDArray[np.float64]) -> NDArray[np.float64]:
        """``P(C_cage)`` ``(B,)`` of placements with ``features`` ``(B, 4)``."""
        return sigmoid((features - self.mean) / self.scale @ self.weights + self.bias)

    def to_dict(self) -> dict[str, Any]:
        """The model as plain numbers (``results.json``)."""
        return {"features": list(FEATURE_NAMES), "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "weights": self.weights.tolist(),
                "bias": self.bias}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RegionModel:
        """The model of :meth:`to_dict`'s numbers; ``ValueError`` naming what is off (other
        features, a vector of the wrong length, a non-finite or non-positive scale)."""
        if data.get("features") != list(FEATURE_NAMES):
            raise ValueError(f"a region model on features {data.get('features')!r}, not "
                             f"{list(FEATURE_NAMES)}")
        vectors = {}
        for key in ("mean", "scale", "weights"):
            vector = np.asarray(data.get(key), dtype=np.float64)
            if vector.shape != (len(FEATURE_NAMES),) or not np.all(np.isfinite(vector)):
                raise ValueError(f"region model {key!r} must be {len(FEATURE_NAMES)} finite "
                                 f"numbers, got {data.get(key)!r}")
            vectors[key] = vector
        if np.any(vectors["scale"] <= 0):
            raise ValueError(f"region model scales must be positive, got {data['scale']!r}")
        bias = data.get("bias")
        if isinstance(bias, bool) or not isinstance(bias, int | float) or not np.isfinite(bias):
            raise ValueError(f"region model bias must be a finite number, got {bias!r}")
        return cls(vectors["mean"], vectors["scale"], vectors["weights"], float(bias))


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


def fit_region_model(features: list[NDArray[np.float64]], truths: list[NDArray[np.bool_]],
                     ) -> RegionModel:
    """The model fit on tuning heatmaps (``features`` ``(B_i, 4)`` and C_cage ``truths``
    ``(B_i,)`` per heatmap), on standardised features."""
    x = np.concatenate(features)
    mean, scale = x.mean(0), x.std(0)
    scale = np.where(scale > 0, scale, 1.0)
    weights, bias = fit_logistic((x - mean) / scale, np.concatenate(truths))
    return RegionModel(mean, scale, weights, bias)


def expected_iou_region(probability: NDArray[np.float64]) -> NDArray[np.bool_]:
    """The region ``(B,)`` of one heatmap that maximises its expected IoU with the true region,
    given each placement's ``probability`` ``(B,)`` of C_cage.

    Among regions of ``k`` placements the most probable ``k`` have both the largest expected
    intersection ``I_k`` (their summed probability) and the smallest expected union
    ``k + sum(probability) - I_k``. The region is the ``k >= 1`` with the largest ratio
    ``I_k / U_k`` (the ratio of expectations, as in Nowozin, CVPR 2014, for independent
    placements; ties: the smallest ``k``; equal probabilities: the lower index first). A
    heatmap of a C_cage base configuration has a non-empty true region, so ``k = 0`` is not
    offered."""
    region = np.zeros(probability.size, dtype=bool)
    if probability.size == 0:
        return region
    order = np.argsort(-probability, kind="stable")
    intersection = np.cumsum(probability[order])
    union = np.arange(1, probability.size + 1) + probability.sum() - intersection
    region[order[: int(np.argmax(intersection / union)) + 1]] = True
    return region


def expected_iou(probability: NDArray[np.float64], region: NDArray[np.bool_]) -> float:
    """The expected IoU of ``region`` ``(B,)`` with the true region, given each placement's
    ``probability`` ``(B,)`` of C_cage: ``sum_region P / (|region| + sum P - sum_region P)``,
    the ratio that :func:`expected_iou_region` maximises (0 for an empty union)."""
    inside = float(probability[region].sum())
    union = float(region.sum()) + float(probability.sum()) - inside
    return inside / union if union > 0 else 0.0


def region_scores(p_cage: NDArray[np.float64], mode: str) -> NDArray[np.float64]:
    """What the region's threshold applies to: ``p_cage`` (``absolute``) or ``p_cage`` over its
    maximum on the heatmap (``relative``; all zero stays zero)."""
    if mode == "absolute" or p_cage.size == 0:
        return p_cage
    top = float(p_cage.max())
    return p_cage / top if top > 0 else p_cage


def region_iou(pred: NDArray[np.bool_], true: NDArray[np.bool_]) -> float | None:
    """Intersection over union of two boolean regions (None if both are empty)."""
    union = int(np.sum(pred | true))
    return None if union == 0 else float(np.sum(pred & true) / union)


def best_mean_iou_threshold(scores: list[NDArray[np.float64]],
                            truths: list[NDArray[np.bool_]]) -> float:
    """The threshold on ``scores`` (one array per heatmap) with the best mean IoU of the
    predicted (``score >= t``) and true regions over the heatmaps; candidates are the scores
    themselves (ties: the highest)."""
    candidates = np.unique(np.concatenate(scores))[::-1]
    if candidates.size > 2000:
        candidates = np.quantile(candidates, np.linspace(1, 0, 2000))
    best, best_iou = float(candidates[0]), -1.0
    for t in candidates:
        ious = [region_iou(s >= t, y) for s, y in zip(scores, truths, strict=True)]
        mean = float(np.mean([v for v in ious if v is not None] or [0.0]))
        if mean > best_iou:
            best, best_iou = float(t), mean
    return min(max(best, 1e-9), 1 - 1e-9)


def heatmap_features(heat: PlacementScores) -> NDArray[np.float64]:
    """The region model's features ``(B, 4)`` of a heatmap's collision-free placements."""
    return placement_features(heat.p_cage, heat.q_net, heat.eps_col, heat.tolerance)


@dataclass(frozen=True)
class ThresholdRule:
    """The region ``region_scores(p_cage, mode) >= threshold`` (``absolute`` / ``relative``)."""

    mode: str
    threshold: float

    def region(self, heat: PlacementScores) -> NDArray[np.bool_]:
        return region_scores(heat.p_cage, self.mode) >= self.threshold


def model_probability(model: RegionModel, heat: PlacementScores) -> NDArray[np.float64]:
    """The region model's ``P(C_cage)`` on a heatmap's collision-free placements."""
    if heat.p_cage.size == 0:
        return np.zeros(0)
    return model.probability(heatmap_features(heat))


@dataclass(frozen=True)
class FittedRule:
    """The region ``P(C_cage) >= threshold`` of the region model (``fitted``)."""

    model: RegionModel
    threshold: float

    def region(self, heat: PlacementScores) -> NDArray[np.bool_]:
        return model_probability(self.model, heat) >= self.threshold


@dataclass(frozen=True)
class ExpectedIoURule:
    """The region of the highest expected IoU under the region model (``expected_iou``)."""

    model: RegionModel
    threshold: None = None  # none to tune: each heatmap's region follows its probabilities

    def region(self, heat: PlacementScores) -> NDArray[np.bool_]:
        return expected_iou_region(model_probability(self.model, heat))


RegionRule = ThresholdRule | FittedRule | ExpectedIoURule

WEAK_EXPECTED_IOU = 0.4
"""A region whose expected IoU under its own region model is below this is flagged weak. On the
paper PC-band's val objects ranked 41-72 the flagged ones scored 0.46 and the others 0.67
(docs/eval_pipeline_tasks.md)."""


def rule_probability(rule: RegionRule, heat: PlacementScores) -> NDArray[np.float64] | None:
    """``rule``'s region model's ``P(C_cage)`` on ``heat`` ``(B,)`` (None for a threshold
    rule, which has no model)."""
    if isinstance(rule, FittedRule | ExpectedIoURule):
        return model_probability(rule.model, heat)
    return None


def region_confidence(rule: RegionRule, heat: PlacementScores, region: NDArray[np.bool_],
                      ) -> float | None:
    """The expected IoU of ``rule``'s ``region`` on ``heat`` under the rule's own region model
    (the rule's estimate of how well it placed; None for a threshold rule, which has none)."""
    probability = rule_probability(rule, heat)
    return None if probability is None else expected_iou(probability, region)


def tune_rule(mode: str, tuning: list[PlacementScores], model: RegionModel | None = None,
              ) -> RegionRule:
    """The rule of ``mode`` on the ``tuning`` heatmaps: a threshold rule with the best mean IoU
    there, or a rule on the region ``model`` (fit on their placements unless given; ``fitted``:
    its threshold chosen so)."""
    truths = [h.in_cage for h in tuning]
    if mode in MODEL_MODES:
        if model is None:
            model = fit_region_model([heatmap_features(h) for h in tuning], truths)
        if mode == "expected_iou":
            return ExpectedIoURule(model)
        return FittedRule(model, best_mean_iou_threshold(
            [model_probability(model, h) for h in tuning], truths))
    return ThresholdRule(mode, best_mean_iou_threshold(
        [region_scores(h.p_cage, mode) for h in tuning], truths))


def tune_rules(tuning: list[PlacementScores], required: str) -> dict[str, RegionRule]:
    """Every rule of :data:`THRESHOLD_MODES` tuned on the ``tuning`` heatmaps (the two model
    rules on one fit). The ``required`` mode's failure raises; another mode that cannot be tuned
    (e.g. the model on heatmaps of one class) is left out with a warning."""
    rules: dict[str, RegionRule] = {}
    model: RegionModel | None = None
    for mode in THRESHOLD_MODES:
        try:
            rules[mode] = tune_rule(mode, tuning, model)
        except ValueError as error:
            if mode == required:
                raise
            log.warning("placement rule %r not compared: %s", mode, error)
            continue
        if isinstance(rules[mode], FittedRule | ExpectedIoURule):
            model = rules[mode].model
    return rules


def compare_rules(rules: dict[str, RegionRule],
                  test: list[PlacementScores]) -> dict[str, Any]:
    """Each rule scored on the ``test`` heatmaps: ``{mode: {threshold, mean_iou, iou (per test
    heatmap, None where both regions are empty)}}``."""
    compared = {}
    for mode, rule in rules.items():
        ious = [region_iou(rule.region(h), h.in_cage) for h in test]
        known = [v for v in ious if v is not None]
        compared[mode] = {"threshold": rule.threshold, "iou": ious,
                          "mean_iou": float(np.mean(known)) if known else None}
    return compared
