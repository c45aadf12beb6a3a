"""``python -m sweeps.region_model_compare CANDIDATE.json HEATMAPS.npz [...] --out OUT``: a
candidate placement region model against the shipped one, on the same held-out heatmaps.

``CANDIDATE.json`` is a region model written by ``python -m sweeps.region_model ... --out``;
each ``HEATMAPS.npz`` a heatmaps file of ``python -m sweeps.placement_heatmaps`` (or an eval
run's ``heatmaps.npz``; all its splits are scored). Per heatmap, both models' expected-IoU regions
(the default rule of ``task=placement``) are scored by their IoU with the true region; per file
and over all files, the mean IoU of each (95 % t interval over the heatmaps) and the paired
difference candidate − shipped. Writes ``OUT/region_model_compare.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from cagelearn.evaluation.placement import StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import ExpectedIoURule, RegionModel, region_iou
from cagelearn.evaluation.shipped_region import REGION_MODEL_FILE, load_region_model
from sweeps.placement_rules import mean_interval, paired_interval


def ious(model: RegionModel, heats: list[StoredHeatmap]) -> list[float | None]:
    """IoU of the model's expected-IoU region with the true region, per heatmap."""
    rule = ExpectedIoURule(model)
    return [region_iou(rule.region(h), h.in_cage) for h in heats]


def compare(candidate: RegionModel, shipped: RegionModel, heats: list[StoredHeatmap]
            ) -> dict[str, Any]:
    """Both models' IoUs on ``heats``, their means and the paired difference."""
    ours, theirs = ious(candidate, heats), ious(shipped, heats)
    return {"n": len(heats), "candidate": mean_interval(ours), "shipped": mean_interval(theirs),
            "candidate_minus_shipped": paired_interval(ours, theirs),
            "objects": [h.object_id for h in heats], "iou_candidate": ours,
            "iou_shipped": theirs}


def report(rows: dict[str, dict[str, Any]]) -> str:
    """The markdown table of :func:`main`'s results."""
    def cell(d: dict[str, float]) -> str:
        return f"{d['mean']:.3f} [{d['low']:.3f}, {d['high']:.3f}]"
    lines = ["| heatmaps | n | shipped | candidate | candidate − shipped, paired |",
             "|---|---|---|---|---|"]
    for name, row in rows.items():
        d = row["candidate_minus_shipped"]
        lines.append(f"| {name} | {row['n']} | {cell(row['shipped'])} | "
                     f"{cell(row['candidate'])} | {d['mean']:+.3f} [{d['low']:+.3f}, "
                     f"{d['high']:+.3f}] |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("candidate", type=Path, help="a region model JSON")
    parser.add_argument("heatmaps", type=Path, nargs="+", help="held-out heatmaps files")
    parser.add_argument("--shipped", type=Path, default=REGION_MODEL_FILE)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    candidate = load_region_model(args.candidate).model
    shipped = load_region_model(args.shipped).model
    rows: dict[str, dict[str, Any]] = {}
    pooled: list[StoredHeatmap] = []
    for path in args.heatmaps:
        heats = [h for split in load_heatmaps(path).values() for h in split]
        rows[str(path)] = compare(candidate, shipped, heats)
        pooled += heats
    if len(args.heatmaps) > 1:
        rows["all"] = compare(candidate, shipped, pooled)
    args.out.mkdir(parents=True, exist_ok=True)
    results = {"candidate": str(args.candidate), "shipped": str(args.shipped), "rows": rows}
    (args.out / "region_model_compare.json").write_text(json.dumps(results, indent=2) + "\n")
    text = report(rows)
    (args.out / "region_model_compare.md").write_text(text)
    print(text, end="")
    return results


if __name__ == "__main__":
    main()
