"""``python -m sweeps.region_model SOURCE [SOURCE ...]``: fit the shipped placement region
model on kept heatmaps and write ``src/cagelearn/pretrained/region_model.json``.

Each ``SOURCE`` is either the output folder of a ``python eval.py task=placement`` run of the
shipped networks (``models.*=pretrained`` or files with their sha256) that kept tuning heatmaps
(``heatmaps.npz``), or a heatmaps file of ``python -m sweeps.placement_heatmaps`` (``.npz``, with
its ``.json`` beside it). The region model of :mod:`cagelearn.evaluation.region_rule` is fit on
the ``--split`` heatmaps of all sources together (the same object of the same dataset once), and
the ``fitted`` rule's threshold is chosen on them, so ``task=placement`` and the studio can use it
without tuning heatmaps of their own. A run's test heatmaps are never read. A heatmaps file of
another split is taken only from a dataset that holds no other split (one made to tune on,
e.g. ``'split=[0,0,1]'``); held-out sets are held out by not being passed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from cagelearn.checkpoints import PRETRAINED, sha256_of
from cagelearn.data.store import DatasetStore
from cagelearn.evaluation.placement import HEATMAPS_FILE, StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import FittedRule, tune_rule
from cagelearn.evaluation.shipped_region import (
    REGION_MODEL_FILE,
    NetworkIdentity,
    ShippedRegionModel,
    shipped_networks,
    write_region_model,
)
from sweeps.placement_heatmaps import read_provenance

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


def check_heatmaps_file(path: Path, split: str, shipped: NetworkIdentity) -> str:
    """The dataset folder of a heatmaps file of :mod:`sweeps.placement_heatmaps`;
    ``ValueError`` naming it if its networks are not the shipped ones at their views, or if it
    holds another split than ``split`` of a dataset that has more than that split."""
    made = read_provenance(path)
    networks = made.get("networks") or {}
    if networks.get("sha256") != shipped.sha256 \
            or networks.get("symmetry_views") != shipped.symmetry_views:
        raise ValueError(f"{path} was made with the networks {networks}, not the shipped ones "
                         f"({shipped}): its heatmaps cannot fit the shipped model")
    data_root = str(made["data_root"])
    if made["split"] != split:
        splits = sorted({r.split for r in DatasetStore.open(Path(data_root)).objects})
        if splits != [made["split"]]:
            raise ValueError(f"{path} holds {made['split']!r} heatmaps of {data_root}, whose "
                             f"splits are {splits}: fit on its {split!r} heatmaps instead")
    return data_root


def collect(sources: list[Path], split: str, shipped: NetworkIdentity
            ) -> tuple[list[StoredHeatmap], list[dict[str, Any]]]:
    """The ``split`` heatmaps of ``sources`` (run folders or heatmaps files, module
    docstring), each object of each dataset once (the first source's), and per source what
    was taken."""
    heatmaps: list[StoredHeatmap] = []
    seen: set[tuple[str, str]] = set()
    taken = []
    for source in sources:
        if source.suffix == ".npz":
            data_root = check_heatmaps_file(source, split, shipped)
            (held,) = load_heatmaps(source).values()
        else:
            data_root = check_shipped_networks(source, shipped)
            kept = load_heatmaps(source / HEATMAPS_FILE)
            if split not in kept:
                raise ValueError(f"{source / HEATMAPS_FILE} has no {split!r} heatmaps (splits: "
                                 f"{sorted(kept)}): run it with task.tune_objects=N")
            held = kept[split]
        fresh = [h for h in held if (data_root, h.object_id) not in seen]
        seen.update((data_root, h.object_id) for h in fresh)
        heatmaps += fresh
        taken.append({"source": str(source), "data_root": data_root, "heatmaps": len(fresh),
                      "repeated": len(held) - len(fresh)})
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
    parser.add_argument("runs", nargs="+", type=Path,
                        help="task=placement output folders or sweeps.placement_heatmaps files")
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
