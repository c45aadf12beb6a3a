"""``python -m sweeps.placement_heatmaps`` (heatmaps kept for region rules offline), fitting
the region model on its files, and ``python -m sweeps.region_model_compare``."""

import json

import numpy as np
import pytest
import torch
from eval_run import run_eval
from heatmap_files import write_heatmaps

from cagelearn.evaluation.placement import HEATMAP_ARRAYS, load_heatmaps
from cagelearn.evaluation.region_rule import ExpectedIoURule, FittedRule, region_iou, tune_rule
from cagelearn.evaluation.shipped_region import (
    REGION_MODEL_FILE,
    ShippedRegionModel,
    shipped_networks,
    write_region_model,
)
from sweeps.placement_heatmaps import make_heatmaps, read_provenance
from sweeps.placement_levers import RegionNet, inverse_symmetry, symmetry
from sweeps.placement_levers import main as levers_main
from sweeps.region_model import main as fit_main
from sweeps.region_model_compare import main as compare_main

DATA = "data/pc_band"


def test_kept_heatmaps_are_those_eval_scores_and_fit_the_region_model(tmp_path):
    out = tmp_path / "test.npz"
    assert make_heatmaps(DATA, out, "test", n_objects=1, skip=0, seed=0, grid=24) == 1
    made = read_provenance(out)
    assert made["networks"]["sha256"] == shipped_networks().sha256
    assert (made["split"], made["grid"], made["heatmaps"]) == ("test", 24, 1)
    assert make_heatmaps(DATA, out, "test", n_objects=1, skip=0, seed=0, grid=24) == 0  # kept
    # the same base configuration and arrays as python eval.py task=placement with that seed
    r = run_eval("placement", tmp_path / "run", None, "task.grid=24", "task.n_objects=1",
                 "task.repeats=1", "task.verify_budget=0")
    ours = load_heatmaps(out)["test"][0]
    theirs = load_heatmaps(tmp_path / "run" / r["heatmaps"])["test"][0]
    assert ours.object_id == theirs.object_id and ours.in_cage.any()
    for name in HEATMAP_ARRAYS:
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name))
    # the test split of a dataset with other splits cannot fit the region model; its val can
    model = tmp_path / "region_model.json"
    with pytest.raises(ValueError, match=r"holds 'test' heatmaps of data/pc_band, whose splits "
                                         r"are \['test', 'train', 'val'\]"):
        fit_main([str(out), "--out", str(model)])
    val = tmp_path / "val.npz"
    make_heatmaps(DATA, val, "val", n_objects=1, skip=0, seed=0, grid=24)
    fitted = fit_main([str(val), "--out", str(model)])
    expected = tune_rule("fitted", load_heatmaps(val)["val"])
    assert isinstance(expected, FittedRule)
    np.testing.assert_array_equal(fitted.model.weights, expected.model.weights)
    assert fitted.fit_on["runs"] == [{"source": str(val), "data_root": DATA, "heatmaps": 1,
                                      "repeated": 0}]
    # a file of other networks, or with no record beside it, is refused by name
    record = json.loads(val.with_suffix(".json").read_text())
    record["networks"]["sha256"]["mask"] = "a" * 64
    val.with_suffix(".json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="cannot fit the shipped model"):
        fit_main([str(val), "--out", str(model)])
    val.with_suffix(".json").unlink()
    with pytest.raises(ValueError, match=r"has no val\.json beside it"):
        fit_main([str(val), "--out", str(model)])


def test_a_candidate_region_model_is_compared_paired_with_the_shipped_one(tmp_path):
    heatmaps = tmp_path / "heatmaps.npz"
    write_heatmaps(heatmaps, seed=0)  # 6 val and 4 test heatmaps
    same = compare_main([str(REGION_MODEL_FILE), str(heatmaps), str(heatmaps),
                         "--out", str(tmp_path / "same")])
    row = same["rows"][str(heatmaps)]
    assert row["n"] == 10 and row["iou_candidate"] == row["iou_shipped"]
    assert row["candidate_minus_shipped"]["mean"] == 0 and same["rows"]["all"]["n"] == 20
    # a candidate fit on the val heatmaps: its IoUs are its expected-IoU regions'
    kept = load_heatmaps(heatmaps)
    rule = tune_rule("fitted", kept["val"])
    assert isinstance(rule, FittedRule)
    candidate = tmp_path / "candidate.json"
    write_region_model(ShippedRegionModel(rule.model, rule.threshold, shipped_networks(), {}),
                       candidate)
    results = compare_main([str(candidate), str(heatmaps), "--out", str(tmp_path / "cmp")])
    row = results["rows"][str(heatmaps)]
    heats = [h for split in kept.values() for h in split]  # the files' order
    assert row["iou_candidate"] == [region_iou(ExpectedIoURule(rule.model).region(h), h.in_cage)
                                    for h in heats]
    d = row["candidate_minus_shipped"]
    assert d["mean"] == pytest.approx(np.mean(row["iou_candidate"]) - np.mean(row["iou_shipped"]))
    assert "all" not in results["rows"]
    assert (tmp_path / "cmp" / "region_model_compare.md").read_text().count("\n") == 3


def test_placement_levers_know_their_ceilings_and_find_a_separable_region(tmp_path):
    heatmaps = tmp_path / "heatmaps.npz"
    write_heatmaps(heatmaps, seed=0)  # C_cage exactly where the predicted margin is positive
    results = levers_main([str(heatmaps), "--folds", "2", "--cnn", "3",
                           "--out", str(tmp_path / "levers")])
    iou = {name: np.array(values, dtype=float) for name, values in results["iou"].items()}
    assert results["n"] == 10 and set(iou) == {
        "shipped", "oracle_size", "oracle_best_k", "refit", "quadratic", "collision_distance",
        "top_distance", "neighbour_max", "size_correction", "grid_cnn"}
    # the best top-k region is at least the top-|true| one and the shipped expected-IoU region
    assert np.all(iou["oracle_best_k"] >= iou["oracle_size"])
    assert np.all(iou["oracle_best_k"] >= iou["shipped"])
    assert np.all(iou["oracle_best_k"] >= iou["size_correction"])
    # refit on the other fold, the margin separates the region: (almost) exactly found
    assert iou["refit"].mean() > 0.95
    assert results["rows"]["refit"]["minus_what"] == "shipped"
    assert results["rows"]["quadratic"]["minus_what"] == "refit"
    cnn = results["rows"]["grid_cnn"]["minus_shipped"]  # a lever also against the default
    assert cnn["mean"] == pytest.approx(np.mean(iou["grid_cnn"] - iou["shipped"]))
    assert "minus_shipped" not in results["rows"]["refit"]  # its "minus" is already that
    assert (tmp_path / "levers" / "placement_levers.md").is_file()
    with pytest.raises(SystemExit, match="cannot make 20 folds"):
        levers_main([str(heatmaps), "--folds", "20", "--out", str(tmp_path / "x")])


def test_the_grid_cnn_starts_as_the_shipped_model_and_its_symmetries_invert():
    x = torch.randn(2, 6, 8, 8)
    np.testing.assert_array_equal(RegionNet()(x).detach().numpy(), x[:, 0].numpy())
    for k in range(8):
        assert torch.equal(symmetry(symmetry(x, k), inverse_symmetry(k)), x)
    assert len({tuple(symmetry(x, k).flatten()[:64].tolist()) for k in range(8)}) == 8
