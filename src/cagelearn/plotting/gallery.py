"""``python -m cagelearn.plotting.gallery``: 64 objects, their disks and two configurations each.

Like the paper's Fig. 8: per object, the original shape (red outline) with its disk
approximation (blue) and a_e, one PC-general and one PC-band configuration (tools green).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cagelearn.disks import approximate_by_disks
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import draw_scene
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import ShapeMix, generate_library
from cagelearn.tools import default_tool_kinds

DATASET_MESH_FRACTION = 0.5
"""The datasets' ``mesh_fraction`` (``conf/data_gen/config.yaml``)."""


def make_gallery(
    out: Path, n_objects: int = 64, seed: int = 0, per_row: int = 4, mix: ShapeMix | None = None
) -> Path:
    """Write the gallery PNG of the first ``n_objects`` of the library (``seed``, ``mix``;
    default: the datasets' mix, half mesh silhouettes) to ``out`` and return its path."""
    shapes = generate_library(n_objects, seed, mix or ShapeMix(DATASET_MESH_FRACTION))
    kinds = default_tool_kinds()
    rows = int(np.ceil(n_objects / per_row))
    fig, axes = plt.subplots(rows, 3 * per_row, figsize=(3 * per_row * 1.5, rows * 1.6))
    axes = np.atleast_2d(axes)
    for ax in axes.flat:
        ax.axis("off")
    for k, shape in enumerate(shapes):
        approx = approximate_by_disks(shape.polygon)
        row, col = divmod(k, per_row)
        panels = axes[row, 3 * col : 3 * col + 3]
        draw_scene(panels[0], approx.disks, polygon=shape.polygon,
                   title=f"{shape.id}  a_e={approx.a_e:.3f}")
        for ax, mode in zip(panels[1:], ("general", "band"), strict=True):
            rng = np.random.default_rng([seed, k])
            cfg = sample_configurations(approx.disks, 1, mode=mode, kinds=kinds, rng=rng,
                                        a_e=approx.a_e)
            draw_scene(ax, approx.disks, cfg.tool_disks(0, kinds), title=f"PC-{mode}")
        for ax in panels:
            ax.axis("on")
    return save_figure(fig, out, dpi=90, pad=0.3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/gallery/gallery.png"))
    parser.add_argument("--n-objects", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mesh-fraction", type=float, default=DATASET_MESH_FRACTION)
    args = parser.parse_args()
    print(make_gallery(args.out, args.n_objects, args.seed, mix=ShapeMix(args.mesh_fraction)))


if __name__ == "__main__":
    main()
