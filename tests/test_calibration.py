"""Calibration of p_cage: known answers on synthetic data, ECE / Brier / reliability, thresholds."""

from __future__ import annotations

import numpy as np
import pytest

from cagelearn.calibration import (
    Calibration,
    best_iou_threshold,
    brier_score,
    expected_calibration_error,
    fit_calibration,
    logit,
    prior_correction,
    reliability,
)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1 / (1 + np.exp(-z))


def _miscalibrated(n: int, seed: int, prevalence: float = 0.02):
    """Labels drawn from true probabilities ``q = sigmoid(z)`` at about ``prevalence``, and a
    network's ``p = sigmoid(2 z + 3)``: over-confident and biased towards C_cage, so the known
    calibration is ``sigmoid(0.5 * logit p - 1.5) = q``."""
    rng = np.random.default_rng(seed)
    z = rng.normal(np.log(prevalence / (1 - prevalence)) - 1.0, 2.0, n)
    q = _sigmoid(z)
    y = (rng.random(n) < q).astype(np.int64)
    p = _sigmoid(2.0 * z + 3.0)  # scale 2 too confident, shifted towards C_cage
    return p, y, q


def test_platt_scaling_recovers_the_known_map_and_lowers_ece() -> None:
    p, y, q = _miscalibrated(200_000, seed=0)
    cal = fit_calibration(p, y)
    # logit p = 2 z + 3, so the true map is z = 0.5 * logit p - 1.5
    assert cal.scale == pytest.approx(0.5, abs=0.02)
    assert cal.bias == pytest.approx(-1.5, abs=0.05)
    assert cal.prevalence == pytest.approx(y.mean())
    before = expected_calibration_error(p, y)
    after = expected_calibration_error(cal(p), y)
    assert before > 0.02  # small at a 2 % prevalence: most items sit in the lowest bin
    assert after < before / 5
    assert after == pytest.approx(expected_calibration_error(q, y), abs=0.005)
    assert brier_score(cal(p), y) < brier_score(p, y)
    # monotone: the order (so AUROC / AP) is unchanged
    order = np.argsort(p, kind="stable")
    assert np.all(np.diff(cal(p)[order]) >= 0)


def test_prior_correction_and_shift_are_the_logit_offsets() -> None:
    prior = prior_correction(train_prevalence=0.1, prevalence=0.01)
    assert prior.scale == 1.0
    assert prior.bias == pytest.approx(np.log(0.01 / 0.99) - np.log(0.1 / 0.9))
    # a probability equal to the training prevalence maps to the target prevalence
    assert prior(np.array([0.1]))[0] == pytest.approx(0.01)
    shifted = prior.at_prevalence(0.5)
    assert shifted.prevalence == 0.5
    assert shifted(np.array([0.1]))[0] == pytest.approx(0.5)
    # the threshold moves with the shift: the same items are called caged
    p = np.random.default_rng(1).random(1000)
    assert np.array_equal(prior(p) >= prior.threshold, shifted(p) >= shifted.threshold)


def test_balanced_ece_after_the_prior_shift_is_small_for_a_calibrated_model() -> None:
    p, y, _ = _miscalibrated(200_000, seed=2)
    cal = fit_calibration(p, y)
    rng = np.random.default_rng(3)
    pos, neg = np.flatnonzero(y == 1), np.flatnonzero(y == 0)
    balanced = np.concatenate([pos, rng.choice(neg, pos.size, replace=False)])
    at_half = cal.at_prevalence(0.5)
    assert expected_calibration_error(at_half(p[balanced]), y[balanced]) < 0.02
    assert expected_calibration_error(cal(p[balanced]), y[balanced]) > 0.2


def test_reliability_bins_count_everything() -> None:
    p = np.array([0.01, 0.02, 0.52, 0.55, 0.99])
    y = np.array([0, 0, 1, 0, 1])
    rel = reliability(p, y, n_bins=10)
    assert rel.count.sum() == 5
    assert rel.count[0] == 2 and rel.count[5] == 2 and rel.count[9] == 1
    assert rel.frequency[5] == pytest.approx(0.5)
    assert rel.confidence[9] == pytest.approx(0.99)
    assert np.isnan(rel.frequency[3])


def test_best_iou_threshold_on_a_known_case() -> None:
    p = np.array([0.9, 0.8, 0.7, 0.6, 0.2, 0.1])
    y = np.array([1, 1, 0, 1, 0, 0])
    # cutting at 0.6 keeps 3 of 3 positives among 4: IoU 3/4; at 0.8: 2/3
    assert best_iou_threshold(p, y) == pytest.approx(0.6)


def test_bad_values_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="prevalence"):
        prior_correction(0.1, 1.5)
    with pytest.raises(ValueError, match="threshold"):
        Calibration(threshold=1.0)
    with pytest.raises(ValueError, match="both"):
        fit_calibration(np.array([0.2, 0.3]), np.array([0, 0]))
    with pytest.raises(ValueError, match="unknown calibration keys"):
        Calibration.from_dict({"scale": 1.0, "temperature": 2.0})
    assert logit(np.array([0.0, 1.0])).tolist() == pytest.approx([-13.8155, 13.8155], abs=1e-3)
