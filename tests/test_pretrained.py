"""The shipped networks: checksums, the model cards' check metric, bad files, eval.py defaults."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from eval_run import run_eval

import cagelearn.checkpoints as checkpoints
from cagelearn.checkpoints import (
    PRETRAINED_DIR,
    load_calibration,
    load_encoder,
    load_model,
    pretrained_file,
    pretrained_manifest,
    sha256_of,
)
from cagelearn.evaluation.shipped_region import load_region_model
from cagelearn.models.scores import split_scores
from cagelearn.pipeline import CagePipeline
from sweeps.pretrained import DATASETS

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("mask", "clearance", "vae")
WEIGHTS_BUDGET = 10_000_000  # bytes, all shipped weights together


def test_manifest_lists_every_network_within_the_size_budget() -> None:
    files = pretrained_manifest()["files"]
    assert set(files) == set(TASKS)
    assert sum(entry["bytes"] for entry in files.values()) <= WEIGHTS_BUDGET
    for task, entry in files.items():
        path = PRETRAINED_DIR / entry["file"]
        assert path.stat().st_size == entry["bytes"]
        assert sha256_of(path) == entry["sha256"]
        assert (PRETRAINED_DIR / entry["card"]).is_file()
        assert entry["dataset"]["root"] == DATASETS[task]
        if task != "vae":
            assert entry["global_step"] >= 5000  # >= 10x the 500-step smoke budget


@pytest.mark.parametrize("task", TASKS)
def test_shipped_weights_reproduce_the_cards_check_metric(task: str) -> None:
    check = pretrained_manifest()["files"][task]["check"]
    model = load_model("pretrained", task)
    found = split_scores(task, model, ROOT / check["root"])["all"][check["metric"]]
    assert found == pytest.approx(check["value"], rel=1e-4, abs=1e-4)


def test_pretrained_pipeline_is_calibrated_to_the_natural_prevalence() -> None:
    pipe = CagePipeline.from_pretrained()
    calibration = load_calibration("pretrained")
    assert pipe.calibration == calibration and calibration is not None
    assert pipe.threshold == calibration.threshold
    assert 0 < calibration.prevalence < 0.05  # the sampler's natural C_cage rate
    ring = np.array([[8.0 * np.cos(a), 8.0 * np.sin(a), 2.0]
                     for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    centre = np.array([[0.0, 0.0, 6.0]])
    far = ring[:4] + np.array([20.0, 0.0, 0.0])
    p_cage, _ = pipe.evaluate_batch(centre, [ring, far])
    assert p_cage[0] > p_cage[1]  # a closed ring of tools around the object against 4 far away


def test_shipped_vae_encodes_object_images() -> None:
    encode = load_encoder()
    codes = encode(np.zeros((2, 256, 256), np.float32))
    assert codes.shape == (2, 128) and np.all(np.isfinite(codes))


@pytest.fixture
def pretrained_copy(tmp_path, monkeypatch) -> Path:
    """The shipped weights copied to ``tmp_path``, which the loader then reads."""
    folder = tmp_path / "pretrained"
    shutil.copytree(PRETRAINED_DIR, folder)
    monkeypatch.setattr(checkpoints, "PRETRAINED_DIR", folder)
    monkeypatch.setattr(checkpoints, "PRETRAINED_MANIFEST", folder / "manifest.json")
    return folder


def test_tampered_truncated_or_missing_weights_name_the_file(pretrained_copy: Path) -> None:
    path = pretrained_copy / "mask.pt"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"mask\.pt does not match its sha256") as error:
        pretrained_file("mask")
    message = str(error.value)
    assert "git checkout" in message and "sweeps.pretrained --task mask" in message
    path.write_bytes(bytes(data[: len(data) // 3]))
    with pytest.raises(ValueError, match="truncated or changed"):
        load_model("pretrained", "mask")
    path.unlink()
    with pytest.raises(FileNotFoundError, match=r"mask\.pt is missing"):
        CagePipeline.from_pretrained()


def test_a_wrong_kind_checkpoint_as_a_default_override_is_refused_by_name(tmp_path) -> None:
    clearance = pretrained_file("clearance")
    run = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "task=placement", f"hydra.run.dir={tmp_path}",
         f"models.mask={clearance}", "task.n_objects=1", "task.grid=8"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert run.returncode == 1
    assert f"{clearance}' holds a 'clearance' model, expected 'mask'" in run.stdout + run.stderr
    assert not (tmp_path / "results.json").exists()


# every eval task with the defaults (the shipped networks and VAE), tiny sizes
FRESH_CLONE_TASKS = {
    "placement": ["task.grid=16", "task.n_objects=1", "task.repeats=1"],
    "trajectory": ["task.steps=6"],
    "escape": ["task.objects=[disk]", "task.n_configs=2", "task.trials=3", "task.t_max=1.0"],
    "timing": ["task.batch=20", "task.singles=5", "task.repeats=1", "task.grid_configs=5",
               "task.cage_configs=2", "task.rrt_configs=1", "task.rrt_iterations=300"],
    "noise": ["task.n_queries=2", "task.n_rotations=12", "task.salt_pepper=[0.1]",
              "task.blur=[21]"],
    "acquisition": ["task.n_queries=2", "task.n_rotations=24",
                    "task.budget={n_samples:300,n_verify:6,refine_rounds:1}"],
}


@pytest.mark.parametrize("task", sorted(FRESH_CLONE_TASKS))
def test_every_eval_task_runs_on_the_shipped_networks(task: str, tmp_path) -> None:
    results = run_eval(task, tmp_path, None, *FRESH_CLONE_TASKS[task])
    assert results
    config = (tmp_path / ".hydra" / "config.yaml").read_text()
    assert "mask: pretrained" in config and "clearance: pretrained" in config
    if task == "placement":  # no tuning heatmaps: the region model shipped with the networks
        assert results["threshold_source"] == "shipped region model"
        assert results["region_model"] == load_region_model().model.to_dict()
        assert "val/0/p_cage" not in np.load(tmp_path / results["heatmaps"]).files
        row = results["objects"][0]  # the region states how sure it is
        assert 0 < row["expected_iou"] <= 1
        assert row["weak_region"] == (row["expected_iou"] < 0.4)


def test_a_photo_query_runs_on_the_defaults(tmp_path) -> None:
    run_eval("acquisition", tmp_path, None, f"query={ROOT / 'tests/data/drill_photo.jpg'}",
             "task.n_rotations=24", "task.budget={n_samples:300,n_verify:6,refine_rounds:1}")
    proposals = json.loads((tmp_path / "proposals.json").read_text())
    assert proposals["proposals"]


def test_the_candidate_comparison_knows_which_way_each_metric_is_better() -> None:
    from sweeps.compare_pretrained import compare_rows, to_markdown

    shipped = {"test all auroc": 0.98, "held-out meshes cage mse": 0.004,
               "natural test ECE (calibrated)": 0.002, "test mesh ap": 0.97}
    candidate = {"test all auroc": 0.99, "held-out meshes cage mse": 0.005,
                 "natural test ECE (calibrated)": 0.001, "test mesh ap": 0.97}
    rows, wins = compare_rows(shipped, candidate)
    assert [r["better"] for r in rows] == ["candidate", "shipped", "candidate", "tie"]
    assert wins == 2
    table = to_markdown({"task": "mask", "candidate": "c", "dataset": "d", "rows": rows,
                         "candidate_wins": wins, "rows_compared": len(rows)})
    assert "better on 2 of 4 rows" in table and "| test all auroc | 0.9800 | 0.9900 |" in table


def test_the_natural_ap_bootstrap_of_a_network_against_itself_is_zero() -> None:
    """Shipped against shipped on the shipped data's natural test split: the same AP and
    interval for both, a paired difference of exactly 0, the same draws for both."""
    from cagelearn.data.datamodule import CageDataModule
    from sweeps.compare_pretrained import (
        natural_ap_bootstrap,
        natural_test_predictions,
        to_markdown,
    )
    from sweeps.pretrained import SHIPPED

    data = CageDataModule(root=str(ROOT / SHIPPED), task="mask", seed=0)
    natural = natural_test_predictions(load_model("pretrained", "mask"), data)
    boot = natural_ap_bootstrap(natural, natural)
    assert boot["shipped"] == boot["candidate"]
    assert boot["candidate_minus_shipped"] == {"value": 0.0, "low": 0.0, "high": 0.0,
                                               "undefined": 0}
    assert boot["shipped"]["low"] < boot["shipped"]["value"] < boot["shipped"]["high"]
    assert 0 < boot["cages"] < boot["configurations"] and boot["objects"] >= 2
    table = to_markdown({"task": "mask", "candidate": "c", "dataset": "d", "rows": [],
                         "candidate_wins": 0, "rows_compared": 0,
                         "natural_test_ap_bootstrap": boot})
    assert f"over the {boot['objects']} test objects" in table


def test_the_near_boundary_set_straddles_c_cage_and_scores_both_networks() -> None:
    """The cards' near-boundary set on the shipped data: one-tool moves of the C_cage test
    configurations, labelled, land on both sides of C_cage; the same set is made again from
    scratch; the shipped networks score finite values on it."""
    from sweeps.pretrained import SHIPPED, near_boundary_scores, near_boundary_set

    root = str(ROOT / SHIPPED)
    near_boundary_set.cache_clear()
    first = near_boundary_set(root)
    near_boundary_set.cache_clear()
    again = near_boundary_set(root)
    in_cage = np.concatenate([item.in_cage for item in first])
    assert 0 < in_cage.mean() < 1
    assert all(np.array_equal(item.in_cage, item.depth > 1) for item in first)
    assert all(np.array_equal(a.in_cage, b.in_cage) and np.array_equal(a.depth, b.depth)
               for a, b in zip(first, again, strict=True))
    mask = near_boundary_scores("mask", load_model("pretrained", "mask"), root)["all"]
    assert mask["n"] == in_cage.size and 0.5 < mask["auroc"] <= 1
    clearance = near_boundary_scores("clearance", load_model("pretrained", "clearance"), root)
    assert clearance["cage"]["n"] == int(in_cage.sum()) and np.isfinite(clearance["cage"]["mse"])



@pytest.fixture(scope="module")
def shipped_depth_scores() -> tuple:
    """``sweeps.cage_depth.network_scores`` of the shipped mask network on the shipped data."""
    from sweeps.cage_depth import network_scores
    from sweeps.pretrained import SHIPPED

    return network_scores("pretrained", str(ROOT / SHIPPED))


def test_cage_depth_bins_rank_each_depth_of_cage_against_every_escape(
        tmp_path, shipped_depth_scores) -> None:
    """Cages fall into the bin of their depth and escapes into none; on the shipped data both
    sets' bins together hold every cage once, each bin is scored against all the escapes, and
    the table and plot are written."""
    from sweeps.cage_depth import depth_bins, plot, to_markdown
    from sweeps.pretrained import SHIPPED

    depth = np.array([0.0, 0.0, 0.4, 1.2, 1.5, 1.8, 2.5, 4.0, 7.0])
    bins = depth_bins(depth)
    assert [int(members.sum()) for _, members in bins] == [2, 1, 1, 1, 1]
    assert not any(members[:3].any() for _, members in bins)
    results = {"pretrained": shipped_depth_scores[0]}
    for rows in results["pretrained"].values():
        total = rows["all"]["n"]
        cages = round(total * rows["all"]["cage_fraction"])
        assert sum(rows[name]["cages"] for name, _ in bins) == cages > 0
        assert all(rows[name]["n"] == total - cages + rows[name]["cages"] for name, _ in bins)
    plot(results, tmp_path / "depth.png")
    assert (tmp_path / "depth.png").stat().st_size > 0
    assert "| (1, 1.5] |" in to_markdown(results, SHIPPED)


def test_finer_labels_reproduce_the_dataset_at_factor_one_and_only_add_cages(
        shipped_depth_scores) -> None:
    """Relabelling at the dataset's own resolution gives its labels back; on a grid twice as
    fine no shallow cage becomes an escape, and the network is scored against the new labels."""
    from sweeps.cage_depth import finer_in_cage, finer_label_scores
    from sweeps.pretrained import SHIPPED

    root = str(ROOT / SHIPPED)
    results, out, targets = shipped_depth_scores
    in_cage = targets["in_cage"] > 0.5
    items = np.concatenate([np.flatnonzero(in_cage)[:5], np.flatnonzero(~in_cage)[:5],
                            np.flatnonzero(~in_cage & (targets["depth"] > 0))[:5]])
    assert np.array_equal(finer_in_cage(root, items, 1.0), in_cage[items])
    report = finer_label_scores({"pretrained": results}, {"pretrained": out}, targets, root, 2.0,
                                np.random.default_rng(0))
    assert report["cages of depth <= 1.5"]["n"] > 0
    assert report["cages of depth <= 1.5"]["now escapes"] == 0
    assert report["escapes of depth > 0"]["n"] == int((~in_cage & (targets["depth"] > 0)).sum())
    assert 0 < report["pretrained"]["natural AP, finer labels"] <= 1


def test_anneal_stage_composes_a_warm_started_cosine_run(tmp_path) -> None:
    """The anneal stage's overrides compose with conf/train.yaml: a warm start from the first
    stage's run directory, the cosine schedule at the anneal's lr, all its steps (no early
    stopping), the first stage's data and seed."""
    from hydra import compose, initialize_config_dir

    from sweeps.pretrained import ANNEAL, anneal_overrides

    anneal = ANNEAL["mask"]
    overrides = anneal_overrides("mask", "data/pc_band", tmp_path / "mask_anneal",
                                 Path("runs/mask"), anneal)
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=[o for o in overrides if not o.startswith("hydra.")])
    assert cfg.init_from == "runs/mask" and cfg.model.lr_schedule == "cosine"
    assert cfg.model.lr == anneal.lr and cfg.trainer.max_steps == anneal.steps
    assert cfg.model.loss == anneal.loss and cfg.callbacks.early_stopping is None
    assert cfg.seed == 0
    assert cfg.data.root == "data/pc_band"


def test_symmetrise_sets_the_views_refits_the_calibration_and_is_reused(tmp_path) -> None:
    """``sweeps.pretrained.symmetrise`` writes the weights with their evaluation views, the
    mask network's calibration refit for them (in the file and in ``calibration.json``) and
    its natural test metrics; a rerun on the same source reuses the folder."""
    from sweeps.pretrained import symmetrise

    source = PRETRAINED_DIR / "mask.pt"
    target = symmetrise("mask", source, 2, "data/pc_band", tmp_path / "mask_views2")
    assert load_model(target, "mask").hparams.symmetry_views == 2
    calibration = load_calibration(target)
    assert calibration.to_dict() == json.loads((tmp_path / "mask_views2" /
                                                "calibration.json").read_text())
    assert calibration != load_calibration(source)
    metrics = json.loads((tmp_path / "mask_views2" / "metrics.json").read_text())
    assert metrics["source"] == str(source) and metrics["symmetry_views"] == 2
    assert 0 < metrics["test/natural_ap"] <= 1
    written = target.stat().st_mtime_ns
    assert symmetrise("mask", source, 2, "data/pc_band", tmp_path / "mask_views2") == target
    assert target.stat().st_mtime_ns == written
