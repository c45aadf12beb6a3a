"""The fitted region rule of ``task=placement`` (``threshold_mode=fitted``): known answers."""

import numpy as np
import pytest

from cagelearn.evaluation.placement import best_mean_iou_threshold, region_iou
from cagelearn.evaluation.region_rule import (
    fit_logistic,
    fit_region_rule,
    placement_features,
)


def test_features_have_their_closed_form():
    p = np.array([0.5, 0.9])
    x = placement_features(p, q_net=np.array([-1.0, 1.0]), eps_col=np.array([2.0, 3.0]),
                           tolerance=np.array([0.5, 0.5]))
    top = np.log(9.0)
    assert x == pytest.approx(np.array([[0.0, -top, 2.0, 1.5], [top, 0.0, 3.0, 1.5]]))


def test_logistic_fit_recovers_a_known_model_and_is_deterministic():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40_000, 2))
    y = rng.random(40_000) < 1 / (1 + np.exp(-(2.0 * x[:, 0] - 0.5 * x[:, 1] - 1.0)))
    weights, bias = fit_logistic(x, y, l2=0.0)
    assert weights == pytest.approx([2.0, -0.5], abs=0.06) and bias == pytest.approx(-1.0, abs=0.05)
    again = fit_logistic(x, y, l2=0.0)
    assert np.array_equal(again[0], weights) and again[1] == bias


def test_logistic_fit_needs_both_classes():
    with pytest.raises(ValueError, match="both classes, got 0 in C_cage of 3"):
        fit_logistic(np.zeros((3, 1)), np.zeros(3, dtype=bool))


def test_fitted_rule_finds_a_region_that_no_p_cage_threshold_finds():
    # two heatmaps whose C_cage region is where the predicted clearance margin is positive,
    # with p_cage uninformative within each and at levels 10x apart between them
    rng = np.random.default_rng(1)
    features, truths, p_levels = [], [], []
    for level in (0.5, 0.05):
        margin = rng.uniform(-2, 2, 500)
        p = level * rng.uniform(0.5, 1.0, 500)
        eps = rng.uniform(1, 3, 500)
        q = eps - margin - 0.3
        features.append(placement_features(p, q, eps, np.full(500, 0.3)))
        truths.append(margin > 0)
        p_levels.append(p)
    rule = fit_region_rule(features, truths, best_mean_iou_threshold)
    fitted = [region_iou(rule.probability(f) >= rule.threshold, t)
              for f, t in zip(features, truths, strict=True)]
    assert min(fitted) > 0.95
    t = best_mean_iou_threshold(p_levels, truths)
    by_p = [region_iou(p >= t, y) for p, y in zip(p_levels, truths, strict=True)]
    assert np.mean(by_p) < 0.7
