"""``python -m sweeps.placement_heatmaps DATA_ROOT --out FILE``: placement heatmaps of the
shipped networks on a dataset split, kept for fitting or scoring region rules offline.

The heatmaps are those ``python eval.py task=placement data_root=DATA_ROOT task.split=SPLIT
task.n_objects=N task.skip_objects=K seed=SEED`` scores (the same base configurations for the
same seed; :meth:`cagelearn.evaluation.placement.PlacementTask.split_heatmaps`), without its
timings, figure and verification: per heatmap the pipeline's raw outputs, the tools' clearance
and the labeller's truth on every collision-free placement (10-20 s a heatmap here at 64 x 64).
Writes one ``heatmaps.npz`` of :func:`cagelearn.evaluation.placement.save_heatmaps` (split
``SPLIT``), atomically, and beside it ``FILE`` with the suffix ``.json``: where the heatmaps come
from (the dataset, split, ranks, seed, grid, and the networks' sha256 and views), which
``python -m sweeps.region_model`` checks before it fits on them. An existing ``FILE`` is kept and
the job skipped.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from cagelearn.data.schema import atomic_write_bytes
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.placement import PlacementTask, save_heatmaps
from cagelearn.evaluation.shipped_region import shipped_networks

log = logging.getLogger(__name__)


def make_heatmaps(data_root: Path, out: Path, split: str, n_objects: int, skip: int,
                  seed: int, grid: int = 64) -> int:
    """Write the heatmaps (``grid`` placements per side) of ``split``'s objects ranked
    ``skip + 1`` to ``skip + n_objects`` to ``out``; returns how many (0 if ``out`` exists: it
    is kept)."""
    if out.exists():
        log.info("%s exists: kept", out)
        return 0
    task = PlacementTask(n_objects=n_objects, split=split, skip_objects=skip, grid=grid,
                         tune_objects=0, verify_budget=0)
    context = EvalContext(out_dir=out.parent, seed=seed, data_root=data_root)
    heatmaps = task.split_heatmaps(context, context.pipeline())
    out.parent.mkdir(parents=True, exist_ok=True)
    networks = shipped_networks()
    provenance = {"data_root": str(data_root), "split": split, "n_objects": n_objects,
                  "skip_objects": skip, "seed": seed, "grid": grid, "heatmaps": len(heatmaps),
                  "networks": {"sha256": networks.sha256,
                               "symmetry_views": networks.symmetry_views},
                  "command": "python -m sweeps.placement_heatmaps " + " ".join(sys.argv[1:])}
    atomic_write_bytes(provenance_path(out), (json.dumps(provenance, indent=1) + "\n").encode())
    save_heatmaps(out, {split: heatmaps})
    return len(heatmaps)


def provenance_path(heatmaps_file: Path) -> Path:
    """The ``.json`` beside a heatmaps file of :func:`make_heatmaps`."""
    return heatmaps_file.with_suffix(".json")


def read_provenance(heatmaps_file: Path) -> dict[str, Any]:
    """What :func:`make_heatmaps` recorded of ``heatmaps_file`` (``ValueError`` naming it if
    nothing was)."""
    path = provenance_path(heatmaps_file)
    if not path.is_file():
        raise ValueError(f"{heatmaps_file} has no {path.name} beside it: not a heatmaps file of "
                         f"python -m sweeps.placement_heatmaps")
    return json.loads(path.read_text())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("data_root", type=Path)
    parser.add_argument("--out", type=Path, required=True, help="the heatmaps.npz to write")
    parser.add_argument("--split", default="test")
    parser.add_argument("--n-objects", type=int, default=30)
    parser.add_argument("--skip", type=int, default=0, help="objects of the ranking passed over")
    parser.add_argument("--seed", type=int, default=0, help="as eval.py's seed")
    parser.add_argument("--grid", type=int, default=64, help="placements per side")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    n = make_heatmaps(args.data_root, args.out, args.split, args.n_objects, args.skip, args.seed,
                      args.grid)
    print(f"{n} heatmaps -> {args.out}")


if __name__ == "__main__":
    main()
