"""``python -m benchmarks.labeller_speed``: the fast grid labeller against the old one, one run.

* **Dataset jobs.** The same ``python -m data_gen`` job (``--objects`` x ``--configs``, PC-general
  and PC-band, 1 and 2 workers, seed 0, startup included) on a checkout of ``--baseline`` (a git
  worktree, imported through ``PYTHONPATH``) and on this tree, ``--repeats`` times each, alternated;
  medians and ratios. Each pair's manifests must match (the same shard and object sha256s).
* **Planner verification.** ``plan_cages`` on ``--planner-objects`` library objects with the
  reference flood (``GridObject.label(..., reference=True)`` patched in) and with the fast one:
  the time spent in full-resolution labelling (the verification), the whole plan's time, and
  whether the verdicts are the same.

Every job runs in a fresh process; one warm-up job per tree loads (or compiles) numba first.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _worktree(rev: str, where: Path) -> Path:
    """A detached git worktree of ``rev`` under ``where``."""
    path = where / "baseline"
    subprocess.run(["git", "worktree", "add", "--detach", str(path), rev], cwd=ROOT, check=True,
                   capture_output=True)
    return path


def _job(tree: Path, out: Path, dataset: str, objects: int, configs: int, workers: int) -> float:
    """Wall seconds of one ``python -m data_gen`` job run in ``tree`` (its own code)."""
    env = dict(os.environ, PYTHONPATH=f"{tree / 'src'}{os.pathsep}{tree}")
    cmd = [sys.executable, "-m", "data_gen", f"dataset={dataset}", f"n_objects={objects}",
           f"configs_per_object={configs}", f"workers={workers}", "seed=0", f"out_dir={out}",
           f"hydra.run.dir={out}-hydra"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def _digest(out: Path) -> tuple[str, list[str]]:
    """The object table's and the shards' sha256 from a finished dataset's manifest."""
    manifest = json.loads((out / "manifest.json").read_text())
    return manifest["objects_sha256"], [s["sha256"] for s in manifest["shards"]]


def dataset_jobs(args: argparse.Namespace, tmp: Path) -> list[dict]:
    """Median job times of baseline and this tree per (dataset, workers), and byte equality."""
    trees = {"baseline": _worktree(args.baseline, tmp), "new": ROOT}
    for name, tree in trees.items():  # load or compile the numba caches
        _job(tree, tmp / f"warm-{name}", "pc_band", 1, 50, 1)
    rows = []
    for dataset in args.datasets:
        for workers in args.workers:
            times: dict[str, list[float]] = {name: [] for name in trees}
            digests = {}
            for r in range(args.repeats):
                for name, tree in trees.items():
                    out = tmp / f"{dataset}-w{workers}-{name}-{r}"
                    times[name].append(_job(tree, out, dataset, args.objects, args.configs,
                                            workers))
                    digests[name] = _digest(out)
            old, new = (statistics.median(times[n]) for n in trees)
            rows.append({"dataset": dataset, "workers": workers, "baseline_s": times["baseline"],
                         "new_s": times["new"], "baseline_median_s": old, "new_median_s": new,
                         "ratio": old / new,
                         "same_bytes": digests["baseline"] == digests["new"]})
            print(json.dumps(rows[-1]), flush=True)
    subprocess.run(["git", "worktree", "remove", "--force", str(trees["baseline"])], cwd=ROOT,
                   check=False, capture_output=True)
    return rows


def planner_verification(n_objects: int) -> dict:
    """``plan_cages`` on library objects with the reference and the fast flood (this tree)."""
    from functools import partialmethod

    import numpy as np

    from cagelearn.caging.grid import DEFAULT_CELLS_PER_RADIUS, GridObject
    from cagelearn.disks import approximate_by_disks
    from cagelearn.planning import labelling, plan_cages
    from cagelearn.shapes import library_shape

    spent = {"verify": 0.0}
    labels_of = labelling.ThreadedLabeller.labels

    def timed(self: labelling.ThreadedLabeller, tool_disks: list) -> list:
        t0 = time.perf_counter()
        out = labels_of(self, tool_disks)
        if self.cells_per_radius == DEFAULT_CELLS_PER_RADIUS:
            spent["verify"] += time.perf_counter() - t0
        return out

    labelling.ThreadedLabeller.labels = timed
    fast_label = GridObject.label
    objects = [approximate_by_disks(library_shape(0, i).polygon) for i in range(n_objects)]
    plan_cages(objects[0].disks, a_e=objects[0].a_e, n_proposals=2)  # warm-up
    result = {}
    for name, label in (("reference", partialmethod(fast_label, reference=True)),
                        ("new", fast_label)):
        GridObject.label = label
        spent["verify"] = 0.0
        t0 = time.perf_counter()
        plans = [plan_cages(o.disks, a_e=o.a_e) for o in objects]
        result[name] = {"plan_s": time.perf_counter() - t0, "verify_s": spent["verify"],
                        "top_q_cl": [p.proposals[0].certificate.q_cl if p.proposals else None
                                     for p in plans]}
    GridObject.label = fast_label
    labelling.ThreadedLabeller.labels = labels_of
    result["verify_ratio"] = result["reference"]["verify_s"] / result["new"]["verify_s"]
    result["plan_ratio"] = result["reference"]["plan_s"] / result["new"]["plan_s"]
    result["same_top_q_cl"] = bool(np.array_equal(
        np.array(result["reference"]["top_q_cl"], dtype=float),
        np.array(result["new"]["top_q_cl"], dtype=float), equal_nan=True))
    print(json.dumps(result), flush=True)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="5875672", help="git revision of the old labeller")
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--configs", type=int, default=5000)
    parser.add_argument("--datasets", nargs="+", default=["pc_general", "pc_band"])
    parser.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--planner-objects", type=int, default=3)
    parser.add_argument("--skip-jobs", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("outputs/bench/labeller_speed.json"))
    args = parser.parse_args()
    report: dict = {}
    if not args.skip_jobs:
        with tempfile.TemporaryDirectory() as tmp:
            report["jobs"] = dataset_jobs(args, Path(tmp))
    if args.planner_objects:
        report["planner"] = planner_verification(args.planner_objects)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    print("| dataset | workers | baseline s (median) | new s (median) | ratio | same bytes |")
    print("|---|---|---|---|---|---|")
    for row in report.get("jobs", []):
        print(f"| {row['dataset']} | {row['workers']} | {row['baseline_median_s']:.1f} | "
              f"{row['new_median_s']:.1f} | {row['ratio']:.2f}x | {row['same_bytes']} |")


if __name__ == "__main__":
    main()
