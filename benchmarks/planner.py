"""``python -m benchmarks.planner``: the cage planner on held-out objects, and what learning adds.

Object sets (``--sets``):

* ``shipped``: the test split of ``data/pc_band`` (8 objects);
* ``cpu``: the test split of the ``cpu`` preset (``outputs/datasets/pc_band-cpu``, 30 objects);
* ``real``: ``data/real_shapes`` (drawings and glyphs from outside the procedural families,
  read from their PNGs like ``eval.py task=acquisition query=PNG`` does);
* ``thin``: ``data/thin_parts`` (long thin parts and small objects, held out; polygons in
  workspace units, read with ``keep_units=True``);
* ``shipped_val``, ``cpu_val``, ``thin_tune``: the validation splits and
  ``data/thin_parts_tune``, the only objects the planner's defaults were tuned on.

Modes (``--modes``), each with the known objects of the set's dataset as transfer seeds (the
shipped data's for ``real`` and the thin parts):

* ``labeller``: the planner with its defaults (coarse-labeller screen, ranked by robustness);
* ``networks``: the planner with the networks as the screen (``--mask``, ``--clearance``);
* ``quality``: the labeller planner ranking by quality at the nominal pose
  (``rank_by="quality"``, the order before robust ranking became the default);
* ``no_refine``: the labeller planner without refinement rounds;
* ``no_transfer``: the labeller planner without transferred cages;
* ``retrieval``: the paper's Hamming retrieval, its top-1 transferred cage judged by the labeller.

The ``labeller`` mode runs at each ``--samples`` budget (PC-band samples per object; the other
budget fields at their defaults), ``networks`` at each ``--network-samples``, the ablations at
``--ablation-samples`` (as ``quality``), so
that modes can be compared at matched wall time: the figure plots the found rate and the mean
top-1 Q_cl against the median wall time per object (``--replot DIR`` redraws it from a run's
``planner.json``).

``--budget FIELD=VALUE ...`` overrides :class:`~cagelearn.planning.PlanBudget` fields in every
planner mode (for ablations; give such a run its own ``--out``).

Per object: whether the top 1 is in C_cage, its Q_cl, its robustness (the fraction of the
perturbed poses in C_cage; a pose in collision is a failure; an object without a cage counts 0
in ``mean_robust_fraction_all``), the wall time to the top 1
with its robustness figure, the whole plan's time, the time to the first verified cage and the
candidates screened per second. Medians per set, mode and budget go to a Markdown table and JSON
(``--out``); the real shapes' top proposals to a figure. Finished (set, mode, budget) runs are
kept in ``rows_done.json``: a rerun with the same ``--out`` skips them. The first call's numba
compile (or cache load) time is measured apart, on a warm-up object.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter, ScalarFormatter

from cagelearn.acquisition.known import known_set
from cagelearn.acquisition.retrieval import closest
from cagelearn.acquisition.scoring import acquired_cages
from cagelearn.acquisition.transfer import judge
from cagelearn.acquisition.views import query_views
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.geometry import Disks
from cagelearn.pipeline import CagePipeline
from cagelearn.planning import PlanBudget, TransferSource, plan_cages
from cagelearn.planning.inputs import read_query
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import draw_scene

REAL_SHAPES = Path("data/real_shapes")
THIN_PARTS = {"thin": Path("data/thin_parts"), "thin_tune": Path("data/thin_parts_tune"),
              "thin_fresh": Path("data/thin_parts_fresh")}
CPU_PRESET = Path("outputs/datasets/pc_band-cpu")
MODES = ("labeller", "networks", "quality", "no_refine", "no_transfer", "retrieval")


@dataclass(frozen=True)
class Target:
    """One object to plan for."""

    id: str
    disks: Disks
    a_e: float


def targets(name: str, n_max: int | None) -> tuple[list[Target], DatasetStore]:
    """The objects of set ``name`` and the dataset whose known objects seed them."""
    if name == "real":
        manifest = json.loads((REAL_SHAPES / "manifest.json").read_text())
        found = []
        for entry in manifest["objects"]:
            query = read_query(REAL_SHAPES / entry["file"])
            found.append(Target(entry["id"], query.disks, query.a_e))
        return found[:n_max], DatasetStore.open(SHIPPED_DATASETS["pc_band"])
    if name in THIN_PARTS:
        root = THIN_PARTS[name]
        entries = json.loads((root / "manifest.json").read_text())["objects"]
        queries = [(e["id"], read_query(root / e["file"], keep_units=True)) for e in entries]
        found = [Target(i, q.disks, q.a_e) for i, q in queries]
        return found[:n_max], DatasetStore.open(SHIPPED_DATASETS["pc_band"])
    base, _, split = name.partition("_")
    root = SHIPPED_DATASETS["pc_band"] if base == "shipped" else CPU_PRESET
    store = DatasetStore.open(root)
    found = [Target(r.id, r.disks, r.a_e) for r in store.objects if r.split == (split or "test")]
    return found[:n_max], store


def run_planner(target: Target, store: DatasetStore, source: TransferSource | None,
                budget: PlanBudget, pipeline: CagePipeline | None, seed: int,
                rank_by: str = "robust") -> dict[str, Any]:
    """One plan, as a row of measurements."""
    start = time.perf_counter()
    result = plan_cages(target.disks, tool_kinds=store.tool_kinds, known=source, a_e=target.a_e,
                        labeller_options=store.manifest.params["labeller_options"],
                        budget=budget, seed=seed, pipeline=pipeline, rank_by=rank_by,
                        screen="networks" if pipeline is not None else "coarse")
    wall = time.perf_counter() - start
    best, stats = result.best, result.stats
    return {
        "id": target.id,
        "found": best is not None,
        "q_cl": best.certificate.q_cl if best else None,
        "eps_col": best.certificate.eps_col if best else None,
        "complete": bool(best and best.certificate.complete_cage),
        "robust_fraction": best.robustness.fraction_in_cage if best else None,
        "robust_collisions": best.robustness.n_collision if best else None,
        "seconds_top1": stats.seconds_to_top1 if best else wall,
        "seconds_total": wall,
        "seconds_first_cage": stats.seconds_to_first_cage,
        "candidates_per_s": stats.n_screened / max(stats.seconds.get("screen", 0.0)
                                                   + stats.seconds.get("refine", 0.0), 1e-9),
        "n_candidates": stats.n_candidates,
        "n_verified": stats.n_verified,
        "provenance": best.provenance.kind if best else None,
        "tools": best.tool_disks.tolist() if best else None,
    }


def run_retrieval(target: Target, store: DatasetStore, source: TransferSource) -> dict[str, Any]:
    """The Hamming retrieval's top-1 transferred cage, judged by the labeller."""
    start = time.perf_counter()
    views = query_views(target.disks, n_rotations=source.n_rotations)
    found = closest(source.metric.distances(views), views.angles, 1)
    cages, _ = acquired_cages(source.known, found, 1, 1)
    outcome = judge(target.disks, source.known.tool_kinds, cages,
                    **store.manifest.params["labeller_options"])
    wall = time.perf_counter() - start
    caged = bool(outcome.in_cage[0])
    return {"id": target.id, "found": caged, "q_cl": float(outcome.q_cl[0]) if caged else None,
            "eps_col": float(outcome.eps_col[0]) if caged else None, "complete": None,
            "robust_fraction": None, "seconds_top1": wall, "seconds_total": wall,
            "seconds_first_cage": wall if caged else None, "candidates_per_s": None,
            "n_candidates": 1, "n_verified": 1, "provenance": "transferred", "tools": None}


def summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Medians (and the found rate) over the objects of one set and mode."""

    def median(key: str) -> float | None:
        values = [r[key] for r in rows if r[key] is not None]
        return float(np.median(values)) if values else None

    robust = [r["robust_fraction"] for r in rows if r["robust_fraction"] is not None]
    kinds = [r["provenance"] for r in rows if r["found"]]
    return {
        "n_objects": len(rows),
        "top1_from": {k: kinds.count(k) for k in sorted(set(kinds))},
        "found_percent": 100.0 * np.mean([r["found"] for r in rows]),
        "median_q_cl": median("q_cl"),
        "mean_q_cl": float(np.mean([r["q_cl"] for r in rows if r["q_cl"] is not None]))
        if any(r["q_cl"] is not None for r in rows) else None,
        "robust_top1_percent": 100.0 * float(np.mean([f >= 0.8 for f in robust])) if robust
        else None,
        "mean_robust_fraction": float(np.mean(robust)) if robust else None,
        "mean_robust_fraction_all": float(np.mean([r["robust_fraction"] or 0.0 for r in rows]))
        if robust else None,
        "median_seconds_top1": median("seconds_top1"),
        "median_seconds_total": median("seconds_total"),
        "median_seconds_first_cage": median("seconds_first_cage"),
        "median_candidates_per_s": median("candidates_per_s"),
    }


def markdown(results: dict[str, dict[str, dict[str, Any]]]) -> str:
    """One row per set, mode and budget."""
    header = ("| set | mode | objects | top 1 in C_cage (%) | median / mean top-1 Q_cl | "
              "top 1 ≥ 80 % robust (%) | mean top-1 robust fraction (no cage: 0) | "
              "median s to top 1 | median s total | median s to first cage | "
              "median candidates/s | top 1 from |")
    lines = [header, "|" + "---|" * 12]

    def cell(value: Any, fmt: str) -> str:
        return "—" if value is None else format(value, fmt)

    for set_name, by_mode in results.items():
        for mode, s in by_mode.items():
            origin = ", ".join(f"{k} {v}" for k, v in s["top1_from"].items())
            lines.append(
                f"| {set_name} | {mode} | {s['n_objects']} | {s['found_percent']:.1f} | "
                f"{cell(s['median_q_cl'], '.3f')} / {cell(s['mean_q_cl'], '.3f')} | "
                f"{cell(s['robust_top1_percent'], '.1f')} | "
                f"{cell(s.get('mean_robust_fraction_all'), '.3f')} | "
                f"{cell(s['median_seconds_top1'], '.2f')} | "
                f"{cell(s['median_seconds_total'], '.2f')} | "
                f"{cell(s['median_seconds_first_cage'], '.2f')} | "
                f"{cell(s['median_candidates_per_s'], '.0f')} | {origin} |")
    return "\n".join(lines) + "\n"


def tradeoff_figure(results: dict[str, dict[str, dict[str, Any]]], path: Path) -> Path:
    """Per set: found rate and mean top-1 Q_cl against the median wall time per object (the
    median Q_cl is 0 for most modes: most top-1 cages are complete)."""
    fig, axes = plt.subplots(2, len(results), figsize=(4.2 * len(results), 6.0), squeeze=False)
    for col, (set_name, by_mode) in enumerate(results.items()):
        for mode in MODES:
            points = sorted((s["median_seconds_top1"], s["found_percent"], s["mean_q_cl"])
                            for key, s in by_mode.items() if key.split("@")[0] == mode)
            if not points:
                continue
            t, found, q = (np.array([p[i] if p[i] is not None else np.nan for p in points])
                           for i in range(3))
            style = "o" if mode == "retrieval" else "o-"
            axes[0, col].plot(t, found, style, label=mode)
            axes[1, col].plot(t, q, style, label=mode)
        axes[0, col].set_title(f"{set_name}: top 1 in C_cage")
        axes[0, col].set_ylabel("% of objects")
        axes[1, col].set_title(f"{set_name}: mean top-1 Q_cl (where found)")
        axes[1, col].set_ylabel("Q_cl (units)")
        for ax in axes[:, col]:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel("median s per object to the top 1 (robustness included)", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0, col].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def gallery(rows: Sequence[dict[str, Any]], objects: Sequence[Target], path: Path) -> Path:
    """Each object with its top-1 proposal (tools green), titled with its certificate."""
    n_cols = 8
    n_rows = int(np.ceil(len(rows) / n_cols))
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(1.6 * n_cols, 1.75 * n_rows),
                             squeeze=False)
    for ax, row, target in zip(axes.flat, rows, objects, strict=False):
        tools = np.array(row["tools"]) if row["tools"] else None
        title = (f"{row['id']}\nQ_cl {row['q_cl']:.2f}, {row['robust_fraction']:.0%} robust"
                 if row["found"] else f"{row['id']}\nno cage")
        draw_scene(ax, target.disks, tools, title=title, half=26.0)
    for ax in axes.flat[len(rows):]:
        ax.axis("off")
    fig.tight_layout()
    return save_figure(fig, path)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", nargs="+", default=["shipped", "real"],
                        choices=["shipped", "cpu", "real", "thin", "shipped_val", "cpu_val",
                                 "thin_tune"])
    parser.add_argument("--modes", nargs="+", default=["labeller", "retrieval"], choices=MODES)
    parser.add_argument("--samples", nargs="+", type=int, default=[2000],
                        help="PC-band samples per object (one run per value)")
    parser.add_argument("--network-samples", nargs="+", type=int, default=[2000, 4000],
                        help="the budgets of the networks mode")
    parser.add_argument("--ablation-samples", type=int, default=PlanBudget().n_samples,
                        help="the one budget of the no_refine and no_transfer modes")
    parser.add_argument("--refine-rounds", type=int, default=PlanBudget().refine_rounds)
    parser.add_argument("--budget", nargs="*", default=[], metavar="FIELD=VALUE",
                        help="PlanBudget fields for every planner mode (integers or numbers)")
    parser.add_argument("--mask", default="pretrained")
    parser.add_argument("--clearance", default="pretrained")
    parser.add_argument("--n-max", type=int, default=None, help="objects per set at most")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2, help="labeller and torch threads")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/planner"))
    parser.add_argument("--replot", type=Path, default=None,
                        help="only redraw the trade-off figure from DIR/planner.json")
    args = parser.parse_args(argv)
    if args.replot is not None:
        saved = json.loads((args.replot / "planner.json").read_text())["summary"]
        print(tradeoff_figure(saved, args.replot / "planner_tradeoff.png"))
        return
    overrides = {k: json.loads(v) for k, v in (item.split("=", 1) for item in args.budget)}
    import torch

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)

    start = time.perf_counter()
    plan_cages(np.array([[0.0, 0.0, 6.0], [5.0, 0.0, 4.0]]), budget=PlanBudget(n_samples=50),
               seed=0, robustness_poses=1, n_threads=args.threads)
    print(f"first call (numba compile or cache load): {time.perf_counter() - start:.2f} s")

    pipeline = None
    if "networks" in args.modes:
        pipeline = CagePipeline.from_checkpoints(args.mask, args.clearance)
    results: dict[str, dict[str, dict[str, Any]]] = {}
    rows_out: dict[str, dict[str, list[dict[str, Any]]]] = {}
    done_file = args.out / "rows_done.json"  # a rerun skips the (set, mode) runs it holds
    done = json.loads(done_file.read_text()) if done_file.is_file() else {}
    for set_name in args.sets:
        objects, store = targets(set_name, args.n_max)
        source = TransferSource(known_set(store, "train"))
        results[set_name], rows_out[set_name] = {}, {}
        for mode in args.modes:
            budgets = ([None] if mode == "retrieval" else [args.ablation_samples]
                       if mode.startswith("no_") or mode == "quality" else args.network_samples
                       if mode == "networks" else args.samples)
            for n_samples in budgets:
                key = mode if n_samples is None else f"{mode}@{n_samples}"
                rows = done.get(f"{set_name}/{key}")
                if rows is not None:
                    results[set_name][key] = summary(rows)
                    rows_out[set_name][key] = rows
                    continue
                rows = []
                for target in objects:
                    if mode == "retrieval":
                        rows.append(run_retrieval(target, store, source))
                    else:
                        budget = PlanBudget(**{**overrides, "n_samples": n_samples,
                                               "refine_rounds": 0 if mode == "no_refine"
                                               else args.refine_rounds})
                        rows.append(run_planner(
                            target, store, None if mode == "no_transfer" else source, budget,
                            pipeline if mode == "networks" else None, args.seed,
                            rank_by="quality" if mode == "quality" else "robust"))
                    r = rows[-1]
                    q = "—" if r["q_cl"] is None else f"{r['q_cl']:.3f}"
                    print(f"{set_name:8s} {key:18s} {r['id']:28s} found={r['found']!s:5s} "
                          f"q_cl={q} top1={r['seconds_top1']:.2f}s "
                          f"total={r['seconds_total']:.2f}s", flush=True)
                results[set_name][key] = summary(rows)
                rows_out[set_name][key] = rows
                done[f"{set_name}/{key}"] = rows
                tmp = done_file.with_suffix(".tmp")
                tmp.write_text(json.dumps(done))
                tmp.replace(done_file)
                if set_name == "real" and key == "labeller@2000":
                    gallery(rows, objects, args.out / "planner_real_shapes.png")
    table = markdown(results)
    print(table)
    (args.out / "planner.md").write_text(table)
    (args.out / "planner.json").write_text(json.dumps({"summary": results, "rows": rows_out},
                                                      indent=1) + "\n")
    tradeoff_figure(results, args.out / "planner_tradeoff.png")


if __name__ == "__main__":
    main()
