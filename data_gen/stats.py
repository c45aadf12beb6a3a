"""``python -m data_gen.stats [ROOT ...]``: counts, C_cage fraction, Fig. 7-style Q_cl histogram.

Without arguments it reads the shipped datasets. Prints one table row per dataset, then the
C_cage rate per shape source (mesh silhouettes, procedural families, glyphs) beside the
paper's, and writes ``outputs/stats/qcl_histogram.png`` (Q_cl of C_cage configurations, one
colour per dataset).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.plotting.io import save_figure


@dataclass(frozen=True)
class DatasetStats:
    """Summary of one labelled dataset (fractions in [0, 1], lengths in workspace units)."""

    name: str
    n_objects: int
    n_configs: int
    frac_collision: float
    frac_cage: float
    frac_complete: float
    q_cl_cage: np.ndarray  # Q_cl of the C_cage configurations

    def row(self) -> str:
        q = self.q_cl_cage
        med = f"{np.median(q):.2f}" if len(q) else "-"
        return (f"| {self.name} | {self.n_objects} | {self.n_configs} | "
                f"{100 * self.frac_collision:.2f} % | {100 * self.frac_cage:.2f} % | "
                f"{100 * self.frac_complete:.2f} % | {med} |")


PAPER_COLOURS = {"pc_general": "tab:blue", "pc_band": "tab:orange"}  # as in the paper's Fig. 7
HEADER = ("| dataset | objects | configurations | collision | in C_cage | complete cages "
          "| median Q_cl in C_cage |\n|---|---|---|---|---|---|---|")


def dataset_stats(root: Path) -> DatasetStats:
    """Statistics of the dataset at ``root``, over the rows the sampler drew
    (``DatasetStore.sampled_rows``: near-boundary moves left out)."""
    store = DatasetStore.open(root)
    shard = store.load_all()
    labels = shard.labels.subset(store.sampled_rows(shard.object_index))
    cage = labels.in_cage
    complete = cage & (labels.q_cl == 0)
    return DatasetStats(
        name=store.manifest.name,
        n_objects=len(store.objects),
        n_configs=len(labels.q_cl),
        frac_collision=float(np.mean(labels.collision)),
        frac_cage=float(np.mean(cage)),
        frac_complete=float(np.mean(complete)),
        q_cl_cage=labels.q_cl[cage].astype(np.float64),
    )


PAPER_CAGE_RATE = {"pc_general": 124_435 / 19_055_000, "pc_band": 0.034}
"""The paper's C_cage fractions (Sec. 6: PC-general 124,435 of 19.06 M; PC-band 3.4 %)."""

SOURCES = ("mesh", "procedural", "glyph")
SOURCE_HEADER = ("| dataset | source | objects | configurations | in C_cage | paper (all "
                 "objects) |\n|---|---|---|---|---|---|")


def source_of(family: str) -> str:
    """The shape source of a family: ``mesh``, ``glyph`` or ``procedural``."""
    return family if family in ("mesh", "glyph") else "procedural"


def source_rows(root: Path) -> list[str]:
    """Table rows of the C_cage rate per shape source of the dataset at ``root``, and overall
    (over the rows the sampler drew, ``DatasetStore.sampled_rows``)."""
    store = DatasetStore.open(root)
    shard = store.load_all()
    shard = shard.subset(np.flatnonzero(store.sampled_rows(shard.object_index)))
    source = {r.index: source_of(r.family) for r in store.objects}
    per_row = np.array([source[int(i)] for i in shard.object_index])
    name = store.manifest.name
    paper = PAPER_CAGE_RATE.get(name)
    paper_text = "-" if paper is None else f"{100 * paper:.2f} %"
    rows = []
    for src in (*SOURCES, "all"):
        picked = np.ones(per_row.size, bool) if src == "all" else per_row == src
        if not picked.any():
            continue
        n_objects = len(source) if src == "all" else sum(v == src for v in source.values())
        rate = float(np.mean(shard.labels.in_cage[picked]))
        rows.append(f"| {name} | {src} | {n_objects} | {int(picked.sum())} | "
                    f"{100 * rate:.2f} % | {paper_text} |")
    return rows


def plot_histogram(stats: list[DatasetStats], out: Path) -> Path:
    """Histogram of Q_cl over C_cage configurations, one colour per dataset (Fig. 7)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    q_max = max((s.q_cl_cage.max() for s in stats if len(s.q_cl_cage)), default=1.0)
    bins = np.linspace(0, q_max, 40)
    for s in stats:
        colour = PAPER_COLOURS.get(s.name)
        ax.hist(s.q_cl_cage, bins=bins, alpha=0.6, color=colour,
                label=f"{s.name} (n={len(s.q_cl_cage)})")
    ax.set_xlabel("Q_cl of partial cages [workspace units = px at 64x64]")
    ax.set_ylabel("configurations")
    ax.set_title("Distribution of Q_cl in C_cage (cf. paper Fig. 7)")
    ax.legend()
    return save_figure(fig, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("roots", nargs="*", type=Path, help="dataset directories")
    parser.add_argument("--out", type=Path, default=Path("outputs/stats/qcl_histogram.png"))
    args = parser.parse_args()
    roots = args.roots or list(SHIPPED_DATASETS.values())
    stats = [dataset_stats(r) for r in roots]
    print(HEADER)
    for s in stats:
        print(s.row())
    print()
    print(SOURCE_HEADER)
    for root in roots:
        print("\n".join(source_rows(root)))
    print(f"histogram: {plot_histogram(stats, args.out)}")


if __name__ == "__main__":
    main()
