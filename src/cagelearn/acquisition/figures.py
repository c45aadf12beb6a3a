"""Figures of cage acquisition: Fig. 18 (retrieved objects and acquired cages) and Fig. 20
(retrieval under disturbances). The cages proposed for a photo (Fig. 21) are
``proposals.png``, drawn by :mod:`cagelearn.evaluation.proposals`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from cagelearn.acquisition.known import KnownSet
from cagelearn.acquisition.retrieval import Retrieval
from cagelearn.acquisition.scoring import QueryScores
from cagelearn.acquisition.transfer import tool_disk_list
from cagelearn.acquisition.views import rotate_image
from cagelearn.geometry import Disks, transform_disks
from cagelearn.plotting.scene import draw_scene

OBJECT_HALF = 16.0
"""Half side (workspace units) of the panels that show an object alone."""

CAGE_HALF = 30.0
"""Half side of the panels that show a cage around an object."""



@dataclass(frozen=True)
class Fig18Row:
    """One row of Fig. 18: a query under one method."""

    method: str
    query_id: str
    query_disks: Disks
    retrieval: Retrieval
    scores: QueryScores


def fig18(rows: Sequence[Fig18Row], known: KnownSet, n_objects: int = 5, n_cages: int = 3
          ) -> Figure:
    """Per row: the query, its ``n_objects`` closest known objects (turned into the query's
    frame) and the first ``n_cages`` acquired cages on the query with the labeller's verdict."""
    n_cols = 1 + n_objects + n_cages
    fig, axes = plt.subplots(len(rows), n_cols, figsize=(1.25 * n_cols, 1.35 * len(rows)),
                             squeeze=False)
    for ax_row, row in zip(axes, rows, strict=True):
        draw_scene(ax_row[0], row.query_disks, title=f"{row.method}: {row.query_id}",
                   half=OBJECT_HALF)
        for j in range(n_objects):
            ax = ax_row[1 + j]
            if j >= len(row.retrieval.objects):
                ax.axis("off")
                continue
            obj = row.retrieval.objects[j]
            disks = transform_disks(known.disks[obj], theta=-row.retrieval.angles[j])
            draw_scene(ax, disks, title=known.ids[obj], half=OBJECT_HALF)
        tools = tool_disk_list(known.tool_kinds, row.scores.cages)
        for j in range(n_cages):
            ax = ax_row[1 + n_objects + j]
            if j < len(tools):
                draw_scene(ax, row.query_disks, tools[j], title=row.scores.top25.verdict(j),
                           half=CAGE_HALF)
            else:
                ax.axis("off")
    return fig


def fig20(query_images: Mapping[str, np.ndarray],
          retrievals: Mapping[str, Mapping[str, Retrieval]], known: KnownSet, n_show: int = 3
          ) -> Figure:
    """Per disturbance (row): the disturbed query image, then for each metric its ``n_show``
    closest known objects (images turned into the query's frame)."""
    metrics = list(next(iter(retrievals.values())))
    n_cols = 1 + n_show * len(metrics)
    fig, axes = plt.subplots(len(query_images), n_cols, figsize=(1.2 * n_cols,
                                                                  1.3 * len(query_images)),
                             squeeze=False)
    for ax_row, (name, image) in zip(axes, query_images.items(), strict=True):
        _image(ax_row[0], image, name)
        for m, metric in enumerate(metrics):
            ret = retrievals[name][metric]
            for j in range(n_show):
                obj = ret.objects[j]
                _image(ax_row[1 + m * n_show + j],
                       rotate_image(known.images[obj], -float(ret.angles[j])),
                       f"{metric}: {known.ids[obj]}")
    return fig


def _image(ax, image: np.ndarray, title: str) -> None:
    c = image.shape[0] // 4  # the central half holds every object (circumradius <= 14 units)
    ax.imshow(image[c:-c, c:-c], cmap="gray_r", vmin=0, vmax=1)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=5, pad=2)
