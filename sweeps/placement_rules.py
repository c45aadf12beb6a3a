"""``python -m sweeps.placement_rules RUN_DIR [RUN_DIR ...]``: the placement region rules compared
on heatmaps already made, without labelling them again.

Each ``RUN_DIR`` is the output folder of a ``python eval.py task=placement`` run, which keeps its
tuning and test heatmaps in ``heatmaps.npz``. Per run, every rule of
:data:`cagelearn.evaluation.region_rule.THRESHOLD_MODES` is tuned on the tuning heatmaps and
scored on the test ones, and each rule is compared with ``--reference`` by the paired
difference of IoU over the test objects (Student-t interval).

``--shipped`` scores the shipped region model's two rules (``expected_iou_shipped``,
``fitted_shipped``; :mod:`cagelearn.evaluation.shipped_region`) beside the tuned ones, for runs
of the shipped networks.

``--curve N [N ...]`` also asks how many tuning heatmaps a rule needs: each run's tuning
heatmaps are split ``--repeats`` times at random into ``N`` to tune on and the rest to score on,
and each rule's mean IoU on the rest is summarised over the splits, with the paired difference
to the reference per split.

Writes ``OUT/placement_rules.json`` and ``OUT/placement_rules.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from cagelearn.evaluation.placement import HEATMAPS_FILE, StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import (
    THRESHOLD_MODES,
    RegionRule,
    compare_rules,
    tune_rules,
)
from cagelearn.evaluation.shipped_region import ShippedRegionModel, load_region_model
from cagelearn.report.seeds import t_interval

REFERENCE = "expected_iou"


def mean_interval(values: list[float | None]) -> dict[str, float]:
    """Mean and Student-t 95 % interval of the known ``values``."""
    mean, _, low, high = t_interval([v for v in values if v is not None])
    return {"mean": mean, "low": low, "high": high}


def paired_interval(a: list[float | None], b: list[float | None]) -> dict[str, float | int]:
    """Mean and Student-t 95 % interval of ``a - b`` over the items where both are known."""
    d = [x - y for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    mean, _, low, high = t_interval(d)
    return {"mean": mean, "low": low, "high": high, "n": len(d)}


def rescore(tuning: list[StoredHeatmap], test: list[StoredHeatmap], reference: str,
            shipped: ShippedRegionModel | None = None) -> dict[str, Any]:
    """Every rule tuned on ``tuning`` (and, given ``shipped``, its rules as
    ``<mode>_shipped``) scored on ``test``: ``{rule: {threshold, mean_iou, iou,
    minus_reference}}`` (the paired difference to ``reference``)."""
    rules: dict[str, RegionRule] = dict(tune_rules(tuning, reference))
    if shipped is not None:
        rules |= shipped.named_rules()
    scored = compare_rules(rules, test)
    for row in scored.values():
        row["minus_reference"] = paired_interval(row["iou"], scored[reference]["iou"])
    return scored


def tuning_curve(tuning: list[StoredHeatmap], counts: list[int], repeats: int, seed: int,
                 reference: str) -> dict[int, dict[str, Any]]:
    """Per count ``n``: ``repeats`` random splits of ``tuning`` into ``n`` to tune on and the rest
    to score on; per rule the mean IoU over the rest per split, summarised over the splits, and
    the paired difference to ``reference``."""
    rng = np.random.default_rng(seed)
    curve: dict[int, dict[str, Any]] = {}
    for n in counts:
        if not 1 <= n < len(tuning):
            raise ValueError(f"a tuning curve at {n} heatmaps needs 1 <= n < {len(tuning)} "
                             f"(the tuning heatmaps)")
        means: dict[str, list[float]] = {}
        for _ in range(repeats):
            order = rng.permutation(len(tuning))
            scored = compare_rules(tune_rules([tuning[i] for i in order[:n]], reference),
                                   [tuning[i] for i in order[n:]])
            for mode, row in scored.items():
                means.setdefault(mode, []).append(row["mean_iou"])
        curve[n] = {mode: {"mean": float(np.mean(v)), "sd_over_splits": float(np.std(v, ddof=1)),
                           "minus_reference": paired_interval(v, means[reference])}
                    for mode, v in means.items()}
    return curve


def interval_text(d: dict[str, float | int]) -> str:
    """``+mean [+low, +high]`` of a :func:`paired_interval`."""
    return f"{d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]"


def _columns(names: list[str], reference: str) -> tuple[str, str]:
    differences = " | ".join(f"{m} − {reference}" for m in names if m != reference)
    return f"{' | '.join(names)} | {differences} |", "|---" * (2 * len(names)) + "|"


def report(runs: dict[str, dict[str, Any]], curves: dict[str, dict[int, dict[str, Any]]],
           reference: str) -> str:
    """The markdown tables of :func:`main`'s results."""
    names = list(THRESHOLD_MODES) + sorted({m for s in runs.values() for m in s}
                                          - set(THRESHOLD_MODES))
    columns, rule = _columns(names, reference)
    lines = [f"| run (test objects) | {columns}", rule]
    for name, scored in runs.items():
        n = len(scored[reference]["iou"])
        means = [f"{scored[m]['mean_iou']:.3f}" if m in scored else "–" for m in names]
        diffs = [interval_text(scored[m]["minus_reference"]) if m in scored else "–"
                 for m in names if m != reference]
        lines.append(f"| {name} ({n}) | {' | '.join(means)} | {' | '.join(diffs)} |")
    columns, rule = _columns(list(THRESHOLD_MODES), reference)
    for name, curve in curves.items():
        lines += ["", f"| {name}: tuning heatmaps | {columns}", rule]
        for n, rows in curve.items():
            means = [f"{rows[m]['mean']:.3f} ± {rows[m]['sd_over_splits']:.3f}"
                     for m in THRESHOLD_MODES]
            diffs = [interval_text(rows[m]["minus_reference"])
                     for m in THRESHOLD_MODES if m != reference]
            lines.append(f"| {n} | {' | '.join(means)} | {' | '.join(diffs)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="task=placement output folders")
    parser.add_argument("--tune-split", default="val")
    parser.add_argument("--test-split", default="test")
    parser.add_argument("--reference", default=REFERENCE, choices=THRESHOLD_MODES)
    parser.add_argument("--curve", type=int, nargs="*", default=[],
                        help="tuning-heatmap counts of the tuning curve (those below a run's own)")
    parser.add_argument("--repeats", type=int, default=8, help="random splits per count")
    parser.add_argument("--shipped", action="store_true",
                        help="also score the shipped region model (runs of the shipped networks)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/placement_rules_compared"))
    args = parser.parse_args(argv)
    runs, curves = {}, {}
    shipped = load_region_model() if args.shipped else None
    for run in args.runs:
        kept = load_heatmaps(run / HEATMAPS_FILE)
        for split in (args.tune_split, args.test_split):
            if split not in kept:
                raise ValueError(f"{run / HEATMAPS_FILE} has no {split!r} heatmaps "
                                 f"(splits: {sorted(kept)})")
        runs[str(run)] = rescore(kept[args.tune_split], kept[args.test_split], args.reference,
                                 shipped)
        counts = [n for n in args.curve if n < len(kept[args.tune_split])]  # the run's own
        if counts:
            curves[str(run)] = tuning_curve(kept[args.tune_split], counts, args.repeats,
                                            args.seed, args.reference)
    results = {"reference": args.reference, "runs": runs, "tuning_curves": curves}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "placement_rules.json").write_text(json.dumps(results, indent=2))
    text = report(runs, curves, args.reference)
    (args.out / "placement_rules.md").write_text(text)
    print(text, end="")
    return results


if __name__ == "__main__":
    main()
