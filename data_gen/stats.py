"""``python -m data_gen.stats [ROOT ...]``: counts, C_cage fraction, Fig. 7-style Q_cl histogram.

Without arguments it reads the shipped datasets. Prints one table row per dataset and writes
``outputs/stats/qcl_histogram.png`` (Q_cl of C_cage configurations, one colour per dataset).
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
    """Statistics of the dataset at ``root``."""
    store = DatasetStore.open(root)
    labels = store.load_all().labels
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
    print(f"histogram: {plot_histogram(stats, args.out)}")


if __name__ == "__main__":
    main()
