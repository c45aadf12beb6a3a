"""``python -m sweeps.placement_rules``: every region rule rescored from kept heatmaps."""

import json

from heatmap_files import write_heatmaps

from sweeps.placement_rules import main


def test_rules_are_rescored_and_compared_paired(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write_heatmaps(run / "heatmaps.npz", seed=0)
    out = tmp_path / "out"
    results = main([str(run), "--curve", "3", "10", "--repeats", "2", "--out", str(out)])
    scored = results["runs"][str(run)]
    assert set(scored) == {"absolute", "relative", "fitted", "expected_iou"}
    assert min(scored["expected_iou"]["iou"]) > 0.95 and min(scored["fitted"]["iou"]) > 0.95
    assert scored["expected_iou"]["minus_reference"]["mean"] == 0
    assert scored["absolute"]["minus_reference"]["high"] < 0  # p_cage alone cannot find them
    assert scored["absolute"]["minus_reference"]["n"] == 4
    # the curve keeps the counts below the run's 6 tuning heatmaps
    assert list(results["tuning_curves"][str(run)]) == [3]
    assert json.loads((out / "placement_rules.json").read_text())["reference"] == "expected_iou"
    assert "| 3 |" in (out / "placement_rules.md").read_text()


def test_the_shipped_region_model_is_scored_beside_the_tuned_rules(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write_heatmaps(run / "heatmaps.npz", seed=1)
    out = tmp_path / "out"
    scored = main([str(run), "--shipped", "--out", str(out)])["runs"][str(run)]
    assert set(scored) == {"absolute", "relative", "fitted", "expected_iou",
                           "expected_iou_shipped", "fitted_shipped"}
    assert scored["expected_iou_shipped"]["threshold"] is None
    assert scored["fitted_shipped"]["minus_reference"]["n"] == 4
    assert "expected_iou_shipped − expected_iou" in (out / "placement_rules.md").read_text()
