"""``python -m sweeps.placement_verify RUN_DIR [RUN_DIR ...] --out OUT``: verified placement
regions at several label budgets, on heatmaps already made.

Each ``RUN_DIR`` is the output folder of a ``python eval.py task=placement`` run of the shipped
networks (its ``heatmaps.npz`` keeps the labeller's truth on every collision-free placement).
Per test heatmap, the shipped region model's expected-IoU region is verified by
:func:`cagelearn.evaluation.verified_region.verify_region` at each ``--budgets`` value, the
stored labels standing in for the labeller (the same labels it would return: the grid labeller
is deterministic), and its IoU with the true region is set beside the unverified region's. The
time of real labels is measured by ``task.verify_budget`` in ``task=placement``.

Writes ``OUT/placement_verify.json`` and ``OUT/placement_verify.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from cagelearn.evaluation.placement import HEATMAPS_FILE, StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import expected_iou_region, model_probability, region_iou
from cagelearn.evaluation.shipped_region import load_region_model
from cagelearn.evaluation.verified_region import VerifiedRegion, verify_region
from cagelearn.report.seeds import t_interval
from sweeps.placement_rules import paired_interval

DEFAULT_BUDGETS = (0, 64, 128, 256, 512)


def verify_stored(heat: StoredHeatmap, probability: np.ndarray, predicted: np.ndarray,
                  budget: int) -> VerifiedRegion:
    """:func:`verify_region` of a kept heatmap, its stored labels as the labeller."""
    return verify_region(probability, predicted, heat.idx, heat.valid.shape[0],
                         lambda pos: (heat.in_cage[pos], heat.q_cl[pos]), budget)


def score_run(test: list[StoredHeatmap], budgets: list[int]) -> dict[str, Any]:
    """Per budget: IoU of each heatmap's verified region (budget 0: the unverified predicted
    region), labels spent, closed regions, and the paired gain over the unverified region."""
    model = load_region_model().model
    probabilities = [model_probability(model, heat) for heat in test]
    predictions = [expected_iou_region(probability) for probability in probabilities]
    per_budget: dict[str, Any] = {}
    base: list[float | None] = []
    for budget in budgets:
        ious, labels, closed = [], [], []
        for heat, probability, predicted in zip(test, probabilities, predictions, strict=True):
            if budget == 0:
                ious.append(region_iou(predicted, heat.in_cage))
                continue
            verified = verify_stored(heat, probability, predicted, budget)
            ious.append(region_iou(verified.certified, heat.in_cage))
            labels.append(verified.n_labels)
            closed.append(verified.closed)
        if budget == 0:
            base = ious
        known = [v for v in ious if v is not None]
        if len(known) < 2:
            raise ValueError(f"budget {budget}: {len(known)} of {len(test)} heatmaps have a "
                             f"region to score; an interval needs at least 2")
        mean, _, low, high = t_interval(known)
        per_budget[str(budget)] = {
            "mean_iou": mean, "low": low, "high": high, "iou": ious,
            "median_labels": float(np.median(labels)) if labels else 0.0,
            "closed": int(sum(closed)), "n": len(test),
            "minus_unverified": paired_interval(ious, base) if budget else None,
        }
    return per_budget


def report(runs: dict[str, dict[str, Any]]) -> str:
    """The markdown table of every run and budget."""
    lines = ["| run | budget | mean IoU [95 %] | verified − unverified, paired | median labels "
             "| closed |", "|---|---|---|---|---|---|"]
    for run, per_budget in runs.items():
        for budget, row in per_budget.items():
            gain = row["minus_unverified"]
            gain_text = (f"{gain['mean']:+.3f} [{gain['low']:+.3f}, {gain['high']:+.3f}]"
                         if gain else "")
            lines.append(f"| {run} | {budget} | {row['mean_iou']:.3f} [{row['low']:.3f}, "
                         f"{row['high']:.3f}] | {gain_text} | {row['median_labels']:.0f} | "
                         f"{row['closed']} / {row['n']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="task=placement output folders")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--budgets", type=int, nargs="+", default=list(DEFAULT_BUDGETS))
    parser.add_argument("--split", default="test", help="the kept heatmaps' split scored")
    args = parser.parse_args(argv)
    runs = {}
    for run in args.runs:
        kept = load_heatmaps(run / HEATMAPS_FILE)
        if args.split not in kept:
            raise ValueError(f"{run / HEATMAPS_FILE} keeps no {args.split!r} heatmaps "
                             f"(it has {sorted(kept)})")
        runs[str(run)] = score_run(kept[args.split], sorted(set([0, *args.budgets])))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "placement_verify.json").write_text(json.dumps(runs, indent=2) + "\n")
    table = report(runs)
    (args.out / "placement_verify.md").write_text(table)
    print(table, end="")
    return runs


if __name__ == "__main__":
    main()
