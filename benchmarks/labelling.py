"""``python -m benchmarks.labelling``: labeller throughput, side by side in one run.

* grid labeller, one process: configurations/s on PC-band and PC-general mixes;
* the labelling job (``data_gen.runner.generate``) with 1 and 2 workers: speed-up;
* rrt labeller (Alg. 1) against the grid labeller on the same configurations: a PC-band mix at
  the default cap, and C_cage configurations (the expensive ones: failing escape queries run to
  the cap) at the default cap and at ``--cap`` (default 100,000), with the time at the paper's
  4,000,000 iterations extrapolated linearly from the latter (labelled as such).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.agreement import sampled_tools as pick_tools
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


JOB_OBJECTS, JOB_CONFIGS = 40, 1000


def job_seconds(workers: int, root: Path) -> float:
    """Wall time of a whole PC-band labelling job (plan, pool, merge) with ``workers``."""
    params = GenerationParams(name="bench", mode="band", n_objects=JOB_OBJECTS,
                              configs_per_object=JOB_CONFIGS, seed=0,
                              out_dir=root / f"w{workers}", workers=workers)
    t0 = time.perf_counter()
    generate(params, progress=lambda sizes, total, done: sizes)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10)
    parser.add_argument("--configs", type=int, default=200)
    parser.add_argument("--rrt-configs", type=int, default=3, help="per object, 3 objects")
    parser.add_argument("--cap", type=int, default=100_000, help="rrt iteration cap measured")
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
    rows.append((f"labelling job, {JOB_OBJECTS} objects x {JOB_CONFIGS} PC-band",
                 f"1 worker {t1:.1f} s, "
                 f"2 workers {t2:.1f} s, speed-up {t1 / t2:.2f}x"))

    mix = [(o, t[: args.rrt_configs]) for o, t in sampled_tools(3, args.rrt_configs, "band")]
    grid_mix = seconds_per_config(mix, "grid")
    rrt_mix = seconds_per_config(mix, "rrt")
    rows.append(("rrt (cap 10,000) vs grid, PC-band mix",
                 f"{rrt_mix:.3f} s vs {1000 * grid_mix:.2f} ms per config "
                 f"({rrt_mix / grid_mix:,.0f}x)"))
    cages = []
    for i in range(3):
        approx = approximate_by_disks(library_shape(0, i).polygon)
        tools = pick_tools(approx.disks, approx.a_e, "band-cage", 1, np.random.default_rng(i))
        cages.append((approx.disks, tools))
    grid_cage = seconds_per_config(cages, "grid")
    rrt_cage = seconds_per_config(cages, "rrt")
    rrt_cap = seconds_per_config(cages, "rrt", max_iterations=args.cap)
    paper = rrt_cap * 4_000_000 / args.cap
    rows.append(("C_cage configs: grid", f"{1000 * grid_cage:.1f} ms per config"))
    rows.append(("C_cage configs: rrt, cap 10,000",
                 f"{rrt_cage:.1f} s per config ({rrt_cage / grid_cage:,.0f}x grid)"))
    rows.append((f"C_cage configs: rrt, cap {args.cap:,}",
                 f"{rrt_cap:.1f} s per config ({rrt_cap / grid_cage:,.0f}x grid)"))
    rows.append(("C_cage configs: rrt, cap 4,000,000 (paper), extrapolated",
                 f"~{paper / 60:.0f} min per config (~{paper / grid_cage:,.0f}x grid)"))
    print("| measure | value |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
