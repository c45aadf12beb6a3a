"""``python -m benchmarks.screen_recall``: how well a coarse grid labeller screens for cages.

For each object of a dataset split, ``--samples`` PC-band configurations are labelled at the
dataset's resolution (the truth) and at each ``--cells`` coarse resolution. A coarse label
passes the planner's screen when its Q_cl is below its collision offset
(:func:`cagelearn.planning.labelling.passes_screen`). Printed per resolution: the recall of the
configurations in C_cage, the pass rate, whether the best cage (lowest Q_cl) is among the
``--top`` best-screened, and the labelling time relative to the full resolution.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cagelearn.caging.grid import GridObject
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.planning.labelling import passes_screen
from cagelearn.sampling import sample_configurations


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=SHIPPED_DATASETS["pc_band"])
    parser.add_argument("--split", default="val")
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--cells", nargs="+", type=float, default=[8.0, 10.0, 12.0, 16.0])
    parser.add_argument("--top", type=int, default=24)
    parser.add_argument("--n-max", type=int, default=None)
    args = parser.parse_args(argv)
    store = DatasetStore.open(args.data)
    options = store.manifest.params["labeller_options"]
    objects = [r for r in store.objects if r.split == args.split][: args.n_max]
    totals = {c: {"cages": 0, "found": 0, "passed": 0, "n": 0, "best": 0, "seconds": 0.0}
              for c in [*args.cells, "full"]}
    for k, rec in enumerate(objects):
        configs = sample_configurations(rec.disks, args.samples, mode="band",
                                        kinds=store.tool_kinds, rng=np.random.default_rng(k),
                                        a_e=rec.a_e)
        tools = [configs.tool_disks(i, store.tool_kinds) for i in range(len(configs))]
        full = GridObject(rec.disks, cells_per_radius=options["cells_per_radius"])
        start = time.perf_counter()
        truth = [full.label(t) for t in tools]
        totals["full"]["seconds"] += time.perf_counter() - start
        cage = np.array([lab.in_cage for lab in truth])
        q = np.array([lab.q_cl for lab in truth])
        for cells in args.cells:
            coarse = GridObject(rec.disks, cells_per_radius=cells)
            start = time.perf_counter()
            labels = [coarse.label(t) for t in tools]
            t = totals[cells]
            t["seconds"] += time.perf_counter() - start
            passed = np.array([passes_screen(lab) for lab in labels])
            key = np.array([(lab.q_cl, -(lab.eps_col - lab.q_cl)) for lab in labels])
            order = np.flatnonzero(passed)[np.lexsort((key[passed, 1], key[passed, 0]))]
            top = order[: args.top]
            t["cages"] += int(cage.sum())
            t["found"] += int((passed & cage).sum())
            t["passed"] += int(passed.sum())
            t["n"] += len(labels)
            best_true = q[cage].min() if cage.any() else None
            t["best"] += int(best_true is None or (cage[top].any()
                                                   and q[top][cage[top]].min() == best_true))
    full_seconds = totals["full"]["seconds"]
    print(f"{len(objects)} objects of {args.data} ({args.split}), {args.samples} samples each; "
          f"full resolution {options['cells_per_radius']} cells per radius: "
          f"{full_seconds:.1f} s")
    print("| cells per radius | recall of C_cage | passed (%) | best cage in top "
          f"{args.top} | time vs full |")
    print("|---|---|---|---|---|")
    for cells in args.cells:
        t = totals[cells]
        print(f"| {cells:g} | {t['found']}/{t['cages']} | {100 * t['passed'] / t['n']:.2f} | "
              f"{t['best']}/{len(objects)} | {t['seconds'] / full_seconds:.2f} |")


if __name__ == "__main__":
    main()
