"""The shipped placement region model (``pretrained/region_model.json``) and
``python -m sweeps.region_model``, which fits it on kept val heatmaps."""

import json

import numpy as np
import pytest
from heatmap_files import write_heatmaps

from cagelearn.evaluation.placement import load_heatmaps
from cagelearn.evaluation.region_rule import (
    ExpectedIoURule,
    FittedRule,
    RegionModel,
    tune_rule,
)
from cagelearn.evaluation.shipped_region import (
    REFIT_COMMAND,
    NetworkIdentity,
    ShippedRegionModel,
    are_shipped,
    load_region_model,
    shipped_networks,
    write_region_model,
)
from sweeps.region_model import main


def _run(root, name, mask="pretrained", data_root="data/pc_band", seed=0):
    """A fake ``eval.py task=placement`` run folder: its config and synthetic heatmaps."""
    run = root / name
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text(
        f"data_root: {data_root}\nmodels:\n  mask: {mask}\n  clearance: pretrained\n"
        "  symmetry_views: null\n")
    write_heatmaps(run / "heatmaps.npz", seed)
    return run


def test_the_shipped_region_model_is_fit_for_the_shipped_networks_on_val_heatmaps():
    shipped = load_region_model()  # refused if the weights changed since it was fit
    assert shipped.networks == shipped_networks()
    assert shipped.fit_on["split"] == "val" and shipped.fit_on["heatmaps"] >= 40
    assert isinstance(shipped.rule("expected_iou"), ExpectedIoURule)
    assert shipped.rule("fitted").threshold == shipped.fitted_threshold
    assert are_shipped("pretrained", "pretrained", None)
    assert are_shipped("pretrained", "pretrained", shipped.networks.symmetry_views)
    assert not are_shipped("pretrained", "pretrained", 1)
    assert not are_shipped("runs/mask.ckpt", "pretrained", None)


def test_a_region_model_round_trips_and_a_bad_one_is_refused_by_name(tmp_path):
    shipped = load_region_model()
    again = ShippedRegionModel.from_dict(json.loads(json.dumps(shipped.to_dict())))
    x = np.random.default_rng(0).normal(size=(50, 4))
    np.testing.assert_array_equal(again.model.probability(x), shipped.model.probability(x))
    data = shipped.model.to_dict()
    with pytest.raises(ValueError, match=r"features \['logit_p'\]"):
        RegionModel.from_dict({**data, "features": ["logit_p"]})
    with pytest.raises(ValueError, match="'weights' must be 4 finite numbers"):
        RegionModel.from_dict({**data, "weights": [1.0, 2.0]})
    with pytest.raises(ValueError, match="scales must be positive"):
        RegionModel.from_dict({**data, "scale": [1.0, 0.0, 1.0, 1.0]})
    with pytest.raises(ValueError, match="bias must be a finite number"):
        RegionModel.from_dict({**data, "bias": "x"})
    with pytest.raises(ValueError, match="gives the rules"):
        shipped.rule("absolute")
    # fit for other networks: refused, naming both and the command that refits it
    other = ShippedRegionModel(shipped.model, shipped.fitted_threshold,
                               NetworkIdentity({"mask": "a" * 64, "clearance": "b" * 64}, 8), {})
    path = tmp_path / "region_model.json"
    write_region_model(other, path)
    with pytest.raises(ValueError, match=rf"'aaaaaaaaaaaa'.*refit it with {REFIT_COMMAND}"):
        load_region_model(path)
    path.write_text("[]")
    with pytest.raises(ValueError, match="is not a region model"):
        load_region_model(path)
    with pytest.raises(FileNotFoundError, match="missing"):
        load_region_model(tmp_path / "absent.json")


def test_sweeps_region_model_fits_the_val_heatmaps_of_shipped_networks_once(tmp_path):
    first = _run(tmp_path, "a", seed=0)
    other_dataset = _run(tmp_path, "b", data_root="data/other", seed=1)
    out = tmp_path / "region_model.json"
    fitted = main([str(first), str(first), str(other_dataset), "--out", str(out)])
    # the same object of the same dataset once; the test heatmaps never read
    assert [r["heatmaps"] for r in fitted.fit_on["runs"]] == [6, 0, 6]
    assert [r["repeated"] for r in fitted.fit_on["runs"]] == [0, 6, 0]
    val = load_heatmaps(first / "heatmaps.npz")["val"] + load_heatmaps(
        other_dataset / "heatmaps.npz")["val"]
    expected = tune_rule("fitted", val)
    assert isinstance(expected, FittedRule)
    np.testing.assert_array_equal(fitted.model.weights, expected.model.weights)
    assert fitted.fitted_threshold == expected.threshold
    assert fitted.fit_on["heatmaps"] == 12 and fitted.networks == shipped_networks()
    assert load_region_model(out).to_dict() == fitted.to_dict()
    # heatmaps of other networks, or of the test split, cannot fit it
    foreign = _run(tmp_path, "c", mask="runs/mask.ckpt")
    with pytest.raises(ValueError, match=r"ran models.mask=runs/mask.ckpt, not the shipped"):
        main([str(foreign), "--out", str(out)])
    with pytest.raises(SystemExit, match="never on the test split"):
        main([str(first), "--split", "test", "--out", str(out)])
    with pytest.raises(ValueError, match="has no 'holdout' heatmaps"):
        main([str(first), "--split", "holdout", "--out", str(out)])
