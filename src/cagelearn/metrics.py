"""Evaluation metrics of CageMaskNN and CageClearanceNN (torchmetrics, accumulate over batches).

* :class:`MaskMetrics`: C_cage membership probabilities ``(B,)`` against labels ``(B,)``
  (1 = in C_cage): AUROC, average precision, F1 and accuracy at a threshold (a prediction is
  positive when ``prob > threshold``, the torchmetrics rule), MSE of the probability (the paper's
  loss), and F1 / accuracy over a grid of thresholds (paper Fig. 10).
* :class:`ClearanceMetrics`: Q_cl predictions against labels, both in workspace units; MSE and MAE
  on the labels scaled by ``q_scale`` (the paper reports them so) and the MSE per Q_cl interval
  (paper Fig. 13).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from torch import nn
from torchmetrics import MeanAbsoluteError, MeanSquaredError, Metric, MetricCollection
from torchmetrics.aggregation import CatMetric
from torchmetrics.classification import (
    BinaryAccuracy,
    BinaryAUROC,
    BinaryAveragePrecision,
    BinaryCalibrationError,
    BinaryF1Score,
)

ECE_BINS = 15
"""Equal-width probability bins of the expected calibration error (torchmetrics' default)."""

DEFAULT_N_THRESHOLDS = 101
"""Thresholds ``0, 0.01, ..., 1`` of the F1 / accuracy curves."""

DEFAULT_Q_CL_EDGES = (0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, math.inf)
"""Q_cl interval edges (workspace units) of the per-interval MSE; intervals are ``[lo, hi)``."""


@dataclass(frozen=True)
class ThresholdCurve:
    """F1 and accuracy at each threshold, all ``(T,)`` float64."""

    thresholds: NDArray[np.float64]
    f1: NDArray[np.float64]
    accuracy: NDArray[np.float64]

    def to_dict(self) -> dict[str, list[float]]:
        """The three arrays as lists (JSON-ready)."""
        return {"thresholds": self.thresholds.tolist(), "f1": self.f1.tolist(),
                "accuracy": self.accuracy.tolist()}


@dataclass(frozen=True)
class IntervalErrors:
    """MSE of the scaled Q_cl per interval of the true Q_cl.

    Attributes:
        edges: ``(K + 1,)`` interval edges in workspace units; interval ``k`` is
            ``[edges[k], edges[k + 1])``.
        mse: ``(K,)`` mean squared error of ``q_scale * Q_cl`` (NaN for an empty interval).
        count: ``(K,)`` number of labels in each interval.
    """

    edges: NDArray[np.float64]
    mse: NDArray[np.float64]
    count: NDArray[np.int64]

    def labels(self) -> list[str]:
        """Interval names for metric keys and plots: ``"q0-1"``, ..., ``"q16-inf"``."""
        return [f"q{lo:g}-{hi:g}" for lo, hi in zip(self.edges[:-1], self.edges[1:], strict=True)]


def _check_same_shape(preds: torch.Tensor, target: torch.Tensor) -> None:
    if preds.ndim != 1 or preds.shape != target.shape:
        raise ValueError(
            f"preds and target must be 1-D of equal length; got {tuple(preds.shape)} and "
            f"{tuple(target.shape)}"
        )


class ThresholdCurves(Metric):
    """Confusion counts at ``n_thresholds`` evenly spaced thresholds in ``[0, 1]``.

    ``update(probs (B,), target (B,) in {0, 1})``; a prediction is positive when
    ``prob > threshold``.
    F1 is 0 where it is undefined (no positive label and no positive prediction).
    """

    full_state_update = False

    def __init__(self, n_thresholds: int = DEFAULT_N_THRESHOLDS, **kwargs):
        super().__init__(**kwargs)
        if n_thresholds < 2:
            raise ValueError(f"n_thresholds must be >= 2; got {n_thresholds}")
        self.n_thresholds = n_thresholds
        for name in ("tp", "fp", "fn", "tn"):
            self.add_state(name, torch.zeros(n_thresholds, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, probs: torch.Tensor, target: torch.Tensor) -> None:
        _check_same_shape(probs, target)
        thresholds = torch.linspace(0.0, 1.0, self.n_thresholds, device=probs.device)
        predicted = probs[None, :] > thresholds[:, None]
        actual = target.bool()[None, :]
        self.tp += (predicted & actual).sum(1)
        self.fp += (predicted & ~actual).sum(1)
        self.fn += (~predicted & actual).sum(1)
        self.tn += (~predicted & ~actual).sum(1)

    def compute(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(f1 (T,), accuracy (T,))`` float64 at thresholds ``linspace(0, 1, T)``."""
        tp, fp, fn, tn = (s.double() for s in (self.tp, self.fp, self.fn, self.tn))
        denominator = 2 * tp + fp + fn
        f1 = torch.where(denominator > 0, 2 * tp / denominator.clamp(min=1), 0.0)
        accuracy = (tp + tn) / (tp + fp + fn + tn).clamp(min=1)
        return f1, accuracy


class IntervalMSE(Metric):
    """Sum of squared errors and counts per interval of the true value.

    ``update(preds (B,), target (B,))`` with ``target >= edges[0]``; ``compute()`` gives
    ``(mse (K,), count (K,))`` tensors, NaN MSE for empty intervals. Preds and target are in the
    units of ``edges``.
    """

    full_state_update = False

    def __init__(self, edges: Sequence[float] = DEFAULT_Q_CL_EDGES, **kwargs):
        super().__init__(**kwargs)
        e = np.asarray(edges, dtype=np.float64)
        if e.ndim != 1 or e.size < 2 or not np.all(np.diff(e) > 0) or np.isnan(e).any():
            raise ValueError(f"edges must be >= 2 strictly increasing values; got {tuple(edges)}")
        self.edges = tuple(float(v) for v in e)
        k = e.size - 1
        self.add_state("sse", torch.zeros(k, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.zeros(k, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, preds: torch.Tensor, target: torch.Tensor) -> None:
        _check_same_shape(preds, target)
        edges = torch.tensor(self.edges, dtype=target.dtype, device=target.device)
        if bool((target < edges[0]).any()):
            raise ValueError(f"target values below the first edge {self.edges[0]}")
        index = (torch.bucketize(target, edges, right=True) - 1).clamp(max=len(self.edges) - 2)
        member = F.one_hot(index, len(self.edges) - 1).double()  # (B, K), deterministic sums
        self.sse += member.T @ (preds.double() - target.double()) ** 2
        self.count += member.sum(0).long()

    def compute(self) -> tuple[torch.Tensor, torch.Tensor]:
        mse = torch.where(self.count > 0, self.sse / self.count.clamp(min=1), torch.nan)
        return mse, self.count


class MaskMetrics(nn.Module):
    """CageMaskNN metrics over batches: ``update(probs, in_cage)``, ``compute()``, ``reset()``.

    Args:
        threshold: decision threshold of F1 and accuracy (positive if ``prob > threshold``).
        n_thresholds: points of the F1 / accuracy curves (:meth:`curve`).
    """

    def __init__(self, threshold: float = 0.5, n_thresholds: int = DEFAULT_N_THRESHOLDS):
        super().__init__()
        self.scores = MetricCollection(
            {
                "auroc": BinaryAUROC(),
                "ap": BinaryAveragePrecision(),
                "f1": BinaryF1Score(threshold),
                "acc": BinaryAccuracy(threshold),
                "ece": BinaryCalibrationError(n_bins=ECE_BINS, norm="l1"),
            }
        )
        self.mse = MeanSquaredError()
        self.curves = ThresholdCurves(n_thresholds)

    def update(self, probs: torch.Tensor, in_cage: torch.Tensor) -> None:
        """Add probabilities ``(B,)`` in ``[0, 1]`` and labels ``(B,)`` in {0, 1}."""
        _check_same_shape(probs, in_cage)
        probs = probs.detach().float()
        labels = in_cage.detach().round().long()
        self.scores.update(probs, labels)
        self.mse.update(probs, labels.float())
        self.curves.update(probs, labels)

    def compute(self) -> dict[str, float]:
        """``{"auroc", "ap", "f1", "acc", "ece", "mse"}`` over everything added since the last
        reset (``ece``: expected calibration error over ``ECE_BINS`` equal-width bins)."""
        values = {name: float(v) for name, v in self.scores.compute().items()}
        values["mse"] = float(self.mse.compute())
        return values

    def curve(self) -> ThresholdCurve:
        """F1 and accuracy over the thresholds (paper Fig. 10)."""
        f1, accuracy = self.curves.compute()
        thresholds = np.linspace(0.0, 1.0, self.curves.n_thresholds)
        return ThresholdCurve(thresholds, f1.cpu().numpy(), accuracy.cpu().numpy())

    def reset(self) -> None:
        self.scores.reset()
        self.mse.reset()
        self.curves.reset()


class ClearanceMetrics(nn.Module):
    """CageClearanceNN metrics over batches: ``update(pred_q_cl, q_cl)``, ``compute()``.

    Both arguments are Q_cl in workspace units; errors are taken on ``q_scale * Q_cl``.

    Args:
        q_scale: label scale of the errors (the paper's 0.1).
        edges: Q_cl interval edges (workspace units) of the per-interval MSE.
    """

    def __init__(self, q_scale: float = 0.1, edges: Sequence[float] = DEFAULT_Q_CL_EDGES):
        super().__init__()
        if not q_scale > 0:
            raise ValueError(f"q_scale must be > 0; got {q_scale}")
        self.q_scale = q_scale
        self.edges = tuple(float(e) for e in edges)
        self.mse = MeanSquaredError()
        self.mae = MeanAbsoluteError()
        self.intervals = IntervalMSE([e * q_scale for e in self.edges])
        self.preds = CatMetric()
        self.targets = CatMetric()

    def update(self, pred_q_cl: torch.Tensor, q_cl: torch.Tensor) -> None:
        """Add predicted and true Q_cl ``(B,)`` (workspace units)."""
        _check_same_shape(pred_q_cl, q_cl)
        pred, true = pred_q_cl.detach().float(), q_cl.detach().float()
        scaled_pred, scaled_true = pred * self.q_scale, true * self.q_scale
        self.mse.update(scaled_pred, scaled_true)
        self.mae.update(scaled_pred, scaled_true)
        self.intervals.update(scaled_pred, scaled_true)
        self.preds.update(pred)
        self.targets.update(true)

    def interval_errors(self) -> IntervalErrors:
        """MSE of the scaled Q_cl per Q_cl interval (paper Fig. 13)."""
        mse, count = self.intervals.compute()
        return IntervalErrors(
            np.asarray(self.edges), mse.cpu().numpy(), count.cpu().numpy().astype(np.int64)
        )

    def compute(self) -> dict[str, float]:
        """``{"mse", "mae"}`` plus ``"mse_<interval>"`` for every non-empty interval."""
        values = {"mse": float(self.mse.compute()), "mae": float(self.mae.compute())}
        errors = self.interval_errors()
        for name, mse, count in zip(errors.labels(), errors.mse, errors.count, strict=True):
            if count > 0:
                values[f"mse_{name}"] = float(mse)
        return values

    def pairs(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """All ``(predicted, true)`` Q_cl added since the last reset, ``(N,)`` each."""
        if not self.preds.value:
            empty = np.zeros(0, np.float32)
            return empty, empty
        return self.preds.compute().cpu().numpy(), self.targets.compute().cpu().numpy()

    def reset(self) -> None:
        for metric in (self.mse, self.mae, self.intervals, self.preds, self.targets):
            metric.reset()
