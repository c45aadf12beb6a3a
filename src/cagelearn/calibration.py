"""Calibrating CageMaskNN's ``p_cage`` to the prevalence of C_cage where it is used.

The mask network is trained at ``cage_ratio`` C_cage (10 %) and tested at 50 %, while the
sampler's configurations are in C_cage about 1-3 % of the time, so its raw output is not the
probability it reads as. A :class:`Calibration` maps the raw probability ``p`` to

    p_cal = sigmoid(scale * logit(p) + bias),

fitted on the val split at its natural prevalence (every labelled configuration of the val
objects): ``scale = 1`` with ``bias = logit(natural) - logit(train)`` is the classic prior
correction for the training ratio; :func:`fit_calibration` (Platt scaling: both by maximum
likelihood) also corrects a network that is over- or under-confident. Both are monotone, so
AUROC and AP do not change. :meth:`Calibration.at_prevalence` moves a calibrated model to another
prevalence (e.g. a balanced test set) by the logit prior shift. ``threshold`` is the decision
threshold on ``p_cal`` chosen on val (:func:`best_iou_threshold`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from torchmetrics.functional.classification import binary_calibration_error

from cagelearn.metrics import ECE_BINS

_EPS = 1e-6  # probabilities are clipped to [_EPS, 1 - _EPS] before the logit


def logit(p: ArrayLike) -> NDArray[np.float64]:
    """``log(p / (1 - p))`` of probabilities clipped to ``[1e-6, 1 - 1e-6]``."""
    q = np.clip(np.asarray(p, dtype=np.float64), _EPS, 1 - _EPS)
    return np.log(q) - np.log1p(-q)


def sigmoid(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """``1 / (1 + exp(-z))``, without overflow for large ``|z|``."""
    return 0.5 * (1 + np.tanh(0.5 * z))


def _check_prevalence(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and 0 < value < 1):
        raise ValueError(f"{name} must be a fraction strictly between 0 and 1, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Calibration:
    """``p_cal = sigmoid(scale * logit(p) + bias)`` (see the module docstring).

    Attributes:
        scale, bias: the map on the logit.
        prevalence: C_cage fraction of the data ``p_cal`` is calibrated for.
        threshold: decision threshold on ``p_cal`` (``p_cal >= threshold``: in C_cage).
        method: how it was fitted (``"prior"``, ``"platt"`` or ``"identity"``).
    """

    scale: float = 1.0
    bias: float = 0.0
    prevalence: float = 0.5
    threshold: float = 0.5
    method: str = "identity"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale > 0 and math.isfinite(self.bias)):
            raise ValueError(f"calibration needs a finite scale > 0 and a finite bias, got "
                             f"scale={self.scale!r}, bias={self.bias!r}")
        _check_prevalence("prevalence", self.prevalence)
        if not 0 < self.threshold < 1:
            raise ValueError(f"threshold must lie strictly between 0 and 1, got {self.threshold!r}")

    def __call__(self, p: ArrayLike) -> NDArray[np.float64]:
        """Calibrated probabilities, same shape as the raw probabilities ``p``."""
        return sigmoid(self.scale * logit(p) + self.bias)

    def at_prevalence(self, prevalence: float) -> Calibration:
        """This calibration moved to C_cage fraction ``prevalence`` by the logit prior shift
        (the threshold is moved with it, so the same configurations are called caged)."""
        prevalence = _check_prevalence("prevalence", prevalence)
        shift = float(logit(prevalence) - logit(self.prevalence))
        threshold = float(sigmoid(logit(self.threshold) + shift))
        return replace(self, bias=self.bias + shift, prevalence=prevalence,
                       threshold=min(max(threshold, _EPS), 1 - _EPS))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (stored in checkpoints and JSON)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> Calibration:
        """The calibration of :meth:`to_dict`'s values (``ValueError`` on unknown keys)."""
        unknown = sorted(set(values) - {f for f in cls.__dataclass_fields__})
        if unknown:
            raise ValueError(f"unknown calibration keys {unknown}")
        return cls(**values)


def prior_correction(train_prevalence: float, prevalence: float) -> Calibration:
    """The calibration that only corrects the training ratio: ``scale = 1``,
    ``bias = logit(prevalence) - logit(train_prevalence)``."""
    train_prevalence = _check_prevalence("train_prevalence", train_prevalence)
    prevalence = _check_prevalence("prevalence", prevalence)
    bias = float(logit(prevalence) - logit(train_prevalence))
    return Calibration(scale=1.0, bias=bias, prevalence=prevalence, method="prior")


def fit_calibration(p: ArrayLike, in_cage: ArrayLike) -> Calibration:
    """Platt scaling: ``scale`` and ``bias`` that maximise the likelihood of the labels
    ``in_cage`` (0/1) given the raw probabilities ``p`` (both ``(N,)``, at the prevalence to
    calibrate for, e.g. the val split's natural one)."""
    z, y = _checked(p, in_cage)
    prevalence = float(y.mean())

    def loss(params: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        a, b = params
        t = a * z + b
        nll = np.logaddexp(0.0, t) - y * t  # -log-likelihood per item
        r = sigmoid(t) - y
        return float(nll.mean()), np.array([np.mean(r * z), np.mean(r)])

    start = np.array([1.0, float(logit(prevalence) - np.mean(z))])
    result = minimize(loss, start, jac=True, method="L-BFGS-B",
                      bounds=[(1e-3, 1e3), (-1e3, 1e3)])
    scale, bias = (float(v) for v in result.x)
    return Calibration(scale=scale, bias=bias, prevalence=prevalence, method="platt")


def _checked(p: ArrayLike, in_cage: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    probs = np.asarray(p, dtype=np.float64).ravel()
    labels = np.asarray(in_cage, dtype=np.float64).ravel()
    if probs.shape != labels.shape or probs.size == 0:
        raise ValueError(f"p and in_cage must be non-empty and of one length, got {probs.size} "
                         f"and {labels.size}")
    if not np.all((labels == 0) | (labels == 1)):
        raise ValueError("in_cage must hold 0 / 1 labels")
    if labels.min() == labels.max():
        raise ValueError("calibration needs both C_cage and non-cage configurations")
    if not (np.all(np.isfinite(probs)) and probs.min() >= 0 and probs.max() <= 1):
        raise ValueError("p must hold probabilities in [0, 1]")
    return logit(probs), labels


def expected_calibration_error(p: ArrayLike, in_cage: ArrayLike, n_bins: int = ECE_BINS) -> float:
    """ECE (torchmetrics' binary calibration error, L1 over ``n_bins`` equal-width bins)."""
    probs = torch.as_tensor(np.asarray(p, dtype=np.float32))
    labels = torch.as_tensor(np.asarray(in_cage)).long()
    return float(binary_calibration_error(probs, labels, n_bins=n_bins, norm="l1"))


def brier_score(p: ArrayLike, in_cage: ArrayLike) -> float:
    """Mean squared difference of the probabilities and the 0/1 labels."""
    return float(np.mean((np.asarray(p, dtype=np.float64) - np.asarray(in_cage)) ** 2))


@dataclass(frozen=True)
class Reliability:
    """Per equal-width bin of predicted probability: ``count``, mean ``confidence`` and the
    observed ``frequency`` of C_cage (NaN in empty bins); ``edges`` ``(n_bins + 1,)``."""

    edges: NDArray[np.float64]
    count: NDArray[np.int64]
    confidence: NDArray[np.float64]
    frequency: NDArray[np.float64]


def reliability(p: ArrayLike, in_cage: ArrayLike, n_bins: int = ECE_BINS) -> Reliability:
    """The reliability diagram's numbers for probabilities ``p`` and labels ``in_cage``."""
    probs = np.asarray(p, dtype=np.float64).ravel()
    labels = np.asarray(in_cage, dtype=np.float64).ravel()
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    bins = np.clip(np.searchsorted(edges, probs, side="left") - 1, 0, n_bins - 1)
    count = np.bincount(bins, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        confidence = np.bincount(bins, probs, n_bins) / count
        frequency = np.bincount(bins, labels, n_bins) / count
    return Reliability(edges, count.astype(np.int64), confidence, frequency)


def best_iou_threshold(p: ArrayLike, in_cage: ArrayLike) -> float:
    """The threshold ``t`` on ``p`` whose predicted set ``{p >= t}`` has the largest IoU
    (Jaccard index) with the C_cage configurations: what the placement task's region is
    judged by. Ties go to the highest such threshold."""
    probs = np.asarray(p, dtype=np.float64).ravel()
    labels = np.asarray(in_cage, dtype=bool).ravel()
    order = np.argsort(-probs, kind="stable")
    sorted_p, hits = probs[order], labels[order]
    true_pos = np.cumsum(hits)
    predicted = np.arange(1, probs.size + 1)
    iou = true_pos / (predicted + labels.sum() - true_pos)
    last_of_value = np.r_[sorted_p[1:] != sorted_p[:-1], True]  # cut only between values
    iou = np.where(last_of_value, iou, -1.0)
    k = int(np.argmax(iou))
    return float(min(max(sorted_p[k], _EPS), 1 - _EPS))


def calibration_report(p: ArrayLike, in_cage: ArrayLike) -> dict[str, float]:
    """``{"ece", "brier", "prevalence", "mean_p"}`` of probabilities ``p`` on labels ``in_cage``."""
    probs = np.asarray(p, dtype=np.float64)
    return {
        "ece": expected_calibration_error(probs, in_cage),
        "brier": brier_score(probs, in_cage),
        "prevalence": float(np.mean(in_cage)),
        "mean_p": float(np.mean(probs)),
    }
