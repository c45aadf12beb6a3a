"""``python -m benchmarks.hold_rates``: do the planner's top cages hold when shaken?

Per held-out set (``--sets``, as in ``benchmarks.planner``: ``shipped``, ``cpu``, ``real``,
``thin``), every object is planned with the defaults of ``eval.py task=acquisition query=...``
(robust ranking, the best ``hold_top`` proposals shaken ``hold_trials`` times each at
``cagelearn.planning.holding.HOLD_PARAMS``). Reported per set: the top-1 verified rate, the
median top-1 hold rate, the share of top 1s flagged weak, the median top-1 Q_cl and the median
seconds (planning and shaking). The control: ``--controls`` PC-band configurations per object
that are collision-free and **not** in C_cage, shaken alike; their mean hold rate and the share
holding in <= 10 % of trials. Results: ``--out``/hold_rates.json and .md, and per set
``<set>_top1.png``: every object's top 1 with the object at the perturbed poses it was measured
under (faint).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchmarks.planner import Target, targets
from cagelearn.acquisition.known import known_set
from cagelearn.caging import label_batch
from cagelearn.planning import PlanBudget, TransferSource, plan_cages
from cagelearn.planning.formations import object_centre
from cagelearn.planning.holding import (
    DEFAULT_HOLD_BUDGET,
    DEFAULT_HOLD_TOP,
    DEFAULT_HOLD_TRIALS,
    HOLD_PARAMS,
)
from cagelearn.planning.robustness import DEFAULT_SHIFT, planner_poses
from cagelearn.sampling import sample_configurations
from cagelearn.simulation import hold_rate
from cagelearn.tools import tool_disks_per_tool


def open_controls(disks: np.ndarray, a_e: float, kinds: Any, n: int, rng: np.random.Generator
                  ) -> list[list[np.ndarray]]:
    """Up to ``n`` collision-free PC-band configurations that the grid labeller puts outside
    C_cage."""
    configs = sample_configurations(disks, 20 * n, mode="band", kinds=kinds, rng=rng, a_e=a_e)
    tools = [tool_disks_per_tool(kinds, configs.kind_ids[k], configs.poses[k].astype(np.float64))
             for k in range(len(configs))]
    labels = label_batch(disks, [np.concatenate(t) for t in tools])
    return [t for t, lab in zip(tools, labels, strict=True)
            if not lab.in_cage and not lab.collision][:n]


def top1_figure(objects: list[Target], rows: list[dict[str, Any]], seed: int, out: Path,
                per_row: int = 7) -> Path:
    """A gallery of each object's top 1 (tools green), the object drawn at its nominal pose
    and, faintly, at the planner's perturbed poses (the same seeded draws), each panel zoomed
    to the object and its tools."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cagelearn.geometry import rotation_matrix
    from cagelearn.plotting.io import save_figure
    from cagelearn.plotting.scene import OBJECT_COLOUR, draw_disks, draw_scene

    poses = planner_poses(seed)
    n_rows = int(np.ceil(len(objects) / per_row))
    fig, axes = plt.subplots(n_rows, per_row, figsize=(per_row * 1.6, n_rows * 1.8))
    for ax in np.atleast_1d(axes).flat:
        ax.axis("off")
    for ax, target, row in zip(np.atleast_1d(axes).flat, objects, rows, strict=False):
        ax.axis("on")
        centre = object_centre(target.disks)
        for dx, dy, turn in poses:
            moved = target.disks.copy()
            moved[:, :2] = (moved[:, :2] - centre) @ rotation_matrix(turn).T + centre + (dx, dy)
            draw_disks(ax, moved, OBJECT_COLOUR, alpha=0.08)
        tools = np.asarray(row["tool_disks"]) if row["found"] else None
        hold = "" if row.get("hold_rate") is None else f", hold {row['hold_rate']:.1f}"
        caption = (f"{row['id']}\nrobust {row['robust_fraction']:.2f}{hold}, "
                   f"{row['provenance']}" if row["found"] else f"{row['id']}\nno cage")
        shown = target.disks if tools is None else np.vstack([target.disks, tools])
        reach = float(np.max(np.abs(shown[:, :2]) + shown[:, 2:3])) + DEFAULT_SHIFT + 1.0
        draw_scene(ax, target.disks, tools, title=caption, half=reach)
    return save_figure(fig, out, dpi=110, pad=0.3)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", nargs="+", default=["shipped", "real", "thin"])
    parser.add_argument("--max-objects", type=int, default=None)
    parser.add_argument("--hold-trials", type=int, default=DEFAULT_HOLD_TRIALS)
    parser.add_argument("--hold-top", type=int, default=DEFAULT_HOLD_TOP)
    parser.add_argument("--controls", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--finer-grids", type=float, nargs="*", default=None,
                        help="the budget's finer_grids (none given: no finer grids; default: "
                             "the planner's)")
    parser.add_argument("--gate-rounds", type=int, default=None,
                        help="the budget's gate_rounds (0: no gate closing; default: the "
                             "planner's)")
    parser.add_argument("--enclosed", type=int, default=None,
                        help="the budget's n_verify_enclosed (0: no enclosures; default: the "
                             "planner's)")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/hold_rates"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {}
    changes: dict[str, Any] = {}
    if args.finer_grids is not None:
        changes["finer_grids"] = tuple(args.finer_grids)
    if args.gate_rounds is not None:
        changes["gate_rounds"] = args.gate_rounds
    if args.enclosed is not None:
        changes["n_verify_enclosed"] = args.enclosed
    budget = PlanBudget(**changes)
    for name in args.sets:
        objects, store = targets(name, args.max_objects)
        source = TransferSource(known_set(store, "train"))
        rows = []
        for o, target in enumerate(tqdm(objects, desc=name, unit="object")):
            start = time.perf_counter()
            plan = plan_cages(target.disks, tool_kinds=store.tool_kinds, known=source,
                              a_e=target.a_e,
                              labeller_options=store.manifest.params["labeller_options"],
                              seed=args.seed, hold_trials=args.hold_trials,
                              hold_top=args.hold_top, budget=budget)
            seconds = time.perf_counter() - start
            best = plan.best
            controls = [hold_rate(target.disks, tools, HOLD_PARAMS, args.hold_trials,
                                  seed=1_000 + k).rate
                        for k, tools in enumerate(open_controls(
                            target.disks, target.a_e, store.tool_kinds, args.controls,
                            np.random.default_rng([args.seed, o, 7])))]
            rows.append({
                "id": target.id, "found": best is not None,
                "hold_rate": best.hold.rate if best is not None and best.hold else None,
                "weak": bool(best is not None and best.to_dict()["weak"]),
                "deepest_overlap": (best.hold.deepest_relative_overlap
                                    if best is not None and best.hold else None),
                "q_cl": best.certificate.q_cl if best is not None else None,
                "robust_fraction": (best.robustness.fraction_in_cage
                                    if best is not None and best.robustness else None),
                "seconds": seconds, "seconds_hold": plan.stats.seconds.get("hold", 0.0),
                "cells_per_radius": plan.resolution["cells_per_radius"],
                "complete": bool(best is not None and best.certificate.complete_cage),
                "provenance": best.provenance.kind if best is not None else None,
                "robust_collisions": (best.robustness.n_collision
                                      if best is not None and best.robustness else None),
                "gate_rounds": plan.stats.gate_rounds,
                "controls_hold": controls,
                "tool_disks": best.tool_disks.tolist() if best is not None else None,
            })
        top1_figure(objects, rows, args.seed, args.out / f"{name}_top1.png")
        found = [r for r in rows if r["found"]]
        controls = [c for r in rows for c in r["controls_hold"]]
        results[name] = {
            "objects": len(rows),
            "top1_verified": len(found) / len(rows),
            "median_top1_hold_rate": float(np.median([r["hold_rate"] for r in found])),
            "weak_top1": float(np.mean([r["weak"] for r in found])),
            "median_top1_q_cl": float(np.median([r["q_cl"] for r in found])),
            "complete_top1": float(np.mean([r["complete"] for r in found])),
            "mean_robust_fraction": float(np.mean([r["robust_fraction"] for r in found])),
            "max_overlap": float(max(r["deepest_overlap"] for r in found)),
            "median_seconds": float(np.median([r["seconds"] for r in rows])),
            "median_seconds_hold": float(np.median([r["seconds_hold"] for r in rows])),
            "controls": len(controls),
            "controls_mean_hold": float(np.mean(controls)) if controls else None,
            "controls_le_10pct": float(np.mean(np.array(controls) <= 0.1)) if controls else None,
            "rows": rows,
        }
        print(name, json.dumps({k: v for k, v in results[name].items() if k != "rows"}),
              flush=True)
    (args.out / "hold_rates.json").write_text(json.dumps(
        {"budget": dataclasses.asdict(budget),
         "hold": {"trials": args.hold_trials, "top": args.hold_top,
                  "budget": DEFAULT_HOLD_BUDGET, "step": HOLD_PARAMS.step,
                  "t_max": HOLD_PARAMS.t_max, "test": HOLD_PARAMS.escape_test},
         "sets": results}, indent=1))
    lines = ["| set | objects | top 1 verified | median top-1 hold rate | top 1 weak | median "
             "top-1 Q_cl | top 1 complete | mean robust fraction | deepest overlap | median s "
             "(of it shaking) | open controls: mean hold, share <= 10 % |", "|---" * 11 + "|"]
    for name, r in results.items():
        lines.append(
            f"| {name} | {r['objects']} | {100 * r['top1_verified']:.0f} % | "
            f"{r['median_top1_hold_rate']:.2f} | {100 * r['weak_top1']:.0f} % | "
            f"{r['median_top1_q_cl']:.3f} | {100 * r['complete_top1']:.0f} % | "
            f"{r['mean_robust_fraction']:.2f} | "
            f"{r['max_overlap']:.3f} | {r['median_seconds']:.1f} ({r['median_seconds_hold']:.1f})"
            f" | {r['controls_mean_hold']:.2f}, {100 * r['controls_le_10pct']:.0f} % of "
            f"{r['controls']} |")
    (args.out / "hold_rates.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
