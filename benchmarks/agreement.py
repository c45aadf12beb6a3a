"""``python -m benchmarks.agreement``: grid vs rrt labeller on sampled PC-band / PC-general scenes.

For ``--objects`` library objects and each dataset mode, samples ``--configs`` configurations per
object; random configurations are mostly far from any cage, so ``--cage-configs`` more PC-band
configurations per object are picked among those the grid labeller puts in C_cage (mode
"band-cage", the hard cases). Each is labelled by both labellers; reports the in_cage agreement,
the median |Δq_cl| in workspace units and in grid cells, and the per-config time of each
labeller. Writes a scatter plot and a JSON summary to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cagelearn.caging import label_batch
from cagelearn.caging.grid import grid_resolution
from cagelearn.disks import approximate_by_disks
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import library_shape
from cagelearn.tools import default_tool_kinds


@dataclass(frozen=True)
class Pair:
    """Both labels of one configuration."""

    object_index: int
    mode: str
    q_grid: float
    q_rrt: float
    eps_col: float
    cage_grid: bool
    cage_rrt: bool
    grid_step: float
    seconds_grid: float
    seconds_rrt: float


MODES = ("band", "general", "band-cage")
CAGE_CANDIDATES = 300


def sampled_tools(obj: np.ndarray, a_e: float, mode: str, n: int, rng: np.random.Generator,
                  ) -> list[np.ndarray]:
    """``n`` tool-disk arrays; for "band-cage", PC-band ones the grid labeller puts in C_cage."""
    kinds = default_tool_kinds()
    base = "band" if mode == "band-cage" else mode
    m = CAGE_CANDIDATES if mode == "band-cage" else n
    cfg = sample_configurations(obj, m, mode=base, kinds=kinds, rng=rng, a_e=a_e)
    tools = [cfg.tool_disks(i, kinds) for i in range(len(cfg))]
    if mode == "band-cage":
        labels = label_batch(obj, tools, method="grid")
        tools = [t for t, lab in zip(tools, labels, strict=True) if lab.in_cage]
    return tools[:n]


def label_object(args: tuple[int, int, int, int, dict]) -> list[Pair]:
    """Sample and label configurations of every mode around library object ``index``."""
    index, seed, configs, cage_configs, rrt_options = args
    approx = approximate_by_disks(library_shape(seed, index).polygon)
    step = grid_resolution(approx.disks).step
    pairs = []
    for m, mode in enumerate(MODES):
        rng = np.random.default_rng([seed, index, m])
        n = cage_configs if mode == "band-cage" else configs
        tools = sampled_tools(approx.disks, approx.a_e, mode, n, rng)
        for i, t in enumerate(tools):
            t0 = time.perf_counter()
            (g,) = label_batch(approx.disks, [t], method="grid")
            t1 = time.perf_counter()
            (r,) = label_batch(approx.disks, [t], method="rrt", seed=seed * 7919 + i,
                               **rrt_options)
            t2 = time.perf_counter()
            pairs.append(Pair(index, mode, g.q_cl, r.q_cl, g.eps_col, g.in_cage, r.in_cage,
                              step, t1 - t0, t2 - t1))
    return pairs


def summarise(pairs: list[Pair]) -> dict:
    """Agreement figures over ``pairs`` (all, and per mode)."""
    def stats(ps: list[Pair]) -> dict:
        dq = np.array([abs(p.q_grid - p.q_rrt) for p in ps])
        cells = dq / np.array([p.grid_step for p in ps])
        either = [p for p in ps if p.cage_grid or p.cage_rrt]
        return {
            "n": len(ps),
            "in_cage_agreement": float(np.mean([p.cage_grid == p.cage_rrt for p in ps])),
            "n_in_cage_grid": sum(p.cage_grid for p in ps),
            "n_in_cage_rrt": sum(p.cage_rrt for p in ps),
            "agreement_where_either_in_cage": (
                float(np.mean([p.cage_grid == p.cage_rrt for p in either])) if either else None
            ),
            "median_abs_dq": float(np.median(dq)),
            "p90_abs_dq": float(np.quantile(dq, 0.9)),
            "median_abs_dq_cells": float(np.median(cells)),
            "median_seconds_grid": float(np.median([p.seconds_grid for p in ps])),
            "median_seconds_rrt": float(np.median([p.seconds_rrt for p in ps])),
            "mean_seconds_rrt": float(np.mean([p.seconds_rrt for p in ps])),
        }

    out = {"all": stats(pairs)}
    for mode in MODES:
        ps = [p for p in pairs if p.mode == mode]
        if ps:
            out[mode] = stats(ps)
    return out


def plot(pairs: list[Pair], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    colours = {"band": "tab:orange", "general": "tab:blue", "band-cage": "tab:red"}
    for mode, colour in colours.items():
        ps = [p for p in pairs if p.mode == mode]
        ax.scatter([p.q_grid for p in ps], [p.q_rrt for p in ps], s=8, alpha=0.6,
                   c=colour, label=mode)
    lim = max(max(p.q_grid for p in pairs), max(p.q_rrt for p in pairs)) * 1.05
    ax.plot([0, lim], [0, lim], "k--", lw=0.8)
    ax.set_xlabel("Q_cl grid labeller")
    ax.set_ylabel("Q_cl rrt labeller (Alg. 1)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=20)
    parser.add_argument("--configs", type=int, default=5, help="per object and mode")
    parser.add_argument("--cage-configs", type=int, default=2, help="per object, in C_cage")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-iterations", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("outputs/bench/agreement"))
    args = parser.parse_args()
    rrt_options = {} if args.max_iterations is None else {"max_iterations": args.max_iterations}
    jobs = [(i, args.seed, args.configs, args.cage_configs, rrt_options)
            for i in range(args.objects)]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        pairs = [p for part in pool.map(label_object, jobs) for p in part]
    summary = summarise(pairs)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "pairs.json").write_text(json.dumps([asdict(p) for p in pairs], indent=1))
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    plot(pairs, args.out / "scatter.png")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
