"""The region rules of ``task=placement`` (``threshold_mode=fitted`` / ``expected_iou``): known
answers."""

from types import SimpleNamespace

import numpy as np
import pytest

from cagelearn.evaluation.region_rule import (
    ExpectedIoURule,
    ThresholdRule,
    best_mean_iou_threshold,
    expected_iou,
    expected_iou_region,
    fit_logistic,
    fit_region_model,
    placement_features,
    region_confidence,
    region_iou,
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
    model = fit_region_model(features, truths)
    threshold = best_mean_iou_threshold([model.probability(f) for f in features], truths)
    fitted = [region_iou(model.probability(f) >= threshold, t)
              for f, t in zip(features, truths, strict=True)]
    assert min(fitted) > 0.95
    expected = [region_iou(expected_iou_region(model.probability(f)), t)
                for f, t in zip(features, truths, strict=True)]
    assert min(expected) > 0.95
    t = best_mean_iou_threshold(p_levels, truths)
    by_p = [region_iou(p >= t, y) for p, y in zip(p_levels, truths, strict=True)]
    assert np.mean(by_p) < 0.7


def test_expected_iou_region_is_the_best_of_all_regions():
    # brute force over every non-empty region of 10 placements: the top-k search is exact
    rng = np.random.default_rng(2)
    for _ in range(20):
        p = rng.beta(0.5, 0.5, 10)
        regions = (np.arange(1, 2**10)[:, None] >> np.arange(10)) & 1 == 1
        best = max(expected_iou(p, r) for r in regions)
        assert expected_iou(p, expected_iou_region(p)) == pytest.approx(best, rel=1e-12)


def test_expected_iou_region_known_answers():
    # certain placements: the region is exactly the caged ones
    p = np.array([0.0, 1.0, 1.0, 0.0])
    assert expected_iou_region(p).tolist() == [False, True, True, False]
    # one certain placement beside an uncertain one: the uncertain one joins iff p >= 1/2
    # (1 / (1 + p) against (1 + p) / 2)
    assert expected_iou_region(np.array([1.0, 0.5])).tolist() == [True, True]
    assert expected_iou_region(np.array([1.0, 0.4])).tolist() == [True, False]
    # a heatmap without a likely cage still gets its most probable placement
    assert expected_iou_region(np.array([0.01, 0.02, 0.0])).tolist() == [False, True, False]
    assert expected_iou_region(np.zeros(0)).size == 0


def test_a_region_states_its_expected_iou():
    # {1, 0.5}: both placements give 1.5 / (2 + 1.5 - 1.5), the first alone 1 / (1 + 1.5 - 1)
    p = np.array([1.0, 0.5])
    assert expected_iou(p, np.array([True, True])) == pytest.approx(0.75)
    assert expected_iou(p, np.array([True, False])) == pytest.approx(2 / 3)
    assert expected_iou(np.zeros(2), np.zeros(2, dtype=bool)) == 0.0
    # a rule on a region model states its region's; a threshold rule has no model to ask
    rng = np.random.default_rng(3)
    margin, eps = rng.uniform(-2, 2, 300), rng.uniform(1, 3, 300)
    heat = SimpleNamespace(p_cage=rng.uniform(0.1, 0.9, 300), q_net=eps - margin - 0.3,
                           eps_col=eps, tolerance=np.full(300, 0.3), in_cage=margin > 0)
    features = placement_features(heat.p_cage, heat.q_net, heat.eps_col, heat.tolerance)
    rule = ExpectedIoURule(fit_region_model([features], [heat.in_cage]))
    probability = rule.model.probability(features)
    region = rule.region(heat)
    assert region_confidence(rule, heat, region) == expected_iou(probability, region)
    assert region_confidence(rule, heat, region) > 0.8  # a sharp model is sure of its region
    assert region_confidence(ThresholdRule("absolute", 0.5), heat, region) is None
