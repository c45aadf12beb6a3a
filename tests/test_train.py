"""train.py end to end: real Hydra composition of conf/train.yaml with tiny overrides.

Most runs call ``train.train`` in-process on a config composed like ``python train.py`` would
(``hydra.compose``); bad overrides and DDP run the real command in a subprocess.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import lightning
import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf, open_dict
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from cagelearn.checkpoints import load_calibration
from cagelearn.runtime import usable_cores

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
MASK_TEST_KEYS = {"test/auroc", "test/ap", "test/f1", "test/acc", "test/mse"}
CLEARANCE_TEST_KEYS = {"test/mse", "test/mae"}
TINY = ["data.n_objects=4", "data.batch_size=32", "model.width=8"]


def load_train_module():
    """``train.py`` (at the repository root, not a package) as a module."""
    spec = importlib.util.spec_from_file_location("train", ROOT / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


train_module = load_train_module()


def compose_train(output_dir: Path, *overrides: str) -> DictConfig:
    """The task config that ``python train.py OVERRIDES`` would run, writing to ``output_dir``."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(
            "train",
            overrides=[*overrides, f"paths.output_dir={output_dir}"],
            return_hydra_config=True,
        )
    HydraConfig.instance().set_config(cfg)
    task_cfg = cfg.copy()
    with open_dict(task_cfg):
        del task_cfg["hydra"]
    return task_cfg


def run_train(tmp_path: Path, *overrides: str) -> dict:
    """Run train.train in-process; return its metrics (also checked against metrics.json)."""
    metrics = train_module.train(compose_train(tmp_path, *overrides))
    assert json.loads((tmp_path / "metrics.json").read_text()) == metrics
    return metrics


def scalar_steps(run_dir: Path, tag: str) -> list[int]:
    """Steps at which ``tag`` was logged in the run's TensorBoard event files."""
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    assert tag in events.Tags()["scalars"], events.Tags()["scalars"]
    return [event.step for event in events.Scalars(tag)]


def run_command(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python train.py ARGS`` in a subprocess, run from the repository root."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# --- composition ----------------------------------------------------------------------------


def test_default_config_trains_the_mask_task_on_shipped_pc_band(tmp_path):
    cfg = compose_train(tmp_path)
    assert cfg.data._target_ == "cagelearn.data.datamodule.CageDataModule"
    assert Path(cfg.data.root) == ROOT / "data" / "pc_band"
    assert cfg.data.batch_size == 100 and cfg.data.task == cfg.model.task == "mask"
    assert cfg.model._target_ == "cagelearn.models.lit.CageLitModule"
    assert cfg.model.arch == "multires" and cfg.trainer.accelerator == "cpu"
    assert cfg.callbacks.model_checkpoint.monitor == cfg.callbacks.early_stopping.monitor
    assert cfg.callbacks.model_checkpoint.monitor == "val/auroc"
    assert cfg.callbacks.model_checkpoint.mode == "max"
    assert cfg.logger.tensorboard.log_graph is False and cfg.ckpt_path is None


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["task=clearance"], {"data.task": "clearance", "model.task": "clearance",
                              "callbacks.model_checkpoint.monitor": "val/mse",
                              "callbacks.early_stopping.mode": "min"}),
        (["data=pc_general", "model=singleres"], {"model.arch": "singleres",
                                                  "data.batch_size": 100}),
        (["trainer=gpu"], {"trainer.accelerator": "gpu", "trainer.precision": "16-mixed"}),
        (["trainer=ddp"], {"trainer.strategy.process_group_backend": "gloo",
                           "trainer.devices": 2}),
        (["experiment=paper_mask"], {"trainer.max_steps": 250000, "data.cage_ratio": 0.1,
                                     "task.name": "mask"}),
        (["experiment=paper_clearance"], {"task.name": "clearance", "model.q_scale": 0.1}),
        (["debug=overfit"], {"trainer.overfit_batches": 3, "callbacks.early_stopping": None}),
    ],
)
def test_groups_compose(tmp_path, overrides, expected):
    cfg = compose_train(tmp_path, *overrides)
    for key, value in expected.items():
        assert OmegaConf.select(cfg, key) == value, key
    if "data=pc_general" in overrides:
        assert Path(cfg.data.root) == ROOT / "data" / "pc_general"


# --- runs -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("task", "arch", "keys"),
    [("mask", "multires", MASK_TEST_KEYS), ("clearance", "singleres", CLEARANCE_TEST_KEYS)],
)
def test_fast_dev_run_writes_test_metrics(tmp_path, task, arch, keys):
    metrics = run_train(tmp_path, "debug=fast_dev_run", f"task={task}", f"model={arch}", *TINY)
    assert set(metrics) >= keys
    assert metrics["monitor"] == ("val/auroc" if task == "mask" else "val/mse")
    assert metrics["global_step"] == 1
    bounded = ("test/auroc", "test/ap", "test/f1", "test/acc", "test/mse") if task == "mask" else ()
    assert all(0 <= metrics[k] <= 1 for k in bounded)
    assert all(metrics[k] >= 0 for k in keys)


def test_same_seed_gives_the_same_run(tmp_path):
    runs = [run_train(tmp_path / name, "debug=limit", "model=singleres", *TINY) for name in "ab"]
    for run in runs:
        run.pop("best_model_path")
        for timing in [k for k in run if k.startswith("perf/")]:
            run.pop(timing)  # wall-clock figures
    assert runs[0] == runs[1]
    other = run_train(tmp_path / "c", "debug=limit", "model=singleres", *TINY, "seed=1")
    assert other["test/mse"] != runs[0]["test/mse"]


def test_limited_run_logs_to_tensorboard_and_resumes_exactly(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    metrics = run_train(first, "debug=limit", "model=singleres", *TINY)
    assert set(metrics) >= MASK_TEST_KEYS
    assert metrics["global_step"] == 3
    best = Path(metrics["best_model_path"])
    assert best.is_file() and best.parent == first / "checkpoints"
    assert metrics["best/val/auroc"] is not None
    assert scalar_steps(first, "train/loss_step") == [0, 1, 2]
    assert scalar_steps(first, "val/auroc") and scalar_steps(first, "test/auroc")
    assert (first / "tensorboard" / "hparams.yaml").is_file()
    assert scalar_steps(first, "perf/train_samples_per_s")
    assert metrics["perf/train_samples_per_s"] > 0
    assert 0 < metrics["perf/data_wait_fraction"] < 1
    # the mask run is calibrated on the natural val split, and records what decides its numbers
    assert 0 <= metrics["test/ece"] <= 1 and 0 <= metrics["test/natural_ap"] <= 1
    assert 0 < metrics["test/natural_prevalence"] < 0.05
    calibration = load_calibration(best)
    assert calibration is not None and calibration.method == "platt"
    assert calibration.to_dict() == json.loads((first / "calibration.json").read_text())
    assert (first / "reliability.png").stat().st_size > 5_000
    # num_threads: auto is the cores this process may use, recorded in metrics and hparams
    assert metrics["run/num_threads"] == usable_cores() == torch.get_num_threads()
    hparams = yaml.safe_load((first / "tensorboard" / "hparams.yaml").read_text())
    assert hparams["run"]["run/num_threads"] == metrics["run/num_threads"]
    assert len(metrics["run/dataset_sha256"]) == 64 and metrics["early_stopped"] is False
    assert metrics["data/train_objects"] == 4  # data.n_objects of TINY, as drawn
    # the headline ECE is the calibrated one at natural prevalence; every ECE says what it is
    assert metrics["calibration/ece"] == metrics["test/natural_ece_calibrated"]
    assert (metrics["calibration/ece_balanced_after_prior_shift"]
            == metrics["test/balanced_ece_shifted"])
    assert {"balanced", "raw"} <= set(metrics["ece_keys"]["test/ece"].replace(",", "").split())
    assert {k for k in metrics if "ece" in k and k != "ece_keys"} <= set(metrics["ece_keys"])

    last = first / "checkpoints" / "last.ckpt"
    resumed = run_train(
        second, "debug=limit", "model=singleres", *TINY, f"ckpt_path={last}",
        "trainer.max_epochs=2",
    )
    assert resumed["global_step"] == 6
    assert scalar_steps(second, "train/loss_step") == [3, 4, 5]  # continues, not from step 0


class CrashAfterStep(lightning.Callback):
    """Fails a fit as a kill would: before the batch after ``step`` optimizer steps (the
    checkpoints written until then stay)."""

    def __init__(self, step: int) -> None:
        self.step = step

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if trainer.global_step == self.step:
            raise RuntimeError(f"killed after step {self.step}")


def without_timings(metrics: dict) -> dict:
    """A run's numbers, less its wall-clock figures and its paths."""
    return {k: v for k, v in metrics.items()
            if not k.startswith("perf/") and k != "best_model_path"}


RESUME_CASES = {
    # (overrides, validate every, kill after, steps): the steps a multiple of the validation
    # interval, so that the last checkpoint, compared below, holds the weights of the last step
    # a later epoch, mid-pass, epochs cut by limit_train_batches: killed after step 6 of 12
    "mid_epoch": (["model=singleres", *TINY, "trainer.limit_train_batches=4"], 3, 6, 12),
    # the same with the cosine lr schedule: the scheduler's step is in the checkpoint too
    "mid_epoch_cosine": (["model=singleres", *TINY, "trainer.limit_train_batches=4",
                          "model.lr_schedule=cosine"], 3, 6, 12),
    # killed at an epoch's end (val and checkpoint after step 8 = 2 epochs of 4 batches)
    "epoch_end": (["model=singleres", *TINY, "trainer.limit_train_batches=4"], 4, 8, 12),
    # whole epochs (nothing limits the passes: 9 batches, the last short); killed in the second
    "whole_epochs": (["model=singleres", "data.n_objects=1", "data.batch_size=128",
                      "model.width=4", "trainer.limit_train_batches=1.0"], 4, 12, 20),
    # the VAE: dropout, sampling and augmentation draw random numbers at every step
    "vae": (["model=vae", "data.library_shapes=0", "data.batch_size=8", "model.width=2",
             "model.max_channels=8", "model.fc_dim=32", "trainer.limit_train_batches=5"],
            3, 6, 9),
}


@pytest.mark.parametrize("case", [pytest.param(case, marks=pytest.mark.slow)
                                  if case in ("epoch_end", "whole_epochs") else case
                                  for case in sorted(RESUME_CASES)])  # the default run: 3 of 5
def test_a_killed_run_resumes_to_the_numbers_of_one_never_killed(tmp_path, monkeypatch, case):
    """Kill a run after a checkpoint, resume it (``resume=true``): its numbers are those of the
    same run never killed, bit for bit (the loader's order, the augmentation generator and
    torch's global random state are in the checkpoint)."""
    overrides, every, kill_at, steps = RESUME_CASES[case]
    common = [*overrides, "debug=limit", "trainer.max_epochs=-1", f"++trainer.max_steps={steps}",
              f"++trainer.val_check_interval={every}", "++trainer.check_val_every_n_epoch=null",
              "callbacks.early_stopping=null", "calibrate=false", "resume=true"]
    never_killed = run_train(tmp_path / "whole", *common)
    assert never_killed["global_step"] == steps
    original = train_module.instantiate_all

    def with_kill(group):  # the callbacks group gains the kill
        made = original(group)
        return [*made, CrashAfterStep(kill_at)] if group and "model_checkpoint" in group else made

    monkeypatch.setattr(train_module, "instantiate_all", with_kill)
    killed = tmp_path / "killed"
    with pytest.raises(RuntimeError, match=f"killed after step {kill_at}"):
        run_train(killed, *common)
    last = torch.load(killed / "checkpoints" / "last.ckpt", weights_only=True)
    assert last["global_step"] == kill_at  # the latest validation's, not the best's
    monkeypatch.setattr(train_module, "instantiate_all", original)
    resumed = run_train(killed, *common)
    assert without_timings(resumed) == without_timings(never_killed)
    weights = [torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
               for run in (tmp_path / "whole", killed)]  # the test metrics are the best's
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_resume_rejects_a_checkpoint_of_the_other_task(tmp_path):
    metrics = run_train(tmp_path / "mask", "debug=limit", "model=singleres", *TINY)
    with pytest.raises(ValueError, match="expected 'clearance'"):
        train_module.train(
            compose_train(tmp_path / "clearance", "task=clearance", "model=singleres", *TINY,
                          f"ckpt_path={metrics['best_model_path']}")
        )


def test_warm_start_takes_the_weights_and_anneals_from_step_0(tmp_path):
    first = run_train(tmp_path / "first", "debug=limit", "model=singleres", *TINY)
    best = first["best_model_path"]
    # untrained, the warm-started model is the checkpoint it starts from: the same test numbers
    untrained = run_train(tmp_path / "as_is", "debug=limit", "model=singleres", *TINY,
                          f"init_from={best}",
                          "train=false", "calibrate=false")
    for key in MASK_TEST_KEYS:
        assert untrained[key] == first[key], key
    annealed = run_train(tmp_path / "annealed", "debug=limit", "model=singleres", *TINY,
                         f"init_from={best}", "model.lr_schedule=cosine", "model.lr=5e-4",
                         "trainer.max_epochs=-1", "++trainer.max_steps=4",
                         "++trainer.val_check_interval=2", "++trainer.check_val_every_n_epoch=null",
                         "calibrate=false")
    assert annealed["global_step"] == 4  # a fresh loop, not the first run's step 3 onwards
    last = torch.load(tmp_path / "annealed" / "checkpoints" / "last.ckpt", weights_only=True)
    (scheduler,) = last["lr_schedulers"]
    assert scheduler["_last_lr"] == [0.0]  # the half cosine ends at 0 on the last step
    assert scalar_steps(tmp_path / "annealed", "train/loss_step") == [0, 1, 2, 3]


def test_cosine_factor_closed_form():
    from cagelearn.models.lit import cosine_factor

    assert cosine_factor(0, 8) == 1.0
    assert cosine_factor(4, 8) == pytest.approx(0.5)
    assert cosine_factor(2, 8) == pytest.approx(0.5 + 0.5 * 2 ** -0.5)
    assert cosine_factor(8, 8) == 0.0 and cosine_factor(20, 8) == 0.0


def test_warm_start_refuses_another_network(tmp_path):
    first = run_train(tmp_path / "first", "debug=limit", "model=singleres", *TINY)
    with pytest.raises(ValueError, match="arch 'singleres' != 'multires'"):
        train_module.train(compose_train(tmp_path / "multi", "model=multires", *TINY,
                                         f"init_from={first['best_model_path']}"))


def test_resume_accepts_a_run_recorded_before_keys_were_added(tmp_path):
    """A run directory whose recorded config predates ``init_from`` / ``model.lr_schedule``
    resumes when they are at their old values, and is refused naming the key otherwise."""
    cfg = compose_train(tmp_path, "model=singleres", *TINY)
    train_module.check_or_record_config(tmp_path, cfg)
    recorded = OmegaConf.load(tmp_path / train_module.RUN_CONFIG_FILE)
    del recorded["init_from"]
    del recorded.model["lr_schedule"]
    OmegaConf.save(recorded, tmp_path / train_module.RUN_CONFIG_FILE)
    train_module.check_or_record_config(tmp_path, cfg)
    other = compose_train(tmp_path, "model=singleres", *TINY, "model.lr_schedule=cosine")
    with pytest.raises(train_module.ResumeConflict, match=r"differing: model\.lr_schedule"):
        train_module.check_or_record_config(tmp_path, other)


# --- the command line -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("model=resnet", "Could not find 'model/resnet'"),
        ("data.batch_size=-5", "batch_size must be an integer >= 1, got -5"),
        ("data.cage_ratio=1.5", "cage_ratio must lie strictly between 0 and 1, got 1.5"),
    ],
)
def test_bad_override_fails_before_training(tmp_path, override, message):
    result = run_command(ROOT, override, f"hydra.run.dir={tmp_path}")
    assert result.returncode != 0
    assert message in result.stderr
    assert not (tmp_path / "checkpoints").exists() and not (tmp_path / "metrics.json").exists()


def test_ddp_on_two_cpu_processes(tmp_path):
    result = run_command(
        ROOT, "trainer=ddp", "debug=limit", *TINY, f"hydra.run.dir={tmp_path}", timeout=600
    )
    assert result.returncode == 0, result.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(metrics) >= MASK_TEST_KEYS and metrics["global_step"] == 3
    assert (tmp_path / "train_ddp_process_1.log").is_file()  # the second process ran here
    assert (tmp_path / ".hydra" / "config.yaml").is_file()
