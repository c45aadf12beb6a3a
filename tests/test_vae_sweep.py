"""The VAE sweep (conf/sweep/vae.yaml, conf/vae_variant/): it composes for every variant, a
tiny real sweep runs, and ``python -m sweeps.vae_table2`` tabulates Table 2 per VAE from it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from eval_run import run_eval
from hydra import compose, initialize_config_dir

from cagelearn.datasets import SHIPPED_DATASETS
from sweeps.vae_table2 import main as vae_table2

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("shipped", "objects_only", "mix", "mix_quarter", "mix_latent32", "mix_wide")


@pytest.mark.parametrize("scale, steps", [("smoke", 500), ("medium", 1500)])
def test_vae_sweep_composes_every_variant(scale, steps):
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        sweep = compose("train", overrides=["+sweep=vae", f"scale={scale}"],
                        return_hydra_config=True)
        assert sweep.hydra.sweeper.params["+vae_variant"] == ",".join(VARIANTS)
        configs = {v: compose("train", overrides=["+sweep=vae", f"scale={scale}",
                                                  f"+vae_variant={v}"]) for v in VARIANTS}
    for variant, cfg in configs.items():
        assert cfg.task.name == "vae" and cfg.model._target_.endswith("VAELitModule"), variant
        assert cfg.data.root.endswith("datasets/pc_band-cpu")
        assert cfg.trainer.max_steps == steps and cfg.trainer.max_epochs == -1
        assert cfg.trainer.val_check_interval == 100 and cfg.resume
    assert configs["shipped"].data.library_shapes == 1000
    assert configs["shipped"].data.library_mix == "procedural"
    assert configs["objects_only"].data.library_shapes == 0
    assert configs["objects_only"].data.augmentation == "none"
    for variant in VARIANTS[2:]:
        assert configs[variant].data.library_mix == "dataset"
        assert configs[variant].data.library_shapes == 2000
    assert configs["mix_quarter"].data.augmentation == "quarter"
    assert configs["mix_latent32"].model.latent_dim == 32
    assert configs["mix_wide"].model.width == 16


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory) -> Path:
    """Two variants of the VAE sweep, tiny networks, 2 steps each, on the shipped PC-band."""
    root = tmp_path_factory.mktemp("vae_sweep")
    subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "-m", "+sweep=vae",
         "+vae_variant=shipped,mix",  # replaces the sweep's six variants
         f"data.root={SHIPPED_DATASETS['pc_band']}", "data.library_shapes=4",
         f"data.cache_dir={root / 'cache'}", "data.batch_size=8", "model.width=2",
         "model.max_channels=8", "model.fc_dim=32", "trainer.max_steps=2",
         "trainer.val_check_interval=2", "num_threads=1", "logger=csv",
         f"hydra.sweep.dir={root / 'sweep'}"],
        check=True, cwd=ROOT, capture_output=True, timeout=300,
    )
    return root / "sweep"


EVAL = ["task.n_queries=2", "task.n_rotations=24"]


def test_table2_per_vae(tiny_sweep, capsys, tmp_path):
    args = [str(tiny_sweep), "--data-root", str(SHIPPED_DATASETS["pc_band"]), "num_threads=1",
            *EVAL]
    table = vae_table2(args)
    assert [v["job"] for v in table["vaes"]] == ["0_shipped", "1_mix"]
    assert table["n_queries"] == 2 and set(table["baselines"]) == {"hausdorff", "hamming"}
    for vae in table["vaes"]:
        assert vae["training"]["global_step"] == 2
        assert {"cf_top1", "cage_top1"} <= set(vae["intervals"])
        cell = vae["intervals"]["cf_top1"]
        assert cell["low"] <= cell["value"] <= cell["high"]
        pairs = {(p["b"], p["column"]) for p in vae["paired"]}
        assert pairs == {(b, c) for b in ("hausdorff", "hamming")
                         for c in ("cf_top1", "cage_top1")}
    # the VAE to compare is chosen on the validation objects as queries, not the test ones
    val = {job: json.loads((tiny_sweep / "table2" / "val" / job / "results.json").read_text())
           for job in ("0_shipped", "1_mix")}
    assert all("task.query_split=val" in (tiny_sweep / "table2" / "val" / job / ".hydra"
                                          / "overrides.yaml").read_text() for job in val)
    assert {v["job"]: v["val_table2"] for v in table["vaes"]} == {
        job: v["table2"]["vae"] for job, v in val.items()}
    best = max(val, key=lambda j: (val[j]["table2"]["vae"]["cf_top1"],
                                   val[j]["table2"]["vae"]["cage_top1"]))
    assert table["selected"] == best and table["run/wall_s"] > 0
    out = tiny_sweep / "table2"
    assert json.loads((out / "vae_table2.json").read_text()) == table
    page = (out / "vae_table2.md").read_text()
    assert "| vae 1_mix" in page and "| paper vae |" in page
    assert f"| vae {best} **(selected on val)** | 2 |" in page
    assert "vae − hamming, in C_cage top 1 (pp)" in page
    # the paired differences are those of one run holding the three rows
    joint = run_eval("acquisition", tmp_path / "joint", None, f"task.vae={tiny_sweep / '1'}",
                     f"data_root={SHIPPED_DATASETS['pc_band']}",
                     "task.metrics=[vae,hausdorff,hamming]", "task.rerank=[]",
                     "task.planner=false", "task.compare=[cf_top1,cage_top1]", *EVAL)
    assert [p for p in joint["table2_paired"] if p["a"] == "vae"] == table["vaes"][1]["paired"]
    assert joint["table2_intervals"]["hamming"] == table["baselines"]["hamming"]["intervals"]
    # a rerun reuses the evaluations made with the same overrides
    made = (out / "0_shipped" / "results.json").stat().st_mtime_ns
    capsys.readouterr()
    vae_table2(args)
    assert "Table 2 rows" not in capsys.readouterr().out
    assert (out / "0_shipped" / "results.json").stat().st_mtime_ns == made
