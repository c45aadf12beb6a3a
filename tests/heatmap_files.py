"""Synthetic ``heatmaps.npz`` files in the layout of ``save_heatmaps`` (no labelling)."""

from pathlib import Path

import numpy as np


def write_heatmaps(path: Path, seed: int) -> None:
    """Heatmaps in the layout of ``save_heatmaps`` whose C_cage region is where the predicted
    clearance margin is positive, with p_cage uninformative within each and its level 10x apart
    between them: the region model finds them, no threshold on p_cage does."""
    rng = np.random.default_rng(seed)
    arrays = {}
    for split, n in (("val", 6), ("test", 4)):
        for i in range(n):
            b, level = 400, (0.5, 0.05)[i % 2]
            margin = rng.uniform(-2, 2, b)
            eps = rng.uniform(1, 3, b)
            key = f"{split}/{i}"
            arrays |= {f"{key}/object": np.array(f"shape-{split}-{i}"),
                       f"{key}/valid": np.ones((20, 20), bool), f"{key}/idx": np.arange(b),
                       f"{key}/p_cage": level * rng.uniform(0.5, 1.0, b),
                       f"{key}/q_net": eps - margin - 0.3, f"{key}/eps_col": eps,
                       f"{key}/tolerance": np.full(b, 0.3), f"{key}/in_cage": margin > 0,
                       f"{key}/q_cl": np.zeros(b)}
    np.savez(path, **arrays)
