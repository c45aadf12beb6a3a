"""``python -m benchmarks.hold_strength``: at which shaking strength does the hold rate tell cages
apart?

A hold rate (the fraction of shaking trials in which the object has not escaped by ``t_max``)
separates cages only at some strengths: too gentle and every configuration holds, too hard and
partial cages never do. On tuning objects (the named shapes, never a held-out set), PC-band
configurations of three classes are drawn and grid-labelled: **open** (collision-free, not in
C_cage), **partial** (in C_cage, Q_cl > 0) and **complete** (Q_cl = 0); each is shaken
``--trials`` times at every ``--steps`` value with ``t_max`` = the largest of ``--t-max``.
A trial's physics does not depend on when it is stopped, so the hold rate at every smaller
``t_max`` is read off the same trials (escape time >= t_max). Reported per (step, t_max, test):
the mean hold rate of each class, the fraction of complete cages that held every trial, and of
open configurations the fraction held in <= 10 % of trials. Results: ``--out``/hold_strength.json
and .md.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.evaluation.scenes import named_objects
from cagelearn.sampling import sample_configurations
from cagelearn.simulation import ShakeParams, shake_trial
from cagelearn.tools import default_tool_kinds, tool_disks_per_tool

OBJECTS = ("disk", "clench", "cone", "balloon_animal", "hook", "washer", "pin", "hourglass")
CLASSES = ("open", "partial", "complete")
TESTS = ("literal", "separated")


def draw_classes(obj: Any, per_class: int, rng: np.random.Generator, max_samples: int = 20_000
                 ) -> dict[str, list[list[np.ndarray]]]:
    """Up to ``per_class`` PC-band configurations of ``obj`` in each of :data:`CLASSES`."""
    kinds = default_tool_kinds()
    out: dict[str, list[list[np.ndarray]]] = {c: [] for c in CLASSES}
    drawn = 0
    while drawn < max_samples and any(len(v) < per_class for v in out.values()):
        configs = sample_configurations(obj.disks, 1000, mode="band", kinds=kinds, rng=rng,
                                        a_e=obj.a_e)
        drawn += 1000
        tools = [tool_disks_per_tool(kinds, configs.kind_ids[k],
                                     configs.poses[k].astype(np.float64))
                 for k in range(len(configs))]
        for t, lab in zip(tools, label_batch(obj.disks, [np.concatenate(p) for p in tools]),
                          strict=True):
            cls = ("complete" if lab.complete_cage else "partial" if lab.in_cage
                   else None if lab.collision else "open")
            if cls is not None and len(out[cls]) < per_class:
                out[cls].append(t)
    return out


def _escape_times(obj: np.ndarray, tools: list[np.ndarray], step: float, t_max: float,
                  trials: int, seed: list[int]) -> list[dict[str, float]]:
    params = ShakeParams(step=step, t_max=t_max)
    return [shake_trial(obj, tools, params, np.random.default_rng([*seed, t]), TESTS).escape_s
            for t in range(trials)]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=float, nargs="+", default=[1.0, 2.0, 3.0])
    parser.add_argument("--t-max", type=float, nargs="+", default=[2.0, 3.0, 5.0, 10.0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--per-class", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/hold_strength"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = []
    for o, obj in enumerate(named_objects(OBJECTS, args.seed)):
        for cls, configs in draw_classes(obj, args.per_class,
                                         np.random.default_rng([args.seed, o])).items():
            jobs += [(obj.name, cls, c, obj.disks, tools) for c, tools in enumerate(configs)]
    horizon = max(args.t_max)
    counts = {cls: sum(j[1] == cls for j in jobs) for cls in CLASSES}
    print(f"{len(jobs)} configurations: {counts}")
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        futures = {(name, cls, c, step): pool.submit(_escape_times, disks, tools, step, horizon,
                                                     args.trials, [args.seed, i, int(10 * step)])
                   for step in args.steps
                   for i, (name, cls, c, disks, tools) in enumerate(jobs)}
        for (name, cls, c, step), future in tqdm(futures.items(), unit="config"):
            rows.append({"object": name, "class": cls, "config": c, "step": step,
                         "escape_s": future.result()})
    table = []
    for step in args.steps:
        for t_max in args.t_max:
            for test in TESTS:
                entry: dict[str, Any] = {"step": step, "t_max": t_max, "test": test}
                for cls in CLASSES:
                    held = [np.mean([e[test] >= t_max for e in r["escape_s"]])
                            for r in rows if r["step"] == step and r["class"] == cls]
                    entry[f"{cls}_mean_hold"] = float(np.mean(held)) if held else None
                    entry[f"{cls}_n"] = len(held)
                    if cls == "complete" and held:
                        entry["complete_all_held"] = float(np.mean(np.array(held) == 1.0))
                    if cls == "open" and held:
                        entry["open_held_le_10pct"] = float(np.mean(np.array(held) <= 0.1))
                    if cls == "partial" and held:
                        entry["partial_hold_iqr"] = [float(np.percentile(held, 25)),
                                                     float(np.percentile(held, 75))]
                table.append(entry)
    result = {"trials": args.trials, "configs": counts, "wall_s": time.perf_counter() - start,
              "table": table, "rows": rows}
    (args.out / "hold_strength.json").write_text(json.dumps(result, indent=1))
    lines = ["| step | t_max (s) | test | open: mean hold, share <= 10 % | partial: mean hold, "
             "IQR | complete: mean hold, share holding every trial |", "|---|---|---|---|---|---|"]
    for e in table:
        lines.append(f"| {e['step']:g} | {e['t_max']:g} | {e['test']} | "
                     f"{e['open_mean_hold']:.2f}, {e.get('open_held_le_10pct', 0):.2f} | "
                     f"{e['partial_mean_hold']:.2f}, [{e['partial_hold_iqr'][0]:.2f}, "
                     f"{e['partial_hold_iqr'][1]:.2f}] | {e['complete_mean_hold']:.2f}, "
                     f"{e.get('complete_all_held', 0):.2f} |")
    (args.out / "hold_strength.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
