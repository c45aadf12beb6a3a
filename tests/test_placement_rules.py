"""``python -m sweeps.placement_rules``: every region rule rescored from kept heatmaps."""

import json

import numpy as np

from sweeps.placement_rules import main


def _write_heatmaps(path, seed):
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


def test_rules_are_rescored_and_compared_paired(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    _write_heatmaps(run / "heatmaps.npz", seed=0)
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
