"""``python eval.py task=noise``: retrieval under disturbed query images (Table 3, Fig. 20).

Each novel object's rotated query images are disturbed (salt-and-pepper noise, Gaussian blur;
:mod:`cagelearn.acquisition.noise`) before the image metrics (VAE, Hamming) compare them with
the known objects; the cages of the closest object are transferred to the *undisturbed* query
and judged as in Table 2's top-1 columns. See docs/acquisition.md.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from tqdm import tqdm

from cagelearn.acquisition.figures import fig20
from cagelearn.acquisition.known import known_set
from cagelearn.acquisition.noise import disturbance
from cagelearn.acquisition.queries import novel_queries
from cagelearn.acquisition.retrieval import Retrieval
from cagelearn.acquisition.scoring import QueryScores, score_retrieval, summarize
from cagelearn.acquisition.tables import write_table3
from cagelearn.acquisition.views import DEFAULT_ROTATIONS, query_views
from cagelearn.data.store import DatasetStore
from cagelearn.evaluation.acquisition import (
    labeller_options,
    load_metrics,
    pick_figure_queries,
    retrieve,
)
from cagelearn.evaluation.context import EvalContext
from cagelearn.plotting.io import save_figure

log = logging.getLogger(__name__)

IMAGE_METRICS = ("vae", "hamming")
"""The metrics that work on images, hence can be disturbed."""

FIGURE_RETRIEVED = 3
"""Retrieved objects shown per metric in Fig. 20."""


def disturbances(salt_pepper: Sequence[float], blur: Sequence[int]
                 ) -> list[tuple[str, str, float]]:
    """``(row name, kind, level)`` of Table 3's rows: none, then each S&P amount and blur."""
    rows = [("no disturbance", "none", 0.0)]
    rows += [(f"S&P {a:g}", "salt_pepper", float(a)) for a in salt_pepper]
    rows += [(f"blur {k}x{k}", "blur", int(k)) for k in blur]
    return rows


class NoiseTask:
    """Table 3 and Fig. 20.

    Args:
        n_queries: novel objects (default: the dataset's ``query_split``; see AcquisitionTask).
        metrics: image metrics among ``vae`` and ``hamming``.
        vae: the VAE: ``"pretrained"``, a checkpoint or a ``train.py`` run dir (for ``vae``).
        salt_pepper: fractions of pixels replaced by salt or pepper.
        blur: Gaussian kernel sizes (odd; sigma as OpenCV computes it).
        n_rotations, known_split, query_split: as in AcquisitionTask.
        figure_family: Fig. 20 shows the first query of this family (else the first query).
    """

    def __init__(
        self,
        n_queries: int | None = None,
        metrics: Sequence[str] = IMAGE_METRICS,
        vae: str = "pretrained",
        salt_pepper: Sequence[float] = (0.005, 0.01, 0.05, 0.1),
        blur: Sequence[int] = (11, 21, 41, 61),
        n_rotations: int = DEFAULT_ROTATIONS,
        known_split: str = "train",
        query_split: str = "test",
        figure_family: str = "hook",
    ) -> None:
        bad = [m for m in metrics if m not in IMAGE_METRICS]
        if bad or not metrics:
            raise ValueError(f"metrics must be a non-empty list of {IMAGE_METRICS}, got "
                             f"{list(metrics)}")
        self.n_queries = n_queries
        self.metrics = list(metrics)
        self.vae = vae
        self.rows = disturbances(salt_pepper, blur)
        for _, kind, level in self.rows:  # fail on a bad level before any work
            disturbance(kind, level, np.random.default_rng(0))
        self.n_rotations = n_rotations
        self.known_split = known_split
        self.query_split = query_split
        self.figure_family = figure_family

    def run(self, context: EvalContext) -> dict[str, Any]:
        store = DatasetStore.open(context.data_root)
        known = known_set(store, self.known_split)
        queries = novel_queries(store, self.n_queries, self.query_split)
        metrics = load_metrics(self.metrics, known, self.vae, context.device)
        options = labeller_options(store)
        shown = pick_figure_queries(queries, [self.figure_family], n=1)[0]
        scores: dict[str, dict[str, list[QueryScores]]] = {
            row: {m: [] for m in self.metrics} for row, _, _ in self.rows}
        figure_images: dict[str, np.ndarray] = {}
        figure_found: dict[str, dict[str, Retrieval]] = {}
        k = min(len(known), FIGURE_RETRIEVED)
        for i, query in enumerate(tqdm(queries, desc="noise", unit="query")):
            clean = query_views(query.disks, n_rotations=self.n_rotations)
            for r, (row, kind, level) in enumerate(self.rows):
                rng = np.random.default_rng([context.seed, i, r])
                disturb = disturbance(kind, level, rng)
                views = clean if disturb is None else replace(clean,
                                                              images=disturb(clean.images))
                found = {m: retrieve(metrics[m], views, len(known), k, rng)
                         for m in self.metrics}
                for m in self.metrics:
                    scores[row][m].append(score_retrieval(query.disks, known, found[m], options,
                                                          n_objects=1, n_cages=1))
                if i == shown:
                    figure_images[row] = views.images[0]
                    figure_found[row] = found
        table = {row: {m: summarize(scores[row][m]) for m in self.metrics} for row in scores}
        files = write_table3(table, context.out_dir / "noise_table3")
        files.append(save_figure(fig20(figure_images, figure_found, known, FIGURE_RETRIEVED),
                                 context.out_dir / "noise_fig20.png"))
        log.info("Table 3 (%d queries, %d known objects):\n%s", len(queries), len(known),
                 files[0].read_text())
        return {
            "table3": {row: {m: {key: by_metric[m][key] for key in
                                 ("cf_top1", "cage_top1", "qcl_top1", "qcl_cage_top1")}
                             for m in by_metric} for row, by_metric in table.items()},
            "n_queries": len(queries),
            "n_known": len(known),
            "figure_query": queries[shown].id,
            "files": [str(f.relative_to(context.out_dir)) for f in files],
        }
