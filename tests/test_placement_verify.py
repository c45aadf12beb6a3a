"""``python -m sweeps.placement_verify``: verified regions at several budgets from kept heatmaps."""

import json

import numpy as np
import pytest

from sweeps.placement_verify import main

SIZE = 20


def write_blob_heatmaps(path, n: int = 3) -> None:
    """Test heatmaps on a 20 x 20 grid whose true region is a 5 x 5 block and whose network
    is sure of only its middle 3 x 3: the predicted region misses the block's edge."""
    rows, cols = np.divmod(np.arange(SIZE * SIZE), SIZE)
    arrays = {}
    for i in range(n):
        r0, c0 = 5 + 3 * i, 6 + 2 * i
        true = (np.abs(rows - r0) <= 2) & (np.abs(cols - c0) <= 2)
        sure = (np.abs(rows - r0) <= 1) & (np.abs(cols - c0) <= 1)
        margin = np.where(true, 1.0, -1.0)
        eps = np.full(SIZE * SIZE, 2.0)
        key = f"test/{i}"
        arrays |= {f"{key}/object": np.array(f"blob-{i}"),
                   f"{key}/valid": np.ones((SIZE, SIZE), bool),
                   f"{key}/idx": np.arange(SIZE * SIZE),
                   f"{key}/p_cage": np.where(sure, 0.95, 0.01),
                   f"{key}/q_net": np.where(sure, eps - 1.3, eps + 1.0), f"{key}/eps_col": eps,
                   f"{key}/tolerance": np.full(SIZE * SIZE, 0.3), f"{key}/in_cage": true,
                   f"{key}/q_cl": np.where(true, eps - margin - 0.3, np.nan)}
    np.savez(path, **arrays)


def test_verification_recovers_the_whole_block_within_its_budget(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write_blob_heatmaps(run / "heatmaps.npz")
    out = tmp_path / "out"
    scored = main([str(run), "--budgets", "16", "64", "--out", str(out)])[str(run)]
    assert set(scored) == {"0", "16", "64"}
    assert scored["0"]["mean_iou"] < 1 and scored["0"]["minus_unverified"] is None
    # 64 labels cover the 5 x 5 block and its ring (49 placements): exact and closed
    assert scored["64"]["iou"] == [1.0, 1.0, 1.0]
    assert scored["64"]["median_labels"] == 49 and scored["64"]["closed"] == 3
    assert scored["64"]["minus_unverified"]["mean"] == pytest.approx(1 - scored["0"]["mean_iou"])
    # 16 labels certify part of it: a subset, never more than the budget
    assert all(0 < v < 1 for v in scored["16"]["iou"]) and scored["16"]["median_labels"] == 16
    assert scored["16"]["closed"] == 0
    assert json.loads((out / "placement_verify.json").read_text())[str(run)]["64"]["n"] == 3
    assert "| 64 |" in (out / "placement_verify.md").read_text()


def test_a_run_without_the_split_is_refused(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write_blob_heatmaps(run / "heatmaps.npz")
    with pytest.raises(ValueError, match="keeps no 'val' heatmaps"):
        main([str(run), "--split", "val", "--out", str(tmp_path / "out")])


def test_a_single_heatmap_is_refused_rather_than_given_no_interval(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    write_blob_heatmaps(run / "heatmaps.npz", n=1)
    with pytest.raises(ValueError, match=r"budget 0: 1 of 1 heatmaps .* at least 2"):
        main([str(run), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()
