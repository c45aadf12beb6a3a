"""``python -m benchmarks.labelling``: labeller throughput, side by side in one run.

* grid labeller, one process: configurations/s on PC-band and PC-general mixes;
* the labelling job (``data_gen.runner.generate``) with 1 and 2 workers: speed-up;
* rrt labeller (Alg. 1) at the default cap and at ``--paper-cap`` on a few configurations:
  seconds/configuration and the ratio to the grid labeller.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from cagelearn.caging import label_batch
from cagelearn.disks import approximate_by_disks
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import library_shape
from cagelearn.tools import default_tool_kinds
from data_gen.params import GenerationParams
from data_gen.runner import generate


def sampled_tools(n_objects: int, configs: int, mode: str) -> list[tuple[np.ndarray, list]]:
    """(object disks, tool-disk arrays) for ``configs`` configurations of each of ``n_objects``."""
    kinds = default_tool_kinds()
    out = []
    for i in range(n_objects):
        approx = approximate_by_disks(library_shape(0, i).polygon)
        cfg = sample_configurations(approx.disks, configs, mode=mode, kinds=kinds,
                                    rng=np.random.default_rng([0, i]), a_e=approx.a_e)
        out.append((approx.disks, [cfg.tool_disks(k, kinds) for k in range(len(cfg))]))
    return out


def seconds_per_config(scenes: list[tuple[np.ndarray, list]], method: str, **options) -> float:
    n = sum(len(t) for _, t in scenes)
    t0 = time.perf_counter()
    for obj, tools in scenes:
        label_batch(obj, tools, method=method, **options)
    return (time.perf_counter() - t0) / n


def job_seconds(workers: int, root: Path) -> float:
    params = GenerationParams(name="bench", mode="band", n_objects=16, configs_per_object=400,
                              seed=0, out_dir=root / f"w{workers}", workers=workers)
    t0 = time.perf_counter()
    generate(params, progress=lambda sizes, total, done: sizes)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10)
    parser.add_argument("--configs", type=int, default=200)
    parser.add_argument("--rrt-configs", type=int, default=3, help="per object, 3 objects")
    parser.add_argument("--paper-cap", type=int, default=4_000_000)
    parser.add_argument("--skip-paper", action="store_true", help="skip the 4M-iteration runs")
    args = parser.parse_args()
    rows = []
    label_batch(*sampled_tools(1, 2, "band")[0], method="grid")  # compile / load the cache
    grid_s = {}
    for mode in ("band", "general"):
        scenes = sampled_tools(args.objects, args.configs, mode)
        grid_s[mode] = seconds_per_config(scenes, "grid")
        rows.append((f"grid, PC-{mode} mix, 1 process", f"{1 / grid_s[mode]:,.0f} configs/s"))

    with tempfile.TemporaryDirectory() as tmp:
        t1 = job_seconds(1, Path(tmp))
        t2 = job_seconds(2, Path(tmp))
    rows.append(("labelling job, 16 objects x 400 PC-band", f"1 worker {t1:.1f} s, "
                 f"2 workers {t2:.1f} s, speed-up {t1 / t2:.2f}x"))

    rrt_scenes = [(o, t[: args.rrt_configs]) for o, t in sampled_tools(3, args.rrt_configs,
                                                                        "band")]
    grid_rrt_scenes = seconds_per_config(rrt_scenes, "grid")
    rrt_default = seconds_per_config(rrt_scenes, "rrt")
    rows.append(("rrt, default cap, same PC-band configs",
                 f"{rrt_default:.2f} s/config ({rrt_default / grid_rrt_scenes:,.0f}x grid)"))
    if not args.skip_paper:
        rrt_paper = seconds_per_config(rrt_scenes, "rrt", max_iterations=args.paper_cap)
        rows.append((f"rrt, cap {args.paper_cap:,} (paper-like)",
                     f"{rrt_paper:.1f} s/config ({rrt_paper / grid_rrt_scenes:,.0f}x grid)"))
    rows.append(("grid on those same configs", f"{1000 * grid_rrt_scenes:.2f} ms/config"))
    print("| measure | value |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
