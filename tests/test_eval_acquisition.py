"""``python eval.py task=acquisition``: Table 2 with re-ranking, proposals for a photo, errors
(real shipped data, tiny trained networks, a tiny untrained VAE)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
PHOTO = ROOT / "tests" / "data" / "drill_photo.jpg"


def eval_py(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "task=acquisition", f"hydra.run.dir={tmp_path}",
         "num_threads=1", *overrides],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )


def models(ckpts: dict[str, Path]) -> list[str]:
    return [f"models.mask={ckpts['mask']}", f"models.clearance={ckpts['clearance']}"]


@pytest.fixture(scope="module")
def tiny_vae(tmp_path_factory) -> Path:
    """An untrained small VAE checkpoint in the layout ``train.py`` writes."""
    from cagelearn.models.vae import VAELitModule

    torch.manual_seed(0)
    module = VAELitModule(width=2, max_channels=4, fc_dim=16)
    path = tmp_path_factory.mktemp("vae") / "vae.ckpt"
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)},
               path)
    return path


SMALL_BUDGET = "task.budget={n_samples:300,n_verify:6,refine_rounds:1,refine_children:8}"
"""A small planner budget (the other budget fields keep their defaults)."""


def test_table2_with_every_metric_reranking_and_the_planner(tmp_path, tiny_checkpoints,
                                                           tiny_vae):
    run = eval_py(tmp_path, *models(tiny_checkpoints), "task.n_queries=2",
                  "task.n_rotations=24", f"task.vae={tiny_vae}", SMALL_BUDGET)
    assert run.returncode == 0, run.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    table = results["table2"]
    assert set(table) == {"vae", "hausdorff", "hamming", "random", "rerank_retrieval",
                          "rerank_clearance", "planner"}
    for name, row in table.items():
        assert row["n_queries"] == 2
        assert 0 <= row["cage_top1"] <= 100 and 0 <= row["cage_top25"] <= 100
        if not name.startswith("rerank") and name != "planner":
            assert 0 <= row["cf_top1"] <= 100 and 0 <= row["cf_top5"] <= 100
    assert table["planner"]["cage_top1"] == 100.0  # both shipped test objects get a cage
    vs = results["planner_vs"]
    assert set(vs) == set(table) - {"planner"}
    for row in vs.values():
        assert row["n_objects"] <= 2
        if row["n_objects"]:
            assert row["planner_median_q_cl"] is not None and row["planner_missing"] == 0
    assert results["n_known"] > 0 and len(results["queries"]) == 2
    markdown = (tmp_path / "acquisition_table2.md").read_text()
    assert "| rerank_retrieval | — | — |" in markdown and "| planner | — | — |" in markdown
    assert "median Q_cl in C_cage top 1" in markdown
    csv_lines = (tmp_path / "acquisition_table2.csv").read_text().splitlines()
    assert csv_lines[0].startswith("method,cf_top1,cf_top1_low,cf_top1_high")
    assert len(csv_lines) == 8
    assert (tmp_path / "acquisition_fig18.png").stat().st_size > 10_000
    check_intervals(results, markdown, tmp_path)


def check_intervals(results: dict, markdown: str, out: Path) -> None:
    """Table 2's bootstrap intervals and paired differences in results.json and the tables."""
    boot = results["bootstrap"]
    assert boot["n_resamples"] == 2000 and boot["confidence"] == 0.95
    assert boot["seed"][0] == 0 and boot["n_queries"] == 2
    table, intervals = results["table2"], results["table2_intervals"]
    assert set(intervals) == set(table)
    for name, by_key in intervals.items():
        assert "qcl_cage_top1_median" not in by_key
        for key, iv in by_key.items():
            if iv["value"] is None:  # e.g. collision-free columns of re-ranking and the planner
                assert np.isnan(table[name][key]) and iv["low"] is None
                continue
            assert iv["value"] == table[name][key]
            assert iv["low"] <= iv["value"] <= iv["high"] or iv["undefined"] > 0
    cage = intervals["planner"]["cage_top1"]
    assert cage == {"value": 100.0, "low": 100.0, "high": 100.0, "undefined": 0}
    assert "100.0 [100.0, 100.0]" in markdown and "percentile bootstrap" in markdown
    pairs = results["table2_paired"]
    assert len(pairs) == 21 * 2 and {p["column"] for p in pairs} == {"cage_top1", "qcl_top1"}
    first = pairs[0]
    assert (first["a"], first["b"], first["column"]) == ("vae", "hausdorff", "cage_top1")
    assert first["difference"] == table["vae"]["cage_top1"] - table["hausdorff"]["cage_top1"]
    rerank = next(p for p in pairs if p["a"] == "rerank_retrieval" and p["b"] == "planner"
                  and p["column"] == "cage_top1")
    assert rerank["text"].endswith("resolved") and isinstance(rerank["resolved"], bool)
    paired_md = (out / "acquisition_table2_paired.md").read_text()
    assert "| vae − hausdorff |" in paired_md and first["text"] in paired_md
    assert "acquisition_table2_paired.md" in results["files"]


def test_photo_proposals_by_retrieval(tmp_path, tiny_checkpoints):
    run = eval_py(tmp_path, *models(tiny_checkpoints), f"query={PHOTO}", "task.proposer=retrieval",
                  "task.photo_metric=hamming", "task.n_rotations=24", "task.n_proposals=4")
    assert run.returncode == 0, run.stderr[-3000:]
    proposals = json.loads((tmp_path / "proposals.json").read_text())
    assert len(proposals["object_disks"]) > 10 and proposals["proposer"] == "retrieval"
    assert len(proposals["proposals"]) == 4
    first = proposals["proposals"][0]
    assert first["rank"] == 1 and len(first["tool_disks"]) >= 3
    assert all(len(d) == 3 for d in first["tool_disks"])
    assert set(first["network"]) == {"p_cage", "q_cl"} and "in_cage" in first["labeller"]
    free = [not p["labeller"]["collision"] for p in proposals["proposals"]]
    assert free == sorted(free, reverse=True)  # collision-free proposals first
    assert (tmp_path / "proposals.png").stat().st_size > 10_000


def check_planned(tmp_path: Path, n_expected: int) -> dict:
    """proposals.json of a planner run: every proposal verified, re-checked by the labeller."""
    from cagelearn.caging import label

    content = json.loads((tmp_path / "proposals.json").read_text())
    assert content["proposer"] == "planner"
    top = content["proposals"][0]
    # query mode shakes the best proposals: a weak best is said, never shown like a good one
    assert top["hold_rate"]["trials"] == content["settings"]["hold_trials"]
    assert top["weak"] == (top["hold_rate"]["rate"] < 0.5)
    assert content["reason"] is None if not top["weak"] else content["reason"].startswith(
        "weak cage: the best verified cage holds the object in only")
    assert len(content["proposals"]) == n_expected
    obj = np.array(content["object_disks"])
    for rank, p in enumerate(content["proposals"], start=1):
        assert p["rank"] == rank and p["verified"] and p["certificate"]["in_cage"]
        cert = p["certificate"]
        again = label(obj, np.array(p["tool_disks"]), cells_per_radius=cert["cells_per_radius"])
        assert again.q_cl == cert["q_cl"] and again.in_cage
        assert p["robustness"]["n_poses"] == 8
    assert (tmp_path / "proposals.png").stat().st_size > 10_000
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["n_proposals"] == n_expected and results["best"]["certificate"]["in_cage"]
    return content


def test_photo_proposals_by_the_planner_need_no_networks(tmp_path):
    run = eval_py(tmp_path, f"query={PHOTO}", "task.n_rotations=24", "task.n_proposals=3",
                  SMALL_BUDGET, "models.mask=/nonexistent", "models.clearance=/nonexistent")
    assert run.returncode == 0, run.stderr[-3000:]
    content = check_planned(tmp_path, 3)
    assert content["input_frame"]["kind"] == "image" and content["pixels_per_unit"] > 1


@pytest.mark.parametrize("suffix", [".json", ".npy"])
def test_polygon_proposals(tmp_path, suffix):
    hook = np.array([[0, 0], [30, 0], [30, 30], [22, 30], [22, 8], [8, 8], [8, 20], [0, 20]],
                    dtype=float)  # a U: tools go inside it
    path = tmp_path / f"u{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps({"polygon": hook.tolist()}))
    else:
        np.save(path, hook)
    run = eval_py(tmp_path / "run", f"query={path}", "task.n_rotations=24",
                  "task.n_proposals=2", SMALL_BUDGET)
    assert run.returncode == 0, run.stderr[-3000:]
    content = check_planned(tmp_path / "run", 2)
    frame = content["input_frame"]
    assert frame["kind"] == "polygon" and frame["scale"] == pytest.approx(11 / np.hypot(15, 17),
                                                                          rel=0.1)


def test_no_cage_is_exit_zero_with_a_reason(tmp_path):
    path = tmp_path / "round.json"
    path.write_text(json.dumps({"disks": [[0.0, 0.0, 5.0]]}))
    run = eval_py(tmp_path / "run", f"query={path}", "task.n_rotations=24", SMALL_BUDGET,
                  "task.tool_kinds=[disk]", "task.n_tools=[1]")
    assert run.returncode == 0, run.stderr[-3000:]
    content = json.loads((tmp_path / "run" / "proposals.json").read_text())
    assert content["proposals"] == [] and "cage" in content["reason"]
    assert all(not u["verified"] for u in content["unverified"])


@pytest.mark.parametrize(("override", "message"), [
    ("task.tool_kinds=[spoon]", "unknown tool kind"),
    ("task.budget={n_samples:-5}", "n_samples"),
    ("task.keep_units=true", "room for tools"),
    ("task.screen=psychic", "screen must be one of"),
])
def test_bad_planner_settings_exit_one_and_write_nothing(tmp_path, override, message):
    path = tmp_path / "big.npy"
    np.save(path, np.array([[0.0, 0.0, 29.0], [5.0, 0.0, 20.0]]))
    run = eval_py(tmp_path / "run", f"query={path}", override)
    assert run.returncode == 1
    assert message in run.stdout + run.stderr
    assert not (tmp_path / "run" / "proposals.json").exists()
    assert not (tmp_path / "run" / "results.json").exists()


@pytest.mark.parametrize("problem", ["missing", "pieces", "empty"])
def test_photo_errors_exit_nonzero(tmp_path, problem):
    import cv2

    path = tmp_path / "missing.png"
    if problem == "empty":
        path = tmp_path / "empty.png"
        cv2.imwrite(str(path), np.full((60, 80), 230, np.uint8))
    if problem == "pieces":
        image = np.full((60, 80), 230, np.uint8)
        image[10:30, 5:30] = 10
        image[35:55, 45:75] = 10
        path = tmp_path / "pieces.png"
        cv2.imwrite(str(path), image)
    run = eval_py(tmp_path / "run", f"query={path}", "task.photo_metric=hamming",
                  "task.rerank=[]")
    assert run.returncode == 1
    expected = {"missing": "does not exist", "pieces": "separate pieces", "empty": "empty"}
    assert expected[problem] in run.stdout + run.stderr
    assert not (tmp_path / "run" / "proposals.json").exists()


def test_missing_vae_is_a_clear_error(tmp_path):
    run = eval_py(tmp_path, "task.n_queries=1", "task.rerank=[]",
                  f"task.vae={tmp_path / 'nothing'}")
    assert run.returncode == 1
    assert "no vae checkpoint at" in run.stdout + run.stderr


def test_one_metric_without_reranking(tmp_path):
    run = eval_py(tmp_path, "task.n_queries=1", "task.n_rotations=12", "task.metrics=[hausdorff]",
                  "task.rerank=[]", SMALL_BUDGET)
    assert run.returncode == 0, run.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    table = results["table2"]
    assert set(table) == {"hausdorff", "planner"} and table["hausdorff"]["n_queries"] == 1
    for by_key in results["table2_intervals"].values():  # one query: every resample is it
        assert all(iv["low"] == iv["high"] == iv["value"] for iv in by_key.values()
                   if iv["value"] is not None)
    assert [(p["a"], p["b"]) for p in results["table2_paired"]] == [("hausdorff", "planner")] * 2


@pytest.mark.parametrize(("override", "message"), [
    ("task.compare=[qcl_cage_top1_median]", "compare must list columns"),
    ("task.n_resamples=0", "n_resamples"),
    ("task.confidence=1.5", "confidence"),
])
def test_bad_bootstrap_settings_exit_one(tmp_path, override, message):
    run = eval_py(tmp_path, "task.n_queries=1", "task.rerank=[]", override)
    assert run.returncode == 1
    assert message in run.stdout + run.stderr
    assert not (tmp_path / "results.json").exists()
