"""Calibrating a trained CageMaskNN on its dataset (``train.py`` runs it after testing).

The val split at its natural C_cage prevalence (every labelled configuration of the val objects)
fits the :class:`~cagelearn.calibration.Calibration` (Platt scaling) and its decision threshold;
the test split is then scored at its natural prevalence (AP, AUROC, ECE and Brier, raw, prior-
corrected and calibrated) and on the balanced test set after the logit prior shift to its 50 %.
Of the ECEs, :data:`HEADLINE_ECE` is the headline; :data:`ECE_KEYS` says what each one is.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader
from torchmetrics.functional.classification import binary_auroc, binary_average_precision

from cagelearn.calibration import (
    Calibration,
    Reliability,
    best_iou_threshold,
    calibration_report,
    fit_calibration,
    prior_correction,
    reliability,
)
from cagelearn.data.datamodule import CageDataModule
from cagelearn.models.lit import CageLitModule
from cagelearn.models.scores import predict


def predict_probabilities(
    model: CageLitModule, loader: DataLoader
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Raw ``p_cage`` and the 0/1 labels ``(N,)`` of every batch of ``loader``."""
    probs, targets = predict(model, loader)
    return probs, targets["in_cage"].round().astype(np.int64)


HEADLINE_ECE = "calibration/ece"
"""The headline calibration figure: ECE of the calibrated ``p_cage`` on the test split at its
natural C_cage prevalence (the same value as ``test/natural_ece_calibrated``)."""

ECE_KEYS: dict[str, str] = {
    HEADLINE_ECE: "headline: calibrated p_cage, test split at its natural C_cage prevalence",
    "calibration/ece_balanced_after_prior_shift": "calibrated p_cage shifted by the logit prior "
        "correction to the balanced test set's 50 % C_cage (= test/balanced_ece_shifted)",
    "test/ece": "raw p_cage, balanced test set (50 % C_cage), torchmetrics during testing",
    "test/balanced_ece_raw": "raw p_cage, balanced test set (50 % C_cage)",
    "test/balanced_ece_shifted": "calibrated p_cage shifted to the balanced test set's 50 %",
    "test/natural_ece_raw": "raw p_cage, test split at its natural C_cage prevalence",
    "test/natural_ece_prior": "p_cage corrected for the training C_cage ratio only, natural test",
    "test/natural_ece_calibrated": "calibrated p_cage, natural test split (= calibration/ece)",
}
"""What each ECE of a calibrated mask run's ``metrics.json`` is (written there as ``ece_keys``)."""


@dataclass(frozen=True)
class CalibrationOutcome:
    """What :func:`calibrate_mask` found: the ``calibration``, the ``metrics`` (for
    ``metrics.json``) and the natural-prevalence test reliability ``before`` / ``after``."""

    calibration: Calibration
    metrics: dict[str, float]
    before: Reliability
    after: Reliability


def calibrate_mask(model: CageLitModule, datamodule: CageDataModule) -> CalibrationOutcome:
    """Fit ``model``'s calibration on the natural val split and score it on test (see the
    module docstring)."""
    return calibrate_predictions(
        predict_probabilities(model, datamodule.natural_dataloader("val")),
        predict_probabilities(model, datamodule.natural_dataloader("test")),
        predict_probabilities(model, datamodule.test_dataloader()), datamodule.cage_ratio)


Predictions = tuple[NDArray[np.float64], NDArray[np.int64]]
"""Raw ``p_cage`` and 0/1 labels ``(N,)`` of one split (:func:`predict_probabilities`)."""


def calibrate_predictions(val: Predictions, test: Predictions, balanced_test: Predictions,
                          cage_ratio: float) -> CalibrationOutcome:
    """:func:`calibrate_mask` from the predictions on the natural val and test splits and the
    balanced test set, for a network trained at C_cage ratio ``cage_ratio``."""
    (p_val, y_val), (p_test, y_test), (p_bal, y_bal) = val, test, balanced_test
    platt = fit_calibration(p_val, y_val)
    calibration = replace(platt, threshold=best_iou_threshold(platt(p_val), y_val))
    prior = prior_correction(cage_ratio, float(y_val.mean()))
    metrics: dict[str, float] = {
        "test/natural_prevalence": float(y_test.mean()),
        "test/natural_ap": _score(binary_average_precision, p_test, y_test),
        "test/natural_auroc": _score(binary_auroc, p_test, y_test),
        "calibration/threshold": calibration.threshold,
        "calibration/scale": calibration.scale,
        "calibration/bias": calibration.bias,
    }
    for name, probs in (("raw", p_test), ("prior", prior(p_test)),
                        ("calibrated", calibration(p_test))):
        for key, value in calibration_report(probs, y_test).items():
            if key != "prevalence":
                metrics[f"test/natural_{key}_{name}"] = value
    balanced = calibration.at_prevalence(float(y_bal.mean()))
    for name, probs in (("raw", p_bal), ("shifted", balanced(p_bal))):
        for key in ("ece", "brier"):
            metrics[f"test/balanced_{key}_{name}"] = calibration_report(probs, y_bal)[key]
    metrics[HEADLINE_ECE] = metrics["test/natural_ece_calibrated"]
    metrics["calibration/ece_balanced_after_prior_shift"] = metrics["test/balanced_ece_shifted"]
    return CalibrationOutcome(calibration, metrics, reliability(p_test, y_test),
                              reliability(calibration(p_test), y_test))


def _score(metric: Any, p: NDArray[np.float64], y: NDArray[np.int64]) -> float:
    return float(metric(torch.from_numpy(p).float(), torch.from_numpy(y)))


def reliability_figure(before: Reliability, after: Reliability, prevalence: float) -> plt.Figure:
    """Reliability diagram: observed C_cage frequency over mean predicted ``p_cage`` per bin,
    raw and calibrated, with the bins' counts (log scale) below."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(4.2, 5.2), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1]})
    top.plot([0, 1], [0, 1], color="grey", lw=0.8, ls=":", label="perfect")
    for rel, name, colour in ((before, "raw", "tab:red"), (after, "calibrated", "tab:blue")):
        seen = rel.count > 0
        top.plot(rel.confidence[seen], rel.frequency[seen], "o-", color=colour, ms=3, label=name)
        centres = 0.5 * (rel.edges[1:] + rel.edges[:-1])
        bottom.bar(centres, rel.count, width=np.diff(rel.edges), alpha=0.4, color=colour)
    top.set_ylabel("observed C_cage frequency")
    top.set_title(f"test split, natural prevalence {prevalence:.1%}", fontsize=9)
    top.legend(fontsize=8)
    bottom.set_yscale("log")
    bottom.set_xlabel("predicted p_cage")
    bottom.set_ylabel("configs")
    fig.tight_layout()
    return fig
