"""``python eval.py task=acquisition``: Table 2 with re-ranking, proposals for a photo, errors
(real shipped data, tiny trained networks, a tiny untrained VAE)."""

import json
import subprocess
import sys
from pathlib import Path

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


def test_table2_with_every_metric_and_reranking(tmp_path, tiny_checkpoints, tiny_vae):
    run = eval_py(tmp_path, *models(tiny_checkpoints), "task.n_queries=2",
                  "task.n_rotations=24", f"task.vae={tiny_vae}")
    assert run.returncode == 0, run.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    table = results["table2"]
    assert set(table) == {"vae", "hausdorff", "hamming", "random", "rerank_retrieval",
                          "rerank_clearance"}
    for name, row in table.items():
        assert row["n_queries"] == 2
        assert 0 <= row["cage_top1"] <= 100 and 0 <= row["cage_top25"] <= 100
        if not name.startswith("rerank"):
            assert 0 <= row["cf_top1"] <= 100 and 0 <= row["cf_top5"] <= 100
    assert results["n_known"] > 0 and len(results["queries"]) == 2
    markdown = (tmp_path / "acquisition_table2.md").read_text()
    assert "| rerank_retrieval | — | — |" in markdown
    csv_lines = (tmp_path / "acquisition_table2.csv").read_text().splitlines()
    assert csv_lines[0].startswith("method,cf_top1") and len(csv_lines) == 7
    assert (tmp_path / "acquisition_fig18.png").stat().st_size > 10_000


def test_photo_proposals(tmp_path, tiny_checkpoints):
    run = eval_py(tmp_path, *models(tiny_checkpoints), f"query={PHOTO}",
                  "task.photo_metric=hamming", "task.n_rotations=24", "task.n_proposals=4")
    assert run.returncode == 0, run.stderr[-3000:]
    proposals = json.loads((tmp_path / "proposals.json").read_text())
    assert len(proposals["object_disks"]) > 10
    assert len(proposals["proposals"]) == 4
    first = proposals["proposals"][0]
    assert first["rank"] == 1 and len(first["tool_disks"]) >= 3
    assert all(len(d) == 3 for d in first["tool_disks"])
    assert set(first["network"]) == {"p_cage", "q_cl"} and "in_cage" in first["labeller"]
    free = [not p["labeller"]["collision"] for p in proposals["proposals"]]
    assert free == sorted(free, reverse=True)  # collision-free proposals first
    assert (tmp_path / "proposals.png").stat().st_size > 10_000


@pytest.mark.parametrize("problem", ["missing", "pieces"])
def test_photo_errors_exit_nonzero(tmp_path, problem):
    import cv2
    import numpy as np

    path = tmp_path / "missing.png"
    if problem == "pieces":
        image = np.full((60, 80), 230, np.uint8)
        image[10:30, 5:30] = 10
        image[35:55, 45:75] = 10
        path = tmp_path / "pieces.png"
        cv2.imwrite(str(path), image)
    run = eval_py(tmp_path / "run", f"query={path}", "task.photo_metric=hamming",
                  "task.rerank=[]")
    assert run.returncode == 1
    assert ("cannot read image file" if problem == "missing" else "separate pieces") in (
        run.stdout + run.stderr)


def test_missing_vae_is_a_clear_error(tmp_path):
    run = eval_py(tmp_path, "task.n_queries=1", "task.rerank=[]",
                  f"task.vae={tmp_path / 'nothing'}")
    assert run.returncode == 1
    assert "no VAE checkpoint" in run.stdout + run.stderr


def test_one_metric_without_reranking(tmp_path):
    run = eval_py(tmp_path, "task.n_queries=1", "task.n_rotations=12", "task.metrics=[hausdorff]",
                  "task.rerank=[]")
    assert run.returncode == 0, run.stderr[-3000:]
    table = json.loads((tmp_path / "results.json").read_text())["table2"]
    assert set(table) == {"hausdorff"} and table["hausdorff"]["n_queries"] == 1
