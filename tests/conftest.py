"""Shared pytest setup: headless plotting, the worker count, tiny trained checkpoints of the
shipped data."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path

import lightning
import pytest

from cagelearn.data.datamodule import CageDataModule
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.models.lit import CageLitModule


def train_tiny(task: str, path: Path) -> CageLitModule:
    """Fit a tiny (width 2) multires CageLitModule for two steps on 4 shipped PC-band objects;
    checkpoint it to ``path``."""
    lightning.seed_everything(0)
    model = CageLitModule(task=task, arch="multires", width=2)
    trainer = lightning.Trainer(
        accelerator="cpu", max_steps=2, limit_val_batches=0, logger=False,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
    )
    datamodule = CageDataModule(str(SHIPPED_DATASETS["pc_band"]), task=task, n_objects=4,
                                batch_size=16)
    trainer.fit(model, datamodule=datamodule)
    trainer.save_checkpoint(path)
    return model.eval()


MAX_WORKERS = 4
"""Test processes at most (each runs subprocesses of its own; memory, not cores, bounds it)."""


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker per core this process may use (never the machine's load), at
    most :data:`MAX_WORKERS`. Tests run file by file (``--dist loadfile``), so a module's
    fixtures are built once."""
    return max(1, min(MAX_WORKERS, len(os.sched_getaffinity(0))))


@pytest.fixture(scope="session")
def tiny_checkpoints(tmp_path_factory) -> dict[str, Path]:
    """``{"mask": path, "clearance": path}``: tiny checkpoints of both tasks (see train_tiny)."""
    root = tmp_path_factory.mktemp("tiny_checkpoints")
    paths = {task: root / f"{task}.ckpt" for task in ("mask", "clearance")}
    for task, path in paths.items():
        train_tiny(task, path)
    return paths
