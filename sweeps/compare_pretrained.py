"""``python -m sweeps.compare_pretrained --task mask|clearance --candidate DIR``: the shipped
network against a candidate (``python -m sweeps.pretrained --out DIR``), on the same data.

Both networks are scored on one dataset (``--dataset``; default the paper-size PC-band, whose
test split neither network trained on: the cpu preset's objects are a prefix of it with the same
splits) and on the held-out real meshes:

- mask: balanced test AUROC / AP per shape source; the held-out meshes at natural prevalence and
  balanced; the near-boundary test set (``sweeps.pretrained.near_boundary_set``: C_cage test
  configurations with one tool moved about a tool radius); each network calibrated on the
  dataset's natural val split by the procedure of ``train.py`` (``cagelearn.models.calibrate``)
  and scored on its natural test split (AP, AUROC, calibrated ECE, and the balanced ECE after
  the prior shift); and the natural val split's AP (where a choice between candidates is
  made: AP does not change under calibration). The natural test AP of both networks gets a
  percentile bootstrap over test objects, and their paired difference
  (``cagelearn.models.object_bootstrap``);
- clearance: MSE / MAE on the C_cage test configurations per source, on the held-out meshes and
  on the near-boundary set's C_cage configurations.

Writes ``DIR/compare_<task>.json`` and ``.md``: every row with both values, which is better, and
the count of rows the candidate wins. Nothing in the shipped folder is changed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from cagelearn.checkpoints import PRETRAINED_DIR, load_model
from cagelearn.data.datamodule import CageDataModule
from cagelearn.models.calibrate import calibrate_predictions, predict_probabilities
from cagelearn.models.lit import CageLitModule
from cagelearn.models.object_bootstrap import RankedLabels, compare_ap, weighted_average_precision
from cagelearn.models.scores import predict, split_scores
from sweeps.pretrained import PAPER_BAND, held_out_scores, near_boundary_scores

HIGHER_IS_BETTER = {"auroc": True, "ap": True, "mse": False, "mae": False, "ece": False}
"""The direction of each compared metric (by its last name part)."""

MASK_CALIBRATION_ROWS = {
    "natural test AP": "test/natural_ap",
    "natural test AUROC": "test/natural_auroc",
    "natural test ECE (calibrated)": "test/natural_ece_calibrated",
    "balanced test ECE (after prior shift)": "test/balanced_ece_shifted",
}


def score_rows(task: str, weights: Path, dataset: str
               ) -> tuple[dict[str, float], NaturalTest | None]:
    """``{row name: value}`` of the network at ``weights`` (see the module docstring), and for
    a mask network its natural test predictions (for :func:`natural_ap_bootstrap`)."""
    model = load_model(weights, task)
    rows: dict[str, float] = {}
    keys = ("auroc", "ap") if task == "mask" else ("mse", "mae")
    for group, values in split_scores(task, model, dataset).items():
        rows.update({f"test {group} {k}": values[k] for k in keys})
    for group, values in held_out_scores(task, model, dataset).items():
        rows.update({f"held-out meshes {group} {k}": values[k] for k in keys})
    for group, values in near_boundary_scores(task, model, dataset).items():
        rows.update({f"near-boundary test {group} {k}": values[k] for k in keys})
    if task != "mask":
        return rows, None
    data = CageDataModule(root=dataset, task="mask", seed=0)
    val = predict_probabilities(model, data.natural_dataloader("val"))
    natural = natural_test_predictions(model, data)
    metrics = calibrate_predictions(val, (natural.p, natural.y),
                                    predict_probabilities(model, data.test_dataloader()),
                                    data.cage_ratio).metrics
    rows.update({name: metrics[key] for name, key in MASK_CALIBRATION_ROWS.items()})
    rows["natural val AP"] = weighted_average_precision(
        RankedLabels.of(*val, np.zeros(val[1].size, np.int64)), np.ones(val[1].size))
    return rows, natural


class NaturalTest(NamedTuple):
    """A mask network's raw ``p_cage``, the 0/1 labels and the object indices ``(N,)`` of the
    natural test split."""

    p: NDArray[np.float64]
    y: NDArray[np.int64]
    objects: NDArray[np.int64]


def natural_test_predictions(model: CageLitModule, data: CageDataModule) -> NaturalTest:
    """:class:`NaturalTest` of ``model`` on ``data``'s natural test split."""
    p, targets = predict(model, data.natural_dataloader("test"))
    return NaturalTest(p, targets["in_cage"].round().astype(np.int64),
                       targets["object_index"].astype(np.int64))


def natural_ap_bootstrap(shipped: NaturalTest, candidate: NaturalTest) -> dict[str, Any]:
    """The natural test AP of both mask networks with percentile intervals over test objects,
    and ``candidate − shipped`` paired on the same resampled objects."""
    if not (np.array_equal(shipped.y, candidate.y)
            and np.array_equal(shipped.objects, candidate.objects)):
        raise RuntimeError("the natural test split was read differently for the two networks")
    y, objects = shipped.y, shipped.objects
    result = compare_ap(shipped.p, candidate.p, y, objects, seed=0)
    return {"shipped": result.a.as_dict(), "candidate": result.b.as_dict(),
            "candidate_minus_shipped": result.difference.as_dict(),
            "objects": int(np.unique(objects).size), "configurations": int(y.size),
            "cages": int(y.sum()), "resamples": result.a.n_resamples}


def direction(row: str) -> bool:
    """True where a higher value of ``row`` is better."""
    last = row.split()[-1].lower()
    return HIGHER_IS_BETTER["ece" if "ECE" in row else last.strip("()")]


def compare_rows(shipped: dict[str, float], candidate: dict[str, float]
                 ) -> tuple[list[dict[str, Any]], int]:
    """Per row of ``shipped`` (both networks score the same rows): both values and which is
    better (``"shipped"``, ``"candidate"`` or ``"tie"``); and the candidate's win count."""
    rows = []
    for row, old in shipped.items():
        new = candidate[row]
        better = "tie" if new == old else "candidate" if (new > old) == direction(row) \
            else "shipped"
        rows.append({"row": row, "shipped": old, "candidate": new, "better": better})
    return rows, sum(r["better"] == "candidate" for r in rows)


def compare(task: str, candidate_dir: Path, dataset: str) -> dict[str, Any]:
    """Both networks' rows on ``dataset``, the better one per row and the candidate's wins."""
    name = f"{task}.pt"
    shipped, shipped_natural = score_rows(task, PRETRAINED_DIR / name, dataset)
    candidate, candidate_natural = score_rows(task, candidate_dir / name, dataset)
    rows, wins = compare_rows(shipped, candidate)
    result = {"task": task, "dataset": dataset, "candidate": str(candidate_dir), "rows": rows,
              "candidate_wins": wins, "rows_compared": len(rows)}
    if shipped_natural is not None and candidate_natural is not None:
        result["natural_test_ap_bootstrap"] = natural_ap_bootstrap(shipped_natural,
                                                                   candidate_natural)
    return result


def to_markdown(result: dict[str, Any]) -> str:
    """The comparison as a Markdown table."""
    lines = [f"Shipped `{result['task']}` network vs the candidate in `{result['candidate']}`, "
             f"both scored on `{result['dataset']}` and the held-out meshes. The candidate is "
             f"better on {result['candidate_wins']} of {result['rows_compared']} rows.", "",
             "| row | shipped | candidate | better |", "|---|---|---|---|"]
    lines += [f"| {r['row']} | {r['shipped']:.4f} | {r['candidate']:.4f} | {r['better']} |"
              for r in result["rows"]]
    boot = result.get("natural_test_ap_bootstrap")
    if boot:
        def text(d: dict[str, Any]) -> str:
            return f"{d['value']:.4f} [{d['low']:.4f}, {d['high']:.4f}]"

        lines += ["", f"Natural test AP, 95 % percentile bootstrap over the {boot['objects']} "
                  f"test objects ({boot['resamples']} resamples; {boot['cages']} C_cage of "
                  f"{boot['configurations']} configurations): shipped "
                  f"{text(boot['shipped'])}, candidate {text(boot['candidate'])}, candidate − "
                  f"shipped paired {text(boot['candidate_minus_shipped'])}."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=["mask", "clearance"], required=True)
    parser.add_argument("--candidate", type=Path, required=True,
                        help="the folder of the candidate's weights (sweeps.pretrained --out)")
    parser.add_argument("--dataset", default=PAPER_BAND)
    args = parser.parse_args(argv)
    if not (args.candidate / f"{args.task}.pt").is_file():
        parser.error(f"no candidate weights {args.candidate / (args.task + '.pt')}; export them "
                     f"with python -m sweeps.pretrained --task {args.task} --out {args.candidate}")
    result = compare(args.task, args.candidate, args.dataset)
    (args.candidate / f"compare_{args.task}.json").write_text(json.dumps(result, indent=1) + "\n")
    markdown = to_markdown(result)
    (args.candidate / f"compare_{args.task}.md").write_text(markdown)
    print(markdown)


if __name__ == "__main__":
    main()
