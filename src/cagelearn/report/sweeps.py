"""Per-sweep tables, figures and findings: ours beside the paper's (:mod:`.paper`).

Runs that differ only by seed are one configuration (:func:`.seeds.group_by_config`): tables
and figures show its mean over seeds with the 95 % Student-t interval, and the findings
(:mod:`.findings`) compare configurations by those intervals. The CSV keeps one row per run.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cagelearn.report import paper
from cagelearn.report.findings import Finding, best_of, compare
from cagelearn.report.runs import ALL_OBJECTS, Run
from cagelearn.report.seeds import (
    SeedSummary,
    differing_keys,
    group_by_config,
    summarize,
    t_interval,
)
from cagelearn.report.sweep_plan import PAPER_SIZE_SCALE

Cell = str | int | float | None
Group = list[Run]
"""The runs of one configuration, one per seed."""

MULTIRES_GAIN_FROM = 1000
"""Fig. 12: multi-res beats single-res for clearance only from about this many objects."""

PAPER_BEST_RATIO = min((mse, ratio) for (arch, ratio), mse in paper.CAGE_RATIO_MSE.items()
                       if arch == "multires")[1]
"""Sec. 7.1: the training C_cage fraction of the lowest multires test MSE (10 %)."""


def format_cell(value: Cell) -> str:
    """A table cell: floats to 4 significant digits, None empty."""
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@dataclass(frozen=True)
class Column:
    """A table column: ``metric`` of ``metrics.json`` (summarized over each configuration's
    seeds), or ``value`` of a run that is the same for all its seeds (a config key, the
    paper's number)."""

    name: str
    metric: str | None = None
    value: Callable[[Run], Cell] | None = None

    def raw(self, run: Run) -> Cell:
        """The cell of one run (CSV)."""
        return _metric(run, self.metric) if self.metric else self.value(run)

    def text(self, group: Group) -> str:
        """The cell of one configuration: ``mean ± half-width`` or its value (Markdown)."""
        if self.metric is None:
            return format_cell(self.value(group[0]))
        summary = _summary(group, self.metric)
        return "" if summary is None else summary.text(with_n=False)


@dataclass(frozen=True)
class Report:
    """A sweep's tables, figure, findings and notes on the paper.

    Attributes:
        title: the page title.
        columns, rows: the CSV, one row per run (``seed`` first).
        table_columns, table_rows: the Markdown table, one row per configuration (``n``: its
            seeds; metrics as ``mean ± half-width`` of the 95 % t interval).
        figure: means over seeds with their intervals beside the paper's numbers.
        findings: the comparisons the sweep tests, with their verdicts.
        notes: a paragraph under the table (the paper's findings where it gives no numbers).
    """

    title: str
    columns: list[str]
    rows: list[list[Cell]]
    table_columns: list[str]
    table_rows: list[list[str]]
    figure: Figure
    findings: list[Finding]
    notes: str = ""


def _metric(run: Run, key: str) -> float | None:
    value = run.metrics.get(key)
    return None if value is None or not math.isfinite(value) else float(value)


def _summary(group: Group, metric: str) -> SeedSummary | None:
    """``metric`` over the seeds of ``group``; None where a run lacks it (or it is not finite)."""
    if any(_metric(r, metric) is None for r in group):
        return None
    return summarize(group, metric)


def _summaries(groups: dict[str, Group], metric: str) -> dict[str, SeedSummary]:
    """``metric`` of each labelled configuration that has it."""
    out = {label: _summary(g, metric) for label, g in groups.items()}
    return {label: s for label, s in out.items() if s is not None}


def _ordered(groups: dict[str, Group], labels: Sequence[str]) -> dict[str, Group]:
    """The ``groups`` of ``labels`` that are present, in that order."""
    return {label: groups[label] for label in labels if label in groups}


def _groups(runs: Sequence[Run], key: Callable[[Run], Any]) -> list[Group]:
    """The runs by configuration, sorted by ``key`` of their first run, each by seed
    (``ValueError`` where two configurations have the same ``key``: the tables and findings
    would mix them)."""
    groups = sorted((sorted(g, key=lambda r: r.seed) for g in group_by_config(runs)),
                    key=lambda g: key(g[0]))
    for one, other in itertools.pairwise(groups):
        if key(one[0]) == key(other[0]):
            raise ValueError(f"configurations {one[0].job_dir} and {other[0].job_dir} differ in "
                             f"{', '.join(differing_keys([one[0], other[0]]))}, not in what the "
                             "report shows: report them from separate sweep directories")
    return groups


def _report(title: str, groups: Sequence[Group], columns: Sequence[Column], figure: Figure,
            findings: list[Finding], notes: str = "") -> Report:
    """The report with both tables of ``columns`` (``n`` before the first metric)."""
    first = next(i for i, c in enumerate(columns) if c.metric)
    names = [c.name for c in columns]
    return Report(
        title=title,
        columns=["seed", *names],
        rows=[[run.seed, *(c.raw(run) for c in columns)] for g in groups for run in g],
        table_columns=[*names[:first], "n", *names[first:]],
        table_rows=[[*(c.text(g) for c in columns[:first]), str(len(g)),
                     *(c.text(g) for c in columns[first:])] for g in groups],
        figure=figure, findings=findings, notes=notes)


def _objects_key(n: int | str) -> float:
    """Sort key (and log-axis position) of a training-object count, ``"all"`` last."""
    return math.inf if n == ALL_OBJECTS else float(n)


def _objects(n: int | str) -> str:
    """``"1 object"``, ``"10 objects"``, ``"all objects"``."""
    return "1 object" if n == 1 else f"{n} objects"


def _objects_of(run: Run) -> str:
    """:func:`_objects` of the run's ``n_objects``, with the count of ``"all"`` where recorded
    (``"all (3,049) objects"``, :func:`training_objects`)."""
    n = training_objects(run)
    if run.n_objects == ALL_OBJECTS and n is not None:
        return f"all ({n:,}) objects"
    return _objects(run.n_objects)


def _interval_keys(runs: Sequence[Run]) -> list[str]:
    """The ``test/mse_q..`` metric names present, in interval order."""
    keys = {k for r in runs for k in r.metrics if k.startswith("test/mse_q")}
    return sorted(keys, key=lambda k: float(k.removeprefix("test/mse_q").split("-")[0]))


def _interval_name(key: str) -> str:
    """``"0–1"`` of ``"test/mse_q0-1"``."""
    return key.removeprefix("test/mse_q").replace("-", "–")


def _over_seeds(groups: Sequence[Group]) -> str:
    """What a figure's points are: ``"mean ± 95 % t interval over n seeds"``."""
    ns = sorted({len(g) for g in groups})
    if ns == [1]:
        return "one seed, no interval"
    n = str(ns[0]) if len(ns) == 1 else f"{ns[0]}–{ns[-1]}"
    return f"mean ± 95 % t interval over {n} seeds"


def _errorbar(ax: Axes, x: Sequence[float], values: Sequence[SeedSummary | None],
              **kwargs: Any) -> None:
    """Means at ``x`` with their 95 % t intervals as error bars (none for one seed)."""
    mean = np.array([np.nan if s is None else s.mean for s in values])
    low = np.array([np.nan if s is None else s.low for s in values])
    high = np.array([np.nan if s is None else s.high for s in values])
    ax.errorbar(x, mean, yerr=[mean - low, high - mean], capsize=3, **kwargs)


def _curve_band(ax: Axes, group: Group, which: str, label: str) -> None:
    """The seed-mean curve ``which`` of ``group`` over thresholds, its t interval shaded."""
    runs = [r for r in group if r.curves is not None]
    if not runs:
        return
    thresholds = runs[0].curves["thresholds"]
    if any(r.curves["thresholds"] != thresholds for r in runs):
        raise ValueError(f"{runs[0].job_dir} and its other seeds differ in curve thresholds")
    values = np.array([r.curves[which] for r in runs])
    mean, _, low, high = np.array([t_interval(values[:, j]) for j in range(values.shape[1])]).T
    (line,) = ax.plot(thresholds, mean, label=f"{label} (n={len(runs)})")
    if len(runs) > 1:
        ax.fill_between(thresholds, low, high, color=line.get_color(), alpha=0.2)


def _curves_axis(ax: Axes, groups: Sequence[Group], label: Callable[[Run], str],
                 which: str) -> None:
    for group in groups:
        _curve_band(ax, group, which, label(group[0]))
    ax.set_xlabel("threshold")
    ax.set_ylabel(which)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # runs without curves draw none
        ax.legend(fontsize=7)


def _percent(ratio: float) -> str:
    return f"{ratio:.0%}"


CAGE_RATIO_CLAIM = "multi-res beats single-res (Sec. 7.1)"
BEST_RATIO_CLAIM = f"{_percent(PAPER_BEST_RATIO)} C_cage in training is best (Sec. 7.1)"


def _cage_ratio_findings(groups: Sequence[Group]) -> list[Finding]:
    """multires vs singleres at each ratio (MSE, AUROC); the best ratio of each arch (MSE)."""
    by = {(g[0].arch, g[0].cage_ratio): g for g in groups}
    findings = []
    for ratio in sorted({ratio for _, ratio in by}):
        pair = _ordered({arch: g for (arch, r), g in by.items() if r == ratio},
                        ("multires", "singleres"))
        for metric, expected in (("test/mse", "a < b"), ("test/auroc", "a > b")):
            values = _summaries(pair, metric)
            if len(values) == 2:
                findings.append(compare("cage_ratio", CAGE_RATIO_CLAIM,
                                        f"cage ratio {_percent(ratio)}", metric,
                                        *values.items(), expected))
    for arch in sorted({arch for arch, _ in by}):
        ratios = {_percent(ratio): g for (a, ratio), g in sorted(by.items()) if a == arch}
        best = best_of("cage_ratio", BEST_RATIO_CLAIM, arch, "test/mse",
                       _summaries(ratios, "test/mse"), _percent(PAPER_BEST_RATIO), "a < b")
        if best is not None:
            findings.append(best)
    return findings


def cage_ratio(runs: Sequence[Run]) -> Report:
    """Sec. 7.1, Fig. 10: test MSE / AUROC / AP by training C_cage fraction and architecture."""
    groups = _groups(runs, lambda r: (r.arch, r.cage_ratio))
    columns = [Column("arch", value=lambda r: r.arch),
               Column("cage ratio", value=lambda r: r.cage_ratio),
               Column("test MSE", "test/mse"),
               Column("paper MSE",
                      value=lambda r: paper.CAGE_RATIO_MSE.get((r.arch, round(r.cage_ratio, 2)))),
               Column("test AUROC", "test/auroc"), Column("test AP", "test/ap"),
               Column("test F1 @0.5", "test/f1"), Column("test acc @0.5", "test/acc")]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for arch, marker, shift in (("multires", "o", -0.002), ("singleres", "s", 0.002)):
        mine = [g for g in groups if g[0].arch == arch]
        _errorbar(axes[0], [g[0].cage_ratio + shift for g in mine],
                  [_summary(g, "test/mse") for g in mine], marker=marker, label=f"ours {arch}")
        ref = sorted((ratio, v) for (a, ratio), v in paper.CAGE_RATIO_MSE.items() if a == arch)
        axes[0].plot(*zip(*ref, strict=True), marker=marker, linestyle="--", color="grey",
                     label=f"paper {arch}")
    axes[0].set_xlabel("C_cage fraction in training")
    axes[0].set_ylabel("test MSE (on 0/1)")
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title("test MSE (Sec. 7.1)")
    label = lambda r: f"{r.arch} {_percent(r.cage_ratio)}"  # noqa: E731
    _curves_axis(axes[1], groups, label, "f1")
    axes[1].set_title("F1 over thresholds (Fig. 10)")
    _curves_axis(axes[2], groups, label, "accuracy")
    axes[2].set_title("accuracy over thresholds (Fig. 10)")
    fig.suptitle(f"CageMaskNN by training C_cage fraction: {_over_seeds(groups)}")
    return _report("CageMaskNN by training C_cage fraction (paper Sec. 7.1, Fig. 10)", groups,
                   columns, fig, _cage_ratio_findings(groups))


MORE_OBJECTS_CLAIM = "more training objects help (Table 1)"
GENERAL_OVER_BAND_CLAIM = "PC-general slightly outperforms PC-band (Table 1)"


def _mask_objects_findings(groups: Sequence[Group]) -> list[Finding]:
    """Fewest vs most objects per dataset; PC-general vs PC-band per object count (AUROC, AP)."""
    findings = []
    datasets = sorted({g[0].dataset for g in groups})
    for metric in ("test/auroc", "test/ap"):
        for dataset in datasets:
            mine = [g for g in groups if g[0].dataset == dataset]
            ends = {_objects(g[0].n_objects): g for g in (mine[0], mine[-1])}
            values = _summaries(ends, metric)
            if len(values) == 2:
                findings.append(compare("mask_objects", MORE_OBJECTS_CLAIM, dataset, metric,
                                        *values.items(), "a < b"))
        counts = sorted({g[0].n_objects for g in groups}, key=_objects_key)
        for n in counts:
            pair = {g[0].dataset: g for g in groups if g[0].n_objects == n}
            values = _summaries(_ordered(pair, ("pc_general", "pc_band")), metric)
            if len(values) == 2:
                findings.append(compare("mask_objects", GENERAL_OVER_BAND_CLAIM,
                                        _objects(n), metric, *values.items(), "a > b"))
    return findings


def mask_objects(runs: Sequence[Run]) -> Report:
    """Sec. 7.2, Table 1, Fig. 11: test AUROC / AP by dataset and training objects."""
    groups = _groups(runs, lambda r: (r.dataset, _objects_key(r.n_objects)))

    with_1000 = {g[0].dataset for g in groups if g[0].n_objects == 1000}

    def ref(r: Run, k: int) -> float | None:
        """The paper's value for the run's row; its largest set (1000 PC-general objects) stands
        beside our "all" only where the sweep has no 1000 row of its own."""
        n = r.n_objects
        if n == ALL_OBJECTS and r.dataset not in with_1000:
            n = paper.MASK_OBJECTS_LARGEST.get(r.dataset, n)
        return paper.MASK_OBJECTS_AUC_AP.get((r.dataset, n), (None, None))[k]

    columns = [Column("dataset", value=lambda r: r.dataset),
               Column("training objects", value=lambda r: r.n_objects),
               Column("test AUROC", "test/auroc"), Column("paper AUC", value=lambda r: ref(r, 0)),
               Column("test AP", "test/ap"), Column("paper AP", value=lambda r: ref(r, 1)),
               Column("test F1 @0.5", "test/f1"), Column("test acc @0.5", "test/acc")]
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.2))
    datasets = sorted({g[0].dataset for g in groups})
    for dataset in datasets:
        mine = [g for g in groups if g[0].dataset == dataset]
        ticks = list(range(len(mine)))
        for ax, key, k in ((axes[0], "test/auroc", 0), (axes[1], "test/ap", 1)):
            _errorbar(ax, ticks, [_summary(g, key) for g in mine], marker="o",
                      label=f"ours {dataset}")
            refs = [ref(g[0], k) for g in mine]
            ax.plot(ticks, [np.nan if v is None else v for v in refs], marker="x",
                    linestyle="--", label=f"paper {dataset}")
            ax.set_xticks(ticks, [str(g[0].n_objects) for g in mine])
    for ax, name in ((axes[0], "AUROC"), (axes[1], "AP")):
        ax.set_xlabel("training objects (paper's largest: 1000 PC-general, 617 PC-band)")
        ax.set_ylabel(f"test {name}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"{name} (Table 1)")
    for ax, dataset in zip(axes[2:], datasets, strict=False):
        _curves_axis(ax, [g for g in groups if g[0].dataset == dataset],
                     lambda r: _objects(r.n_objects), "f1")
        ax.set_title(f"F1 over thresholds, {dataset} (Fig. 11)")
    fig.suptitle(f"CageMaskNN by training objects: {_over_seeds(groups)}")
    return _report("CageMaskNN by training objects and dataset (paper Sec. 7.2, Table 1, Fig. 11)",
                   groups, columns, fig, _mask_objects_findings(groups))


def _interval_axis(ax: Axes, groups: Sequence[Group], label: Callable[[Run], str]) -> None:
    """Bars of the mean MSE per Q_cl interval, one colour per configuration, with intervals."""
    keys = _interval_keys([r for g in groups for r in g])
    width = 0.8 / max(1, len(groups))
    for i, group in enumerate(groups):
        x = np.arange(len(keys)) + i * width
        values = [_summary(group, k) for k in keys]
        ax.bar(x, [np.nan if s is None else s.mean for s in values], width,
               label=f"{label(group[0])} (n={len(group)})")
        _errorbar(ax, x, values, fmt="none", ecolor="black")
    ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2, [_interval_name(k) for k in keys])
    ax.set_xlabel("true Q_cl interval (workspace units)")
    ax.set_ylabel("test MSE of Q_cl x 0.1")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)


def _clearance_columns(runs: Sequence[Run]) -> list[Column]:
    intervals = _interval_keys(runs)
    return [Column("dataset", value=lambda r: r.dataset), Column("arch", value=lambda r: r.arch),
            Column("training objects", value=lambda r: r.n_objects),
            Column("test MSE", "test/mse"), Column("test MAE", "test/mae"),
            *[Column(k.removeprefix("test/"), k) for k in intervals]]


def training_objects(run: Run) -> int | None:
    """The training objects a run drew: ``data/train_objects`` where its ``metrics.json`` records
    it, else its ``n_objects`` (None for ``"all"`` of a run made before the count was recorded)."""
    recorded = run.metrics.get("data/train_objects")
    if recorded is not None:
        return int(recorded)
    return None if run.n_objects == ALL_OBJECTS else int(run.n_objects)


PAPER_SIZE_SCALES = ("paper", PAPER_SIZE_SCALE)
"""Scales on the paper-size datasets, whose PC-general ``"all"`` holds 3,049 training objects."""


def _multires_gain_expected(run: Run) -> bool:
    """Whether the run trains on ≥ :data:`MULTIRES_GAIN_FROM` objects (:func:`training_objects`;
    a run without the record that trained on ``"all"`` does only on PC-general at a paper-size
    scale: PC-band has 617 there, the ``cpu`` presets of the other scales 240)."""
    n = training_objects(run)
    if n is None:
        return run.config.get("scale_name") in PAPER_SIZE_SCALES and run.dataset == "pc_general"
    return n >= MULTIRES_GAIN_FROM


GAIN_CLAIM = f"multi-res beats single-res from ~{MULTIRES_GAIN_FROM:,} objects (Fig. 12)"
NO_GAIN_CLAIM = (f"single-res at least as good below ~{MULTIRES_GAIN_FROM:,} objects (Fig. 12)")
NO_GAIN_NOTE = ("holds only where single-res is clearly better: overlapping intervals do not "
                "show equality")
FEWER_ERRORS_CLAIM = "MSE falls as training objects are added (Fig. 12)"


def _clearance_objects_findings(groups: Sequence[Group]) -> list[Finding]:
    """multires vs singleres per dataset and object count; fewest vs most objects per dataset
    and arch (test MSE)."""
    findings = []
    cells = sorted({(g[0].dataset, g[0].n_objects) for g in groups},
                   key=lambda c: (c[0], _objects_key(c[1])))
    for dataset, n in cells:
        pair = {g[0].arch: g for g in groups if (g[0].dataset, g[0].n_objects) == (dataset, n)}
        values = _summaries(_ordered(pair, ("multires", "singleres")), "test/mse")
        if len(values) == 2:
            gain = _multires_gain_expected(pair["multires"][0])
            findings.append(compare(
                "clearance_objects", GAIN_CLAIM if gain else NO_GAIN_CLAIM,
                f"{dataset}, {_objects_of(pair['multires'][0])}", "test/mse", *values.items(),
                "a < b" if gain else "a > b", "" if gain else NO_GAIN_NOTE))
    for dataset, arch in sorted({(g[0].dataset, g[0].arch) for g in groups}):
        mine = [g for g in groups if (g[0].dataset, g[0].arch) == (dataset, arch)]
        values = _summaries({_objects(g[0].n_objects): g for g in (mine[0], mine[-1])},
                            "test/mse")
        if len(values) == 2:
            findings.append(compare("clearance_objects", FEWER_ERRORS_CLAIM,
                                    f"{dataset}, {arch}", "test/mse", *values.items(), "a > b"))
    fewest = min((g[0].n_objects for g in groups), key=_objects_key, default=None)
    few = [g for g in groups if g[0].n_objects == fewest and g[0].n_objects != ALL_OBJECTS
           and g[0].arch == "multires"]
    return findings + _lowest_interval_worst(few, "clearance_objects", FEW_OBJECTS_CLAIM)


def clearance_objects(runs: Sequence[Run]) -> Report:
    """Sec. 7.3, Fig. 12: CageClearanceNN test MSE by dataset, architecture and objects."""
    groups = _groups(runs, lambda r: (r.dataset, r.arch, _objects_key(r.n_objects)))
    datasets = sorted({g[0].dataset for g in groups})
    fig, axes = plt.subplots(1, 2 * len(datasets), figsize=(9 * len(datasets), 4.2))
    for ax, dataset in zip(axes[::2], datasets, strict=True):
        for arch in sorted({g[0].arch for g in groups}):
            mine = [g for g in groups if (g[0].dataset, g[0].arch) == (dataset, arch)]
            ticks = list(range(len(mine)))
            _errorbar(ax, ticks, [_summary(g, "test/mse") for g in mine], marker="o",
                      label=arch)
            ax.set_xticks(ticks, [str(g[0].n_objects) for g in mine])
        ax.set_xlabel("training objects")
        ax.set_ylabel("test MSE of Q_cl x 0.1")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"CageClearanceNN, {dataset} (Fig. 12)")
    for ax, dataset in zip(axes[1::2], datasets, strict=True):
        _interval_axis(ax, [g for g in groups
                            if g[0].dataset == dataset and g[0].arch == "multires"],
                       lambda r: f"multires, {_objects(r.n_objects)}")
        ax.set_title(f"MSE per Q_cl interval, {dataset} (Fig. 13 left)")
    fig.suptitle(f"CageClearanceNN by training objects: {_over_seeds(groups)}")
    return _report("CageClearanceNN by training objects, architecture and dataset (paper Sec. "
                   "7.3, Fig. 12)", groups, _clearance_columns(runs), fig,
                   _clearance_objects_findings(groups), paper.CLEARANCE_OBJECTS_FINDINGS)


LOW_QCL_CLAIM = "low Q_cl has the largest error (Fig. 13 right)"
FEW_OBJECTS_CLAIM = "few training objects do not generalise at low Q_cl (Fig. 13 left)"


def _lowest_interval_worst(groups: Sequence[Group], sweep: str, claim: str) -> list[Finding]:
    """Per configuration: the MSE in the lowest Q_cl interval above that in every other."""
    findings = []
    for group in groups:
        keys = _interval_keys(group)
        values = {f"Q_cl {_interval_name(k)}": s for k in keys
                  if (s := _summary(group, k)) is not None}
        if keys:
            run = group[0]
            best = best_of(sweep, claim, f"{run.dataset}, {run.arch}, {_objects(run.n_objects)}",
                           "test/mse per Q_cl interval", values,
                           f"Q_cl {_interval_name(keys[0])}", "a > b")
            if best is not None:
                findings.append(best)
    return findings


def clearance_intervals(runs: Sequence[Run]) -> Report:
    """Sec. 7.4, Fig. 13: the final CageClearanceNN's test MSE per Q_cl interval."""
    groups = _groups(runs, lambda r: (r.dataset, r.arch, _objects_key(r.n_objects)))
    fig, ax = plt.subplots(figsize=(7, 4.2))
    _interval_axis(ax, groups, lambda r: f"{r.dataset} {r.arch}, {_objects(r.n_objects)}")
    ax.set_title(f"final CageClearanceNN: MSE per Q_cl interval (Fig. 13 right)\n"
                 f"{_over_seeds(groups)}")
    return _report("CageClearanceNN error per Q_cl interval (paper Sec. 7.4, Fig. 13)", groups,
                   _clearance_columns(runs), fig,
                   _lowest_interval_worst(groups, "clearance_intervals", LOW_QCL_CLAIM),
                   paper.CLEARANCE_INTERVALS_FINDINGS)


THREAD_METRICS = ("test/mse", "test/auroc", "test/ap")


@dataclass(frozen=True)
class ThreadSpread:
    """How far a metric moves with the torch thread count, beside how far it moves with the
    seed: ``by_threads`` its values over seeds per thread count, ``differences`` the
    per-seed ``|value(t) - value(t')|`` over every two thread counts (seeds run at both)."""

    metric: str
    by_threads: dict[int, SeedSummary]
    differences: list[float]

    @property
    def seed_sd(self) -> float:
        """The largest sd over seeds of one thread count."""
        return max(s.sd for s in self.by_threads.values())

    def text(self) -> str:
        diffs = np.array(self.differences)
        return (f"{self.metric}: |thread-count difference| per seed mean {diffs.mean():.3g}, "
                f"max {diffs.max():.3g} (n={diffs.size}); sd over seeds {self.seed_sd:.3g}"
                if diffs.size else f"{self.metric}: no seed ran at two thread counts")


def thread_spread(runs: Sequence[Run], metric: str) -> ThreadSpread:
    """:class:`ThreadSpread` of ``metric`` over runs that differ only by ``num_threads`` and
    ``seed`` (one configuration per thread count)."""
    groups = _groups(runs, lambda r: int(r.config["num_threads"]))
    by_threads = {int(g[0].config["num_threads"]): s for g in groups
                  if (s := _summary(g, metric)) is not None}
    values = {int(g[0].config["num_threads"]): {r.seed: _metric(r, metric) for r in g}
              for g in groups}
    differences = [abs(values[a][seed] - values[b][seed])
                   for a, b in itertools.combinations(sorted(values), 2)
                   for seed in sorted(values[a].keys() & values[b].keys())
                   if values[a][seed] is not None and values[b][seed] is not None]
    return ThreadSpread(metric, by_threads, differences)


def threads(runs: Sequence[Run]) -> Report:
    """The thread count's effect on CageMaskNN's test metrics beside the seed's."""
    groups = _groups(runs, lambda r: int(r.config["num_threads"]))
    columns = [Column("torch threads", value=lambda r: int(r.config["num_threads"])),
               Column("test MSE", "test/mse"), Column("test AUROC", "test/auroc"),
               Column("test AP", "test/ap")]
    spreads = [thread_spread(runs, m) for m in THREAD_METRICS]
    fig, axes = plt.subplots(1, len(THREAD_METRICS), figsize=(5 * len(THREAD_METRICS), 4))
    for ax, metric in zip(axes, THREAD_METRICS, strict=True):
        for group in groups:  # seeds are categories: markers, joined only to guide the eye
            ax.plot([r.seed for r in group], [_metric(r, metric) for r in group], marker="o",
                    linestyle=":", label=f"{group[0].config['num_threads']} thread(s)")
        ax.set_xticks(sorted({r.seed for r in runs}))
        ax.set_xlabel("seed")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("CageMaskNN (multires, 10 % C_cage, PC-band): the same seeds at other thread "
                 "counts")
    return _report("What the thread count does to a run's numbers, beside the seed", groups,
                   columns, fig, [], "Thread-count spread against seed spread: "
                   + "; ".join(s.text() for s in spreads) + ".")


SWEEPS: dict[str, Callable[[Sequence[Run]], Report]] = {
    "cage_ratio": cage_ratio,
    "mask_objects": mask_objects,
    "clearance_objects": clearance_objects,
    "clearance_intervals": clearance_intervals,
    "threads": threads,
}
"""The report of each sweep of ``conf/sweep`` (by its name)."""
