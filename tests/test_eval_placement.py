"""``python eval.py task=placement``: last-tool placement heatmaps (paper Fig. 15)."""

import numpy as np
import pytest
from eval_run import run_eval

import cagelearn.evaluation.placement as placement
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.placement import (
    PlacementTask,
    load_heatmaps,
    placement_grid,
    rank_correlation,
)
from cagelearn.evaluation.region_rule import (
    best_mean_iou_threshold,
    compare_rules,
    region_iou,
    region_scores,
    tune_rules,
)
from cagelearn.tools import ToolKind


def test_placement_grid_marks_collisions_and_the_border():
    obj = np.array([[0.0, 0.0, 5.0]])
    fixed = np.array([[20.0, 0.0, 2.0]])
    grid = placement_grid(obj, fixed, ToolKind("disk", 1), 0.0, size=64)
    assert grid.valid.shape == (64, 64) and len(grid.tools) == 64 * 64
    gx, gy = np.meshgrid(grid.xs, grid.ys)
    expected = ((np.hypot(gx, gy) > 7) & (np.hypot(gx - 20, gy) > 4)
                & (np.abs(gx) <= 30) & (np.abs(gy) <= 30))
    np.testing.assert_array_equal(grid.valid, expected)
    assert grid.ys[0] > grid.ys[-1]  # row 0 at the top, as in the images
    np.testing.assert_allclose(grid.tools[5][-1], [grid.xs[5], grid.ys[0], 2.0])
    np.testing.assert_array_equal(grid.tools[5][0], fixed[0])


def test_region_metrics_known_answers():
    a = np.array([True, True, False, False])
    b = np.array([True, False, True, False])
    assert region_iou(a, b) == 1 / 3
    assert region_iou(a & False, b & False) is None
    assert rank_correlation(np.array([1.0, 2, 3, 4]), np.array([10.0, 20, 25, 100])) == 1.0
    assert rank_correlation(np.array([1.0, 2]), np.array([2.0, 1])) is None


def test_a_relative_threshold_fits_heatmaps_whose_p_cage_levels_differ():
    # two heatmaps that order their placements perfectly, at levels 10x apart
    truths = [np.array([True, True, False, False, False])] * 2
    scores = [np.array([0.5, 0.4, 0.1, 0.05, 0.0]), np.array([0.05, 0.04, 0.01, 0.005, 0.0])]
    absolute = best_mean_iou_threshold(scores, truths)
    assert np.mean([region_iou(s >= absolute, y) for s, y in zip(scores, truths, strict=True)]) < 1
    relative = best_mean_iou_threshold([region_scores(s, "relative") for s in scores], truths)
    assert relative == pytest.approx(0.8)  # the second-best placement's share of the best
    assert all(region_iou(region_scores(s, "relative") >= relative, y) == 1
               for s, y in zip(scores, truths, strict=True))
    np.testing.assert_array_equal(region_scores(np.zeros(3), "relative"), np.zeros(3))
    with pytest.raises(ValueError, match="threshold_mode must be one of"):
        PlacementTask(threshold_mode="ratio")
    with pytest.raises(ValueError, match=r"relative threshold must lie in \(0, 1\], got 2"):
        PlacementTask(threshold=2.0, threshold_mode="relative")


def test_a_relative_threshold_without_tuning_heatmaps_is_refused(tmp_path):
    # the pipeline's own threshold is a p_cage level, which a fraction of the maximum is not
    context = EvalContext(out_dir=tmp_path, seed=0, data_root=SHIPPED_DATASETS["pc_band"],
                          mask_model="pretrained", clearance_model="pretrained", device="cpu")
    task = PlacementTask(threshold_mode="relative", tune_split="holdout", tune_objects=6)
    with pytest.raises(ValueError, match=r"'relative' needs tuning heatmaps.*no 'holdout'"):
        task.run(context)
    with pytest.raises(ValueError, match=r"'relative' needs a threshold or tuning heatmaps.*"
                                         r"tune_objects=0"):
        PlacementTask(threshold_mode="relative")


def test_placement_heatmaps(tmp_path, tiny_checkpoints):
    r = run_eval("placement", tmp_path, tiny_checkpoints, "task.grid=16", "task.n_objects=1",
                 "task.repeats=1", "task.tune_objects=1", "task.verify_budget=40")
    assert r["placements_per_heatmap"] == 256 and len(r["objects"]) == 1
    row = r["objects"][0]
    assert 0 < row["valid_placements"] < 256
    assert 0 <= row["true_region"] <= row["valid_placements"]
    assert row["iou"] is None or 0 <= row["iou"] <= 1
    assert row["heatmap_s"] > 0 and row["all_placements_s"] > 0
    assert (tmp_path / "placement.png").stat().st_size > 10_000
    assert r["threshold_mode"] == "expected_iou" and r["threshold"] is None  # the default
    assert row["pred_region"] >= 1  # the expected-IoU region is never empty
    # every heatmap is kept: the test one gives back the row's counts, the val ones tuned
    with np.load(tmp_path / r["heatmaps"]) as kept:
        valid, idx = kept["test/0/valid"], kept["test/0/idx"]
        assert valid.shape == (16, 16) and np.array_equal(np.flatnonzero(valid), idx)
        assert int(kept["test/0/in_cage"].sum()) == row["true_region"]
        assert str(kept["test/0/object"]) == row["object"]
        caged = kept["test/0/in_cage"]  # C_cage iff the tools' clearance exceeds Q_cl by > tol
        margin = kept["test/0/eps_col"] - kept["test/0/q_cl"]
        tolerance = kept["test/0/tolerance"]
        assert np.all(margin[caged] > tolerance[caged])
        assert np.all(margin[~caged] <= tolerance[~caged])
        assert any(name.startswith("val/") for name in kept.files)
        # the verified region: real labels, within the budget, no false positives
        assert r["verify_budget"] == 40 and 1 <= row["verify_labels"] <= 40
        assert row["verify_s"] > 0 and r["median_verify_s"] == row["verify_s"]
        if row["verified_region"]:
            assert row["verified_iou"] == pytest.approx(
                row["verified_region"] / row["true_region"])  # a subset of the true region
            best = int(np.flatnonzero(idx == row["best_verified_placement"])[0])
            assert caged[best]
            assert row["best_verified_q_cl"] == kept["test/0/q_cl"][best]
            assert 0 <= row["best_verified_robust"] <= 1  # under the planner's 8 poses
            assert r["mean_best_verified_robust"] == row["best_verified_robust"]
            assert row["tightest_verified_robust"] <= row["best_verified_robust"]
        else:
            assert row["best_verified_robust"] is None and r["mean_best_verified_robust"] is None


def test_the_verified_region_of_the_shipped_networks(tmp_path):
    """The shipped networks' region verified by real labels: certified placements only (a
    subset of the true region), grown until closed, and a best placement in C_cage whose
    robustness under the planner's 8 poses is at least the tightest one's."""
    r = run_eval("placement", tmp_path, None, "task.grid=24", "task.n_objects=1",
                 "task.repeats=1", "task.verify_budget=64")
    row = r["objects"][0]
    assert r["verify_budget"] == 64 and 1 <= row["verify_labels"] <= 64
    assert row["verified_region"] >= 1 and row["verify_closed"]
    assert row["verified_iou"] == pytest.approx(row["verified_region"] / row["true_region"])
    assert r["mean_verified_iou"] == row["verified_iou"]
    kept = load_heatmaps(tmp_path / r["heatmaps"])["test"][0]
    best = int(np.flatnonzero(kept.idx == row["best_verified_placement"])[0])
    assert kept.in_cage[best] and row["best_verified_q_cl"] == kept.q_cl[best]
    assert 0 <= row["best_verified_robust"] <= 1  # the fraction of the 8 poses in C_cage
    assert row["tightest_verified_robust"] <= row["best_verified_robust"]
    assert r["mean_best_verified_robust"] == row["best_verified_robust"]


def test_placement_heatmaps_with_a_relative_threshold(tmp_path, tiny_checkpoints):
    r = run_eval("placement", tmp_path, tiny_checkpoints, "task.grid=16", "task.n_objects=1",
                 "task.repeats=1", "task.threshold_mode=relative", "task.tune_objects=1")
    assert r["threshold_mode"] == "relative" and 0 < r["threshold"] <= 1
    assert r["threshold_source"] == "val placements"
    row = r["objects"][0]
    assert row["pred_region"] >= 1  # the best placement is always in a relative region


def test_placement_heatmaps_with_the_fitted_rule(tmp_path, tiny_checkpoints):
    r = run_eval("placement", tmp_path, tiny_checkpoints, "task.grid=16", "task.n_objects=2",
                 "task.repeats=1", "task.threshold_mode=fitted", "task.tune_objects=2")
    assert r["threshold_mode"] == "fitted" and r["threshold_source"] == "val placements"
    assert r["region_model"]["features"] == ["logit_p", "logit_p_below_top", "eps_col", "margin"]
    assert 0 < r["threshold"] < 1 and len(r["region_model"]["weights"]) == 4
    # every rule tuned on the same val heatmaps and scored on the same test heatmaps; the
    # run's own region is the fitted rule's, and the expected-IoU rule tunes no threshold
    assert set(r["rules"]) == {"absolute", "relative", "fitted", "expected_iou"}
    assert r["rules"]["fitted"]["iou"] == [row["iou"] for row in r["objects"]]
    assert r["rules"]["fitted"]["threshold"] == r["threshold"]
    assert r["rules"]["expected_iou"]["threshold"] is None
    # the kept heatmaps rescore every rule to the same IoUs without labelling again
    kept = load_heatmaps(tmp_path / r["heatmaps"])
    assert [len(kept["val"]), len(kept["test"])] == [2, 2]
    assert [h.object_id for h in kept["test"]] == [row["object"] for row in r["objects"]]
    rescored = compare_rules(tune_rules(kept["val"], "fitted"), kept["test"])
    assert {mode: v["iou"] for mode, v in rescored.items()} == {
        mode: v["iou"] for mode, v in r["rules"].items()}


def test_an_incomplete_heatmaps_file_is_refused_by_name(tmp_path):
    path = tmp_path / "heatmaps.npz"
    np.savez(path, **{"test/0/object": np.array("a"), "test/0/valid": np.ones((2, 2), bool)})
    with pytest.raises(ValueError, match=r"heatmaps.npz lacks 'test/0/idx'"):
        load_heatmaps(path)
    np.savez(path, p_cage=np.zeros(3))  # some other .npz
    with pytest.raises(ValueError, match=r"holds 'p_cage', not a <split>/<i>/<array> key"):
        load_heatmaps(path)


def test_the_model_rules_refuse_a_threshold_and_other_networks_without_tuning(
        tmp_path, tiny_checkpoints):
    with pytest.raises(ValueError, match=r"'fitted' takes its rule from a region model.*0\.3"):
        PlacementTask(threshold_mode="fitted", threshold=0.3)
    # without tuning heatmaps the shipped region model, which reads the shipped networks only
    context = EvalContext(out_dir=tmp_path, seed=0, data_root=SHIPPED_DATASETS["pc_band"],
                          mask_model=tiny_checkpoints["mask"],
                          clearance_model=tiny_checkpoints["clearance"], device="cpu")
    for task in (PlacementTask(), PlacementTask(tune_split=None, tune_objects=6)):
        with pytest.raises(ValueError, match=rf"shipped networks only, but models.mask="
                                             rf"{tiny_checkpoints['mask']}.*task.tune_objects=N"):
            task.run(context)
    assert not (tmp_path / "results.json").exists()


def test_a_stale_shipped_region_model_is_refused_only_where_it_is_needed(tmp_path, monkeypatch):
    """Networks retrained since the region model was fit: a run without tuning heatmaps fails,
    one with them (which makes the heatmaps that refit it) leaves the stale model out."""
    def stale():
        raise ValueError("region_model.json was fit for other networks: refit it")

    monkeypatch.setattr(placement, "load_region_model", stale)
    context = EvalContext(out_dir=tmp_path, seed=0, data_root=SHIPPED_DATASETS["pc_band"],
                          mask_model="pretrained", clearance_model="pretrained", device="cpu")
    task = PlacementTask(tune_objects=6)
    assert task._shipped_region_model(context, needed=False) is None
    with pytest.raises(ValueError, match="refit it"):
        task._shipped_region_model(context, needed=True)


def test_skipped_objects_continue_the_ranking_and_too_many_are_refused(tmp_path):
    """``skip_objects=k`` gives the objects ranked after the first ``k`` (a fresh set), and a
    skip past every ranked object or of a bad value is refused, naming it."""
    context = EvalContext(out_dir=tmp_path, seed=0, data_root=SHIPPED_DATASETS["pc_band"],
                          mask_model="pretrained", clearance_model="pretrained", device="cpu")
    task = PlacementTask()
    ranked = [s.record.id for s in task._scenes(context, "test", 100)]
    assert len(ranked) >= 3
    assert [s.record.id for s in task._scenes(context, "test", 2, skip=1)] == ranked[1:3]
    with pytest.raises(ValueError, match=rf"skip_objects={len(ranked)} passes over all "
                                         rf"{len(ranked)} 'test' objects"):
        task._scenes(context, "test", 1, skip=len(ranked))
    with pytest.raises(ValueError, match="skip_objects must be an int >= 0, got -1"):
        PlacementTask(skip_objects=-1)
