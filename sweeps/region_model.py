"""``python -m sweeps.region_model RUN_DIR [RUN_DIR ...]``: fit the shipped placement region
model on kept heatmaps and write ``src/cagelearn/pretrained/region_model.json``.

Each ``RUN_DIR`` is the output folder of a ``python eval.py task=placement`` run of the shipped
networks (``models.*=pretrained`` or files with their sha256) that kept tuning heatmaps
(``heatmaps.npz``). The region model of :mod:`cagelearn.evaluation.region_rule` is fit on the
``--split`` heatmaps of all runs together (the same object of the same dataset once), and the
``fitted`` rule's threshold is chosen on them, so ``task=placement`` and the studio can use it
without tuning heatmaps of their own. Test heatmaps are never read.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from cagelearn.checkpoints import PRETRAINED, sha256_of
from cagelearn.evaluation.placement import HEATMAPS_FILE, StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import FittedRule, tune_rule
from cagelearn.evaluation.shipped_region import (
    REGION_MODEL_FILE,
    NetworkIdentity,
    ShippedRegionModel,
    shipped_networks,
    write_region_model,
)

RUN_CONFIG = Path(".hydra") / "config.yaml"


def check_shipped_networks(run: Path, shipped: NetworkIdentity) -> str:
    """The run's dataset folder; ``ValueError`` naming the run if its networks were not the
    shipped ones (by reference or by sha256) at their own symmetry views."""
    config_file = run / RUN_CONFIG
    if not config_file.is_file():
        raise ValueError(f"{run} has no {RUN_CONFIG}: not a python eval.py run folder")
    config = OmegaConf.load(config_file)
    for task, sha in shipped.sha256.items():
        ref = str(config.models[task])
        if ref != PRETRAINED and not (Path(ref).is_file() and sha256_of(Path(ref)) == sha):
            raise ValueError(f"{run} ran models.{task}={ref}, not the shipped {task} network "
                             f"(sha256 {sha[:12]}): its heatmaps cannot fit the shipped model")
    views = config.models.get("symmetry_views")
    if views not in (None, shipped.symmetry_views):
        raise ValueError(f"{run} ran models.symmetry_views={views}, not the shipped networks' "
                         f"{shipped.symmetry_views}")
    return str(config.data_root)


def collect(runs: list[Path], split: str, shipped: NetworkIdentity
            ) -> tuple[list[StoredHeatmap], list[dict[str, Any]]]:
    """The ``split`` heatmaps of ``runs``, each object of each dataset once (the first run's),
    and per run what was taken."""
    heatmaps: list[StoredHeatmap] = []
    seen: set[tuple[str, str]] = set()
    taken = []
    for run in runs:
        data_root = check_shipped_networks(run, shipped)
        kept = load_heatmaps(run / HEATMAPS_FILE)
        if split not in kept:
            raise ValueError(f"{run / HEATMAPS_FILE} has no {split!r} heatmaps (splits: "
                             f"{sorted(kept)}): run it with task.tune_objects=N")
        fresh = [h for h in kept[split] if (data_root, h.object_id) not in seen]
        seen.update((data_root, h.object_id) for h in fresh)
        heatmaps += fresh
        taken.append({"run": str(run), "data_root": data_root, "heatmaps": len(fresh),
                      "repeated": len(kept[split]) - len(fresh)})
    return heatmaps, taken


def fit_shipped(runs: list[Path], split: str = "val") -> ShippedRegionModel:
    """The region model and ``fitted`` threshold of the ``split`` heatmaps of ``runs``."""
    shipped = shipped_networks()
    heatmaps, taken = collect(runs, split, shipped)
    rule = tune_rule("fitted", heatmaps)
    assert isinstance(rule, FittedRule)
    placements = sum(h.p_cage.size for h in heatmaps)
    caged = sum(int(h.in_cage.sum()) for h in heatmaps)
    fit_on = {"split": split, "runs": taken, "heatmaps": len(heatmaps),
              "placements": placements, "in_cage": caged,
              "median_true_region": float(np.median([h.in_cage.sum() for h in heatmaps])),
              "command": "python -m sweeps.region_model " + " ".join(str(r) for r in runs)}
    return ShippedRegionModel(rule.model, rule.threshold, shipped, fit_on)


def main(argv: list[str] | None = None) -> ShippedRegionModel:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="task=placement output folders")
    parser.add_argument("--split", default="val", help="whose heatmaps to fit on (never test)")
    parser.add_argument("--out", type=Path, default=REGION_MODEL_FILE)
    args = parser.parse_args(argv)
    if args.split == "test":
        raise SystemExit("the region model is fit on tuning heatmaps, never on the test split")
    fitted = fit_shipped(args.runs, args.split)
    write_region_model(fitted, args.out)
    fit_on = fitted.fit_on
    print(f"{args.out}: region model on {fit_on['heatmaps']} {args.split} heatmaps "
          f"({fit_on['placements']} placements, {fit_on['in_cage']} in C_cage); fitted "
          f"threshold {fitted.fitted_threshold:.4f}")
    return fitted


if __name__ == "__main__":
    main()
