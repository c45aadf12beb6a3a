"""``python -m sweeps.cage_depth --weights pretrained DIR/mask.pt ...``: how deep a cage must be
before the mask networks tell it from an escape.

A configuration's *depth* is ``(eps_col - q_cl) / tolerance``: how far the tools' clearance must
shrink before the object gets out, in the labeller's error bounds (``tolerance``, 0.27-0.50 units
on the paper PC-band, under half an input pixel). The grid labeller puts a configuration in
C_cage iff its depth exceeds 1; an escape's path starts at its own clearance, so nearly every
escape has depth 0. A cage of depth below 2 lies within one error bound of an escape's label.

Each mask network (``pretrained``, a weights file written by ``sweeps.pretrained``, or a
``train.py`` run folder) is scored on two sets of ``--dataset``: its natural test split (every
sampled configuration of the test objects) and its near-boundary test set
(``sweeps.pretrained.near_boundary_set``: one-tool moves of the C_cage test configurations).
Per depth bin, the cages in the bin are ranked against all the set's escapes (AUROC, AP): if the
networks fail only on shallow cages, the labels' own resolution bounds them there.

``--finer F`` relabels, on a grid ``F`` times finer (error bound ``F`` times smaller), every escape
of the natural test split whose depth exceeds 0 (those within one error bound of C_cage) and
scores each network's natural AP against the corrected labels. As checks it relabels 200 shallow
cages (depth <= 1.5) and, per network, the 200 top-scored escapes of depth 0: a finer grid can
only add cages, and depth-0 escapes get out at their own clearance.

Writes ``OUT/cage_depth.json``, ``.md`` (a table per set) and ``.png``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.caging import label_batch
from cagelearn.checkpoints import load_model
from cagelearn.data.datamodule import CageDataModule
from cagelearn.data.store import DatasetStore
from cagelearn.evaluation.acquisition import labeller_options
from cagelearn.models.scores import predict, scores_of
from sweeps.pretrained import PAPER_BAND, near_boundary_outputs

DEPTH_EDGES = (1.0, 1.5, 2.0, 3.0, 5.0, np.inf)
"""Bin edges of a cage's depth (left-open: a cage has depth > 1)."""


def depth_bins(depth: NDArray[np.float64], edges: tuple[float, ...] = DEPTH_EDGES
               ) -> list[tuple[str, NDArray[np.bool_]]]:
    """``[(bin name, (N,) members)]`` of the cages (``depth > edges[0]``) of ``depth`` ``(N,)``
    per bin ``(lo, hi]``."""
    return [(f"({lo:g}, {hi:g}]", (depth > lo) & (depth <= hi))
            for lo, hi in itertools.pairwise(edges)]


def natural_test_outputs(model: Any, dataset: str) -> tuple[NDArray[np.float64],
                                                            dict[str, NDArray[np.float64]]]:
    """The mask network's raw outputs ``(N,)`` on the natural test split of ``dataset`` and
    the targets (``in_cage``, ``q_cl``, ``depth``; ``(N,)`` each)."""
    datamodule = CageDataModule(root=dataset, task="mask", seed=0)
    out, targets = predict(model, datamodule.natural_dataloader("test"))
    natural = datamodule.natural_datasets["test"]
    tolerance = natural.shard.labels.tolerance[natural.rows].astype(np.float64)
    targets["depth"] = (targets["eps_col"] - targets["q_cl"]) / tolerance
    return out, targets


def finer_in_cage(dataset: str, items: NDArray[np.int64], factor: float) -> NDArray[np.bool_]:
    """C_cage labels ``(len(items),)`` of the natural test split's items ``items`` on a grid
    ``factor`` times finer than the dataset's."""
    store = DatasetStore.open(dataset)
    datamodule = CageDataModule(root=dataset, task="mask", seed=0)
    datamodule.setup()
    natural = datamodule.natural_datasets["test"]
    rows = natural.rows[items]
    objects = natural.shard.object_index[rows]
    options = labeller_options(store)
    options["cells_per_radius"] = factor * options.get("cells_per_radius", 32)
    disks = {record.index: record.disks for record in store.objects}
    out = np.zeros(items.size, dtype=bool)
    for index in np.unique(objects):
        members = objects == index
        tools = natural.shard.configs.subset(rows[members]).all_tool_disks(store.tool_kinds)
        out[members] = [label.in_cage for label in label_batch(disks[int(index)], tools,
                                                                **options)]
    return out


def finer_label_scores(results: dict[str, Any], outputs: dict[str, NDArray[np.float64]],
                       targets: dict[str, NDArray[np.float64]], dataset: str, factor: float,
                       rng: np.random.Generator) -> dict[str, Any]:
    """The ``--finer`` check (module docstring): flipped counts, and per network (``outputs``:
    ``{name: (N,) raw outputs}`` on the natural test split) AP against the finer labels."""
    in_cage = targets["in_cage"] > 0.5
    near = np.flatnonzero(~in_cage & (targets["depth"] > 0))
    flipped = finer_in_cage(dataset, near, factor)
    shallow = rng.permutation(np.flatnonzero(in_cage & (targets["depth"] <= 1.5)))[:200]
    corrected = in_cage.copy()
    corrected[near[flipped]] = True
    report: dict[str, Any] = {
        "factor": factor,
        "escapes of depth > 0": {"n": int(near.size), "now cages": int(flipped.sum())},
        "cages of depth <= 1.5": {"n": int(shallow.size),
                                  "now escapes": int((~finer_in_cage(dataset, shallow,
                                                                     factor)).sum())}}
    zero = np.flatnonzero(~in_cage & (targets["depth"] <= 0))
    for name, out in outputs.items():
        top_zero = zero[np.argsort(-out[zero])[:200]]
        model = load_model(name, "mask")
        report[name] = {
            "natural AP": results[name]["natural test"]["all"]["ap"],
            "natural AP, finer labels": scores_of(model, out, {"in_cage": corrected})["ap"],
            "top escapes of depth 0 now cages": int(finer_in_cage(dataset, top_zero,
                                                                  factor).sum())}
    return report


def binned_scores(out: NDArray[np.float64], targets: dict[str, NDArray[np.float64]],
                  model: Any) -> dict[str, dict[str, float]]:
    """``{"all" | bin name: AUROC / AP / n / cage_fraction}``: all configurations, then the
    cages of each :func:`depth_bins` bin against every escape."""
    escapes = targets["in_cage"] < 0.5
    rows = {"all": scores_of(model, out, targets)}
    for name, members in depth_bins(targets["depth"]):
        chosen = members | escapes
        rows[name] = scores_of(model, out[chosen], {k: v[chosen] for k, v in targets.items()})
        rows[name]["cages"] = int(members.sum())
    return rows


def network_scores(weights: str, dataset: str) -> tuple[dict[str, dict[str, dict[str, float]]],
                                                        NDArray[np.float64],
                                                        dict[str, NDArray[np.float64]]]:
    """``{set name: binned_scores}`` of the mask network at ``weights`` on both sets, and its
    outputs and targets on the natural test split."""
    model = load_model(weights, "mask")
    out, targets = natural_test_outputs(model, dataset)
    scores = {"natural test": binned_scores(out, targets, model),
              "near-boundary test": binned_scores(*near_boundary_outputs(model, dataset), model)}
    return scores, out, targets


def to_markdown(results: dict[str, dict[str, dict[str, dict[str, float]]]], dataset: str) -> str:
    """A table per set: a row per depth bin, AUROC / AP per network."""
    names = list(results)
    lines = []
    for group in results[names[0]]:
        rows = results[names[0]][group]
        escapes = rows["all"]["n"] - round(rows["all"]["n"] * rows["all"]["cage_fraction"])
        lines += [f"{group.capitalize()} set of `{dataset}`: {rows['all']['n']} configurations, "
                  f"{escapes} escapes. AUROC / AP of the cages of each depth bin against every "
                  "escape.", "",
                  "| cage depth (eps_col − Q_cl) / tolerance | cages | "
                  + " | ".join(f"`{n}`" for n in names) + " |",
                  "|---|---|" + "---|" * len(names)]
        for b, first in rows.items():
            cages = first.get("cages", round(first["n"] * first["cage_fraction"]))
            cells = [f"{results[n][group][b]['auroc']:.3f} / {results[n][group][b]['ap']:.3f}"
                     for n in names]
            lines.append(f"| {b} | {cages} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot(results: dict[str, dict[str, dict[str, dict[str, float]]]], path: Path) -> None:
    """AUROC against the depth bin, a panel per set and a line per network."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(next(iter(results.values())))
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 3.6), sharey=True)
    for ax, group in zip(np.atleast_1d(axes), groups, strict=True):
        for name, sets in results.items():
            bins = [b for b in sets[group] if b != "all"]
            ax.plot(range(len(bins)), [sets[group][b]["auroc"] for b in bins], marker="o",
                    label=name)
        ax.set_xticks(range(len(bins)), bins)
        ax.set_xlabel("cage depth (eps_col - Q_cl) / tolerance")
        ax.set_title(f"{group}: cages of the bin vs every escape", fontsize=9)
        ax.axhline(0.5, color="grey", lw=0.8, ls=":")
        ax.set_ylim(0.4, 1.0)
    np.atleast_1d(axes)[0].set_ylabel("AUROC")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--weights", nargs="+", required=True,
                        help="mask networks: 'pretrained', weights files or train.py run folders")
    parser.add_argument("--dataset", default=PAPER_BAND)
    parser.add_argument("--out", type=Path, default=Path("outputs/cage_depth"))
    parser.add_argument("--finer", type=float, default=None,
                        help="relabel the escapes of depth > 0 on a grid this many times finer")
    args = parser.parse_args()
    if args.finer is not None and args.finer <= 1:
        parser.error(f"--finer must exceed 1 (a finer grid), got {args.finer}")
    results, outputs = {}, {}
    for weights in args.weights:
        results[weights], outputs[weights], targets = network_scores(weights, args.dataset)
    args.out.mkdir(parents=True, exist_ok=True)
    text = to_markdown(results, args.dataset)
    if args.finer is not None:
        finer = finer_label_scores(results, outputs, targets, args.dataset, args.finer,
                                   np.random.default_rng(0))
        (args.out / "finer_labels.json").write_text(json.dumps(finer, indent=2))
        text += "Finer labels (`--finer`):\n\n```json\n" + json.dumps(finer, indent=2) + "\n```\n"
    (args.out / "cage_depth.json").write_text(json.dumps(results, indent=2))
    (args.out / "cage_depth.md").write_text(text)
    plot(results, args.out / "cage_depth.png")
    print(text)


if __name__ == "__main__":
    main()
