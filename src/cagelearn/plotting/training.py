"""Training and evaluation figures of the caging networks (matplotlib, headless).

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global figure
state), ready for ``fig.savefig`` or TensorBoard's ``add_figure``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from cagelearn.metrics import IntervalErrors, ThresholdCurve

OBJECT_RGB = np.array([0.85, 0.15, 0.15])
TOOLS_RGB = np.array([0.15, 0.35, 0.85])


def threshold_curves_figure(curves: Mapping[str, ThresholdCurve]) -> Figure:
    """F1 and accuracy against the decision threshold, one line per named curve (paper Fig. 10)."""
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax_f1, ax_acc = fig.subplots(1, 2, sharex=True)
    for name, curve in curves.items():
        ax_f1.plot(curve.thresholds, curve.f1, label=name)
        ax_acc.plot(curve.thresholds, curve.accuracy, label=name)
    for ax, title in ((ax_f1, "F1 score"), (ax_acc, "accuracy")):
        ax.set(xlabel="threshold on P(in C_cage)", title=title, xlim=(0, 1), ylim=(0, 1.02))
        ax.grid(alpha=0.3)
    if curves:
        ax_acc.legend(loc="lower center", fontsize="small")
    return fig


def clearance_scatter_figure(
    true_q_cl: ArrayLike, pred_q_cl: ArrayLike, max_points: int = 5000
) -> Figure:
    """Predicted against true Q_cl (workspace units) with the diagonal.

    At most ``max_points`` points are drawn, an evenly strided subset (deterministic).
    """
    true = np.asarray(true_q_cl, dtype=np.float64).reshape(-1)
    pred = np.asarray(pred_q_cl, dtype=np.float64).reshape(-1)
    if true.shape != pred.shape:
        raise ValueError(f"true_q_cl and pred_q_cl differ in length: {true.size} vs {pred.size}")
    step = max(1, int(np.ceil(true.size / max_points)))
    fig = Figure(figsize=(4, 4), layout="constrained")
    ax = fig.subplots()
    ax.scatter(true[::step], pred[::step], s=4, alpha=0.4, linewidths=0)
    top = max(1.0, float(np.nanmax(np.concatenate([true, pred]), initial=0.0)))
    ax.plot([0, top], [0, top], color="k", lw=0.8)
    ax.set(xlabel="true Q_cl", ylabel="predicted Q_cl", xlim=(0, top), ylim=(0, top))
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    return fig


def interval_mse_figure(errors: IntervalErrors) -> Figure:
    """MSE of the scaled Q_cl per Q_cl interval, sample counts on the bars (paper Fig. 13)."""
    fig = Figure(figsize=(6, 3.2), layout="constrained")
    ax = fig.subplots()
    labels = [name[1:] for name in errors.labels()]
    x = np.arange(len(labels))
    bars = ax.bar(x, np.nan_to_num(errors.mse, nan=0.0))
    ax.bar_label(bars, labels=[str(c) for c in errors.count], fontsize="x-small")
    ax.set_xticks(x, labels, rotation=30)
    ax.set(xlabel="true Q_cl interval", ylabel="MSE (scaled Q_cl)")
    ax.grid(alpha=0.3, axis="y")
    return fig


def composite_rgb(image: ArrayLike) -> np.ndarray:
    """An RGB picture ``(64, 64, 3)`` of a network input ``(2, 64, 64)``: object red, tools blue."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 3 or img.shape[0] != 2:
        raise ValueError(f"image must have shape (2, H, W); got {img.shape}")
    rgb = np.ones((*img.shape[1:], 3))
    for channel, color in ((img[0], OBJECT_RGB), (img[1], TOOLS_RGB)):
        rgb += np.clip(channel, 0, 1)[..., None] * (color - 1.0)
    return np.clip(rgb, 0, 1)


def sample_grid_figure(
    images: ArrayLike,
    predictions: ArrayLike,
    targets: ArrayLike,
    value_name: str = "p",
    per_row: int = 4,
) -> Figure:
    """Network inputs ``(N, 2, 64, 64)`` with their prediction and label ``(N,)`` as titles."""
    imgs = np.asarray(images)
    pred = np.asarray(predictions, dtype=np.float64).reshape(-1)
    true = np.asarray(targets, dtype=np.float64).reshape(-1)
    if imgs.ndim != 4 or not imgs.shape[0] == pred.size == true.size:
        raise ValueError(
            f"images (N, 2, H, W), predictions and targets (N,) must agree; got {imgs.shape}, "
            f"{pred.shape}, {true.shape}"
        )
    if per_row < 1:
        raise ValueError(f"per_row must be >= 1; got {per_row}")
    n = imgs.shape[0]
    rows = max(1, -(-n // per_row))
    fig = Figure(figsize=(1.8 * per_row, 1.9 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, per_row, squeeze=False)).reshape(-1)
    for ax in axes:
        ax.axis("off")
    for k in range(n):
        axes[k].imshow(composite_rgb(imgs[k]), interpolation="nearest")
        axes[k].set_title(f"{value_name}={pred[k]:.2f} true={true[k]:.2f}", fontsize="x-small")
    return fig
