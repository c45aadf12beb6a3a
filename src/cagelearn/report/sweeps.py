"""Per-sweep tables and figures: ours beside the paper's (see :mod:`cagelearn.report.paper`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from cagelearn.report import paper
from cagelearn.report.runs import ALL_OBJECTS, Run

Cell = str | int | float | None


@dataclass(frozen=True)
class Report:
    """A sweep's table (``columns`` and ``rows``), its figure and notes on the paper."""

    title: str
    columns: list[str]
    rows: list[list[Cell]]
    figure: Figure
    notes: str = ""


def _metric(run: Run, key: str) -> float | None:
    value = run.metrics.get(key)
    return None if value is None or not math.isfinite(value) else float(value)


def _objects_key(n: int | str) -> float:
    """Sort key (and log-axis position) of a training-object count, ``"all"`` last."""
    return math.inf if n == ALL_OBJECTS else float(n)


def _interval_keys(runs: Sequence[Run]) -> list[str]:
    """The ``test/mse_q..`` metric names present, in interval order."""
    keys = {k for r in runs for k in r.metrics if k.startswith("test/mse_q")}
    return sorted(keys, key=lambda k: float(k.removeprefix("test/mse_q").split("-")[0]))


def _curves_axis(ax, runs: Sequence[Run], label: Callable[[Run], str], which: str) -> None:
    for run in runs:
        if run.curves is not None:
            ax.plot(run.curves["thresholds"], run.curves[which], label=label(run))
    ax.set_xlabel("threshold")
    ax.set_ylabel(which)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def cage_ratio(runs: Sequence[Run]) -> Report:
    """Sec. 7.1, Fig. 10: test MSE / AUROC / AP by training C_cage fraction and architecture."""
    runs = sorted(runs, key=lambda r: (r.arch, r.cage_ratio))
    columns = ["arch", "cage ratio", "test MSE", "paper MSE", "test AUROC", "test AP",
               "test F1 @0.5", "test acc @0.5"]
    rows = [
        [r.arch, r.cage_ratio, _metric(r, "test/mse"),
         paper.CAGE_RATIO_MSE.get((r.arch, round(r.cage_ratio, 2))),
         _metric(r, "test/auroc"), _metric(r, "test/ap"), _metric(r, "test/f1"),
         _metric(r, "test/acc")]
        for r in runs
    ]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for arch, marker in (("multires", "o"), ("singleres", "s")):
        mine = [r for r in runs if r.arch == arch]
        axes[0].plot([r.cage_ratio for r in mine], [_metric(r, "test/mse") for r in mine],
                     marker=marker, label=f"ours {arch}")
        ref = sorted((ratio, v) for (a, ratio), v in paper.CAGE_RATIO_MSE.items() if a == arch)
        axes[0].plot(*zip(*ref, strict=True), marker=marker, linestyle="--", color="grey",
                     label=f"paper {arch}")
    axes[0].set_xlabel("C_cage fraction in training")
    axes[0].set_ylabel("test MSE (on 0/1)")
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title("test MSE (Sec. 7.1)")
    label = lambda r: f"{r.arch} {r.cage_ratio:.0%}"  # noqa: E731
    _curves_axis(axes[1], runs, label, "f1")
    axes[1].set_title("F1 over thresholds (Fig. 10)")
    _curves_axis(axes[2], runs, label, "accuracy")
    axes[2].set_title("accuracy over thresholds (Fig. 10)")
    return Report("CageMaskNN by training C_cage fraction (paper Sec. 7.1, Fig. 10)", columns,
                  rows, fig)


def mask_objects(runs: Sequence[Run]) -> Report:
    """Sec. 7.2, Table 1, Fig. 11: test AUROC / AP by dataset and training objects."""
    runs = sorted(runs, key=lambda r: (r.dataset, _objects_key(r.n_objects)))
    columns = ["dataset", "training objects", "test AUROC", "paper AUC", "test AP", "paper AP",
               "test F1 @0.5", "test acc @0.5"]
    rows = []
    for r in runs:
        ref = paper.MASK_OBJECTS_AUC_AP.get((r.dataset, r.n_objects), (None, None))
        rows.append([r.dataset, r.n_objects, _metric(r, "test/auroc"), ref[0],
                     _metric(r, "test/ap"), ref[1], _metric(r, "test/f1"), _metric(r, "test/acc")])
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.2))
    datasets = sorted({r.dataset for r in runs})
    for dataset in datasets:
        mine = [r for r in runs if r.dataset == dataset]
        ticks = list(range(len(mine)))
        for ax, key, k in ((axes[0], "test/auroc", 0), (axes[1], "test/ap", 1)):
            ax.plot(ticks, [_metric(r, key) for r in mine], marker="o", label=f"ours {dataset}")
            ref = [paper.MASK_OBJECTS_AUC_AP.get((dataset, r.n_objects), (None, None))[k]
                   for r in mine]
            ax.plot(ticks, [np.nan if v is None else v for v in ref], marker="x",
                    linestyle="--", label=f"paper {dataset}")
            ax.set_xticks(ticks, [str(r.n_objects) for r in mine])
    for ax, name in ((axes[0], "AUROC"), (axes[1], "AP")):
        ax.set_xlabel("training objects (paper's largest: 1000 PC-general, 617 PC-band)")
        ax.set_ylabel(f"test {name}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"{name} (Table 1)")
    for ax, dataset in zip(axes[2:], datasets, strict=False):
        _curves_axis(ax, [r for r in runs if r.dataset == dataset],
                     lambda r: f"{r.n_objects} objects", "f1")
        ax.set_title(f"F1 over thresholds, {dataset} (Fig. 11)")
    return Report("CageMaskNN by training objects and dataset (paper Sec. 7.2, Table 1, Fig. 11)",
                  columns, rows, fig)


def _interval_axis(ax, runs: Sequence[Run], label: Callable[[Run], str]) -> None:
    keys = _interval_keys(runs)
    width = 0.8 / max(1, len(runs))
    for i, run in enumerate(runs):
        values = [_metric(run, k) for k in keys]
        ax.bar(np.arange(len(keys)) + i * width, [np.nan if v is None else v for v in values],
               width, label=label(run))
    ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2,
                  [k.removeprefix("test/mse_q").replace("-", "–") for k in keys])
    ax.set_xlabel("true Q_cl interval (workspace units)")
    ax.set_ylabel("test MSE of Q_cl x 0.1")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)


def clearance_objects(runs: Sequence[Run]) -> Report:
    """Sec. 7.3, Fig. 12: CageClearanceNN test MSE by dataset, architecture and objects."""
    runs = sorted(runs, key=lambda r: (r.dataset, r.arch, _objects_key(r.n_objects)))
    intervals = _interval_keys(runs)
    columns = ["dataset", "arch", "training objects", "test MSE", "test MAE",
               *[k.removeprefix("test/") for k in intervals]]
    rows = [[r.dataset, r.arch, r.n_objects, _metric(r, "test/mse"), _metric(r, "test/mae"),
             *[_metric(r, k) for k in intervals]] for r in runs]
    datasets = sorted({r.dataset for r in runs})
    fig, axes = plt.subplots(1, 2 * len(datasets), figsize=(9 * len(datasets), 4.2))
    for ax, dataset in zip(axes[::2], datasets, strict=True):
        for arch in sorted({r.arch for r in runs}):
            mine = [r for r in runs if r.dataset == dataset and r.arch == arch]
            ticks = list(range(len(mine)))
            ax.plot(ticks, [_metric(r, "test/mse") for r in mine], marker="o", label=arch)
            ax.set_xticks(ticks, [str(r.n_objects) for r in mine])
        ax.set_xlabel("training objects")
        ax.set_ylabel("test MSE of Q_cl x 0.1")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"CageClearanceNN, {dataset} (Fig. 12)")
    for ax, dataset in zip(axes[1::2], datasets, strict=True):
        _interval_axis(ax, [r for r in runs if r.dataset == dataset and r.arch == "multires"],
                       lambda r: f"multires, {r.n_objects} objects")
        ax.set_title(f"MSE per Q_cl interval, {dataset} (Fig. 13 left)")
    return Report("CageClearanceNN by training objects, architecture and dataset (paper Sec. 7.3, "
                  "Fig. 12)", columns, rows, fig, paper.CLEARANCE_OBJECTS_FINDINGS)


def clearance_intervals(runs: Sequence[Run]) -> Report:
    """Sec. 7.4, Fig. 13: the final CageClearanceNN's test MSE per Q_cl interval."""
    intervals = _interval_keys(runs)
    columns = ["dataset", "arch", "training objects", "test MSE", "test MAE",
               *[k.removeprefix("test/") for k in intervals]]
    rows = [[r.dataset, r.arch, r.n_objects, _metric(r, "test/mse"), _metric(r, "test/mae"),
             *[_metric(r, k) for k in intervals]] for r in runs]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    _interval_axis(ax, list(runs), lambda r: f"{r.dataset} {r.arch}, {r.n_objects} objects")
    ax.set_title("final CageClearanceNN: MSE per Q_cl interval (Fig. 13 right)")
    return Report("CageClearanceNN error per Q_cl interval (paper Sec. 7.4, Fig. 13)", columns,
                  rows, fig, paper.CLEARANCE_INTERVALS_FINDINGS)


SWEEPS: dict[str, Callable[[Sequence[Run]], Report]] = {
    "cage_ratio": cage_ratio,
    "mask_objects": mask_objects,
    "clearance_objects": clearance_objects,
    "clearance_intervals": clearance_intervals,
}
"""The report of each sweep of ``conf/sweep`` (by its name)."""
