"""Metrics against hand-computed values, and the training figures on tiny inputs."""

import math

import numpy as np
import pytest
import torch
from matplotlib.figure import Figure

from cagelearn.metrics import ClearanceMetrics, IntervalMSE, MaskMetrics, ThresholdCurves
from cagelearn.plotting.training import (
    OBJECT_RGB,
    clearance_scatter_figure,
    composite_rgb,
    interval_mse_figure,
    sample_grid_figure,
    threshold_curves_figure,
)

# Hand example: at 0.5 the predictions are [0, 1, 0, 1, 1]: TP 2, FP 1, FN 1, TN 1.
PROBS = torch.tensor([0.2, 0.6, 0.4, 0.9, 0.7])
LABELS = torch.tensor([0.0, 0.0, 1.0, 1.0, 1.0])
# Positive/negative pairs ranked correctly: 0.4>0.2, 0.9>both, 0.7>both -> 5 of 6.
# Ranking 0.9(P) 0.7(P) 0.6(N) 0.4(P) 0.2(N): precision at the positives 1, 1, 3/4.
EXPECTED = {
    "auroc": 5 / 6,
    "ap": (1 + 1 + 0.75) / 3,
    "f1": 2 * 2 / (2 * 2 + 1 + 1),
    "acc": 3 / 5,
    "mse": (0.04 + 0.36 + 0.36 + 0.01 + 0.09) / 5,
    "ece": (0.2 + 0.6 + 0.6 + 0.1 + 0.3) / 5,  # each probability alone in its 1/15-wide bin
}


def test_mask_metrics_hand_example():
    m = MaskMetrics()
    m.update(PROBS, LABELS)
    values = m.compute()
    assert values.keys() == EXPECTED.keys()
    for name, expected in EXPECTED.items():
        assert values[name] == pytest.approx(expected, abs=1e-6), name


def test_mask_metrics_perfect_predictions():
    m = MaskMetrics()
    labels = torch.tensor([1.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    m.update(0.1 + 0.8 * labels, labels)
    values = m.compute()
    for name in ("auroc", "ap", "f1", "acc"):
        assert values[name] == pytest.approx(1.0), name
    assert values["mse"] == pytest.approx(0.01)


def test_mask_metrics_accumulate_over_batches_and_reset():
    m = MaskMetrics()
    m.update(PROBS[:2], LABELS[:2])
    m.update(PROBS[2:], LABELS[2:])
    values = m.compute()
    for name, expected in EXPECTED.items():
        assert values[name] == pytest.approx(expected, abs=1e-6), name
    m.reset()
    m.update(LABELS, LABELS)
    assert m.compute()["acc"] == 1.0


def test_threshold_curves_hand_example():
    m = MaskMetrics(n_thresholds=11)
    m.update(PROBS, LABELS)
    curve = m.curve()
    np.testing.assert_allclose(curve.thresholds, np.linspace(0, 1, 11))
    assert curve.f1[5] == pytest.approx(EXPECTED["f1"])  # threshold 0.5: same rule as F1 score
    assert curve.accuracy[5] == pytest.approx(EXPECTED["acc"])
    assert curve.f1[0] == pytest.approx(2 * 3 / (2 * 3 + 2))  # threshold 0: all positive
    assert curve.accuracy[0] == pytest.approx(3 / 5)
    assert curve.f1[-1] == 0.0  # threshold 1: none positive, F1 defined as 0
    assert curve.accuracy[-1] == pytest.approx(2 / 5)


def test_metric_inputs_are_checked():
    with pytest.raises(ValueError, match="equal length"):
        MaskMetrics().update(PROBS, LABELS[:3])
    with pytest.raises(ValueError, match="n_thresholds"):
        ThresholdCurves(1)
    with pytest.raises(ValueError, match="edges"):
        IntervalMSE((0.0, 2.0, 1.0))
    with pytest.raises(ValueError, match="q_scale"):
        ClearanceMetrics(q_scale=0.0)
    with pytest.raises(ValueError, match="below the first edge"):
        ClearanceMetrics().update(torch.tensor([1.0]), torch.tensor([-1.0]))


def test_clearance_metrics_hand_example():
    m = ClearanceMetrics(q_scale=0.1, edges=(0.0, 1.0, 2.0, 8.0, math.inf))
    true = torch.tensor([0.5, 1.5, 1.0, 3.0])
    pred = torch.tensor([0.5, 2.5, 0.0, 5.0])  # scaled errors 0, 0.1, -0.1, 0.2
    m.update(pred, true)
    values = m.compute()
    assert values["mse"] == pytest.approx(0.06 / 4)
    assert values["mae"] == pytest.approx(0.4 / 4)
    assert values["mse_q0-1"] == pytest.approx(0.0, abs=1e-12)
    assert values["mse_q1-2"] == pytest.approx(0.01)  # 1.0 falls in [1, 2)
    assert values["mse_q2-8"] == pytest.approx(0.04)
    assert "mse_q8-inf" not in values  # empty interval
    errors = m.interval_errors()
    np.testing.assert_array_equal(errors.count, [1, 2, 1, 0])
    assert np.isnan(errors.mse[-1])
    np.testing.assert_allclose(errors.edges, [0, 1, 2, 8, np.inf])
    got_pred, got_true = m.pairs()
    np.testing.assert_allclose(got_pred, pred.numpy())
    np.testing.assert_allclose(got_true, true.numpy())
    m.reset()
    assert m.pairs()[0].size == 0


def test_figures_return_figures_on_tiny_inputs():
    m = MaskMetrics(n_thresholds=5)
    m.update(PROBS, LABELS)
    assert isinstance(threshold_curves_figure({"a": m.curve(), "b": m.curve()}), Figure)
    assert isinstance(clearance_scatter_figure([0.0, 2.0, 5.0], [0.5, 1.5, 6.0]), Figure)
    c = ClearanceMetrics()
    c.update(torch.tensor([1.0, 3.0]), torch.tensor([1.5, 2.5]))
    assert isinstance(interval_mse_figure(c.interval_errors()), Figure)
    images = np.random.default_rng(0).random((3, 2, 64, 64))
    fig = sample_grid_figure(images, [0.1, 0.5, 0.9], [0, 1, 1], per_row=2)
    assert isinstance(fig, Figure)
    assert sum(ax.has_data() for ax in fig.axes) == 3
    with pytest.raises(ValueError, match="must agree"):
        sample_grid_figure(images, [0.1], [0, 1, 1])


def test_composite_rgb_colours():
    image = np.zeros((2, 64, 64))
    image[0, 0, 0] = 1.0
    rgb = composite_rgb(image)
    np.testing.assert_allclose(rgb[0, 0], OBJECT_RGB)
    np.testing.assert_allclose(rgb[1, 1], [1.0, 1.0, 1.0])
