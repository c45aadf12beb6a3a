"""Train CageMaskNN / CageClearanceNN: ``python train.py [group=option ...] [key=value ...]``.

Composes ``conf/train.yaml`` (groups data, model, task, trainer, logger, callbacks, paths, hydra,
experiment, debug; see docs/training.md), seeds everything, builds the DataModule, the
LightningModule, callbacks, loggers and Trainer from their ``_target_``, fits (from the network
weights of ``init_from`` if given; resuming exactly from ``ckpt_path`` if given), tests the best
checkpoint and writes ``metrics.json`` beside the run's config (``.hydra/config.yaml``) in the
run directory. Returns the best value of the
monitored metric (``task.monitor``) for Hydra sweepers.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("PROJECT_ROOT", str(Path(__file__).resolve().parent))

import hydra
import lightning
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import Logger, TensorBoardLogger
from omegaconf import DictConfig, OmegaConf

from cagelearn.callbacks import RandomState, TrainingThroughput
from cagelearn.checkpoints import read_checkpoint, store_calibration, warm_start
from cagelearn.runtime import resolve_num_threads

log = logging.getLogger(__name__)

METRICS_FILE = "metrics.json"
CURVES_FILE = "test_curves.json"
CALIBRATION_FILE = "calibration.json"
RUN_CONFIG_FILE = "run_config.yaml"


def instantiate_all(cfg: DictConfig | None) -> list[Any]:
    """Instantiate every ``_target_`` entry of a group of named objects (callbacks, loggers);
    entries set to null are skipped."""
    if cfg is None:
        return []
    return [instantiate(node) for node in cfg.values() if node is not None and "_target_" in node]


def with_exact_resume(callbacks: list[Any]) -> list[Any]:
    """``callbacks`` and what an exact resume needs besides (wiring, not a knob of the config,
    so configs of runs made before stay the same): torch's global random state in every
    checkpoint (:class:`RandomState`) and, where a checkpoint callback keeps ``last.ckpt``,
    one that writes it at every validation (Lightning's ``save_last`` writes it only when the
    monitored best improves, so a killed run would resume from its best step)."""
    extra: list[Any] = [RandomState()]
    keeping_last = [c for c in callbacks if isinstance(c, ModelCheckpoint) and c.save_last]
    if keeping_last:
        extra.append(ModelCheckpoint(dirpath=keeping_last[0].dirpath, filename="last",
                                     monitor=None, save_top_k=1, enable_version_counter=False))
    return [*callbacks, *extra]


def best_checkpoint(callbacks: list[Any]) -> ModelCheckpoint | None:
    """The callback that keeps the best checkpoint on the monitored metric (not the one of
    ``last.ckpt``); None without one."""
    return next((c for c in callbacks if isinstance(c, ModelCheckpoint) and c.monitor), None)


def log_run_info(loggers: list[Logger], cfg: DictConfig, data_summary: dict[str, Any],
                 record: dict[str, Any]) -> None:
    """Send the resolved config, the DataModule summary and the run record (:func:`run_record`:
    the torch threads used, versions, dataset hash) to every logger (rank zero only)."""
    resolved = OmegaConf.to_container(cfg, resolve=True)
    for logger in loggers:
        logger.log_hyperparams({"config": resolved, "data_summary": data_summary,
                                "run": record})
        if isinstance(logger, TensorBoardLogger):  # its experiment is a no-op off rank zero
            logger.experiment.add_text("config", f"```yaml\n{OmegaConf.to_yaml(resolved)}\n```")


def write_metrics(path: Path, metrics: dict[str, Any]) -> None:
    """Write ``metrics`` as sorted, indented JSON to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")


class ResumeConflict(ValueError):
    """A run directory to resume holds a run of another config."""


def check_or_record_config(out_dir: Path, cfg: DictConfig) -> None:
    """Record the run's config in ``out_dir/run_config.yaml`` (first start), or refuse to resume
    into a directory recorded with another one (:class:`ResumeConflict` naming the differing
    keys; keys added to ``conf/`` since the recorded run count at their old value,
    :mod:`cagelearn.config_keys`)."""
    from cagelearn.config_keys import with_added_keys
    from cagelearn.data.schema import atomic_write_bytes
    from cagelearn.report.seeds import flatten

    config = OmegaConf.to_container(cfg, resolve=False)
    config.pop("ckpt_path", None)
    path = out_dir / RUN_CONFIG_FILE
    if not path.is_file():
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, OmegaConf.to_yaml(OmegaConf.create(config)).encode())
        return
    recorded = with_added_keys(flatten(OmegaConf.to_container(OmegaConf.load(path),
                                                              resolve=False)))
    current = with_added_keys(flatten(config))
    differ = sorted(k for k in recorded.keys() | current.keys()
                    if repr(recorded.get(k)) != repr(current.get(k)))
    if differ:
        raise ResumeConflict(f"cannot resume: {out_dir} holds a run of another config "
                             f"(differing: {', '.join(differ)}); name another hydra.sweep.dir "
                             "/ hydra.run.dir")


def run_record(data_root: Path) -> dict[str, Any]:
    """What decides a run's numbers besides its config: the torch thread count, the library
    versions and the sha256 of the dataset's manifest (which lists every shard's sha256)."""
    import numpy

    manifest = data_root / "manifest.json"
    return {
        "run/num_threads": torch.get_num_threads(),
        "run/torch": str(torch.__version__),  # a str subclass: plain for the hparams YAML
        "run/lightning": lightning.__version__,
        "run/numpy": numpy.__version__,
        "run/dataset_sha256": (hashlib.sha256(manifest.read_bytes()).hexdigest()
                               if manifest.is_file() else None),
    }


def train(cfg: DictConfig) -> dict[str, Any]:
    """Run the job described by ``cfg`` (the composed ``conf/train.yaml``); return its metrics.

    The returned dict (also written to ``<paths.output_dir>/metrics.json`` by rank zero) holds the
    ``test/...`` metrics, ``monitor`` (the name of the monitored metric), ``best/<monitor>``
    (its best validation value), ``best_model_path``, ``global_step``, ``early_stopped``,
    ``data/train_objects`` (the training objects it drew, where the data has objects), the
    ``run/...`` record of what decides the numbers (:func:`run_record`) and, with the
    ``throughput`` callback, ``perf/train_samples_per_s`` and ``perf/data_wait_fraction``;
    ``perf/wall_s`` is the wall time of this start (the last part, for a resumed run). The mask
    task also writes the test F1 / accuracy curves to ``test_curves.json`` and, with
    ``calibrate``, its calibration (stored in the best checkpoint too, ``calibration.json``,
    ``reliability.png``), the natural-prevalence ``test/natural_...`` metrics, the headline
    ``calibration/ece`` (calibrated, natural prevalence) and ``ece_keys`` (what each ECE is:
    ``test/ece`` is the raw one on the balanced test set).
    """
    started = time.perf_counter()
    out_dir = Path(cfg.paths.output_dir)
    ckpt_path = cfg.ckpt_path
    if cfg.resume:
        check_or_record_config(out_dir, cfg)
        if (out_dir / METRICS_FILE).is_file():  # finished: a rerun of the sweep skips it
            log.info("finished run at %s: skipped (resume=true)", out_dir)
            return json.loads((out_dir / METRICS_FILE).read_text())
        last = out_dir / "checkpoints" / "last.ckpt"
        if ckpt_path is None and last.is_file():
            log.info("resuming from %s", last)
            ckpt_path = str(last)
    lightning.seed_everything(cfg.seed, workers=True)
    num_threads = resolve_num_threads(cfg.num_threads)
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    log.info("torch threads: %d", torch.get_num_threads())
    if torch.cuda.is_available():
        torch.set_float32_matmul_precision(cfg.float32_matmul_precision)
    datamodule = instantiate(cfg.data)  # validates its arguments first: bad values fail here
    if ckpt_path is not None:
        read_checkpoint(ckpt_path, task=cfg.task.name)  # fail fast on a bad file
    model = instantiate(cfg.model)
    if cfg.get("init_from") is not None:
        log.info("warm start from %s", warm_start(model, cfg.init_from))
    callbacks = with_exact_resume(instantiate_all(cfg.get("callbacks")))
    loggers = instantiate_all(cfg.get("logger"))
    trainer: lightning.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers)

    data_summary = datamodule.summary()  # sets the DataModule up (once)
    log.info("data: %s", json.dumps(data_summary, sort_keys=True))
    record = run_record(Path(str(cfg.data.root)))
    log_run_info(trainer.loggers, cfg, data_summary, record)
    checkpoint = best_checkpoint(callbacks)
    best_score, early_stopped = None, False
    if cfg.train:
        trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        # read before testing: loading the best checkpoint restores the callbacks' old states
        early_stopped = any(isinstance(c, EarlyStopping) and c.wait_count >= c.patience
                            for c in callbacks)
        best_score = checkpoint.best_model_score if checkpoint is not None else None
        if best_score is None:  # no checkpointing (e.g. fast_dev_run): the last value
            best_score = trainer.callback_metrics.get(cfg.task.monitor)
    best_path = checkpoint.best_model_path if checkpoint is not None else ""
    if cfg.test:
        if not cfg.train:
            test_ckpt = ckpt_path
        elif best_path:
            test_ckpt = best_path
        else:
            log.warning("no best checkpoint was saved: testing the current weights")
            test_ckpt = None
        trainer.test(model, datamodule=datamodule, ckpt_path=test_ckpt, weights_only=True)

    monitor = cfg.task.monitor
    metrics: dict[str, Any] = {
        name: float(value)
        for name, value in trainer.callback_metrics.items()
        if name.startswith("test/")
    }
    metrics.update(
        {
            "monitor": monitor,
            f"best/{monitor}": None if best_score is None else float(best_score),
            "best_model_path": best_path,
            "global_step": trainer.global_step,
            "early_stopped": early_stopped,
            **record,
        }
    )
    train_objects = data_summary.get("train", {}).get("objects")  # the VAE's data has none
    if train_objects is not None:
        metrics["data/train_objects"] = train_objects
    for callback in callbacks:
        if isinstance(callback, TrainingThroughput):
            metrics.update(callback.summary())
    if trainer.is_global_zero and cfg.test and cfg.task.name == "mask" and cfg.calibrate:
        from cagelearn.models.calibrate import ECE_KEYS

        metrics.update(calibrate(model, datamodule, best_path, out_dir,
                                 trainer.loggers))
        metrics["ece_keys"] = ECE_KEYS  # which ECE is which (calibration/ece: the headline)
    metrics["perf/wall_s"] = time.perf_counter() - started  # this start only (not resumed parts)
    if trainer.is_global_zero:
        write_metrics(out_dir / METRICS_FILE, metrics)
        curve = getattr(model, "test_curve", None) if cfg.test else None
        if curve is not None:  # mask task: the F1 / accuracy curves for reports (Fig. 10)
            write_metrics(out_dir / CURVES_FILE, curve.to_dict())
        log.info("metrics: %s", json.dumps(metrics, sort_keys=True))
    return metrics


def calibrate(model: Any, datamodule: Any, best_path: str, out_dir: Path,
              loggers: list[Logger]) -> dict[str, float]:
    """Calibrate the tested CageMaskNN on the natural val split (cagelearn.models.calibrate):
    store the calibration in the best checkpoint, write ``calibration.json`` and the reliability
    diagram; return the calibration metrics."""
    from cagelearn.models.calibrate import calibrate_mask, reliability_figure
    from cagelearn.plotting.io import save_figure

    outcome = calibrate_mask(model, datamodule)
    if best_path:
        store_calibration(best_path, outcome.calibration)
    write_metrics(out_dir / CALIBRATION_FILE, outcome.calibration.to_dict())
    figure = reliability_figure(outcome.before, outcome.after,
                                outcome.metrics["test/natural_prevalence"])
    for logger in loggers:
        if isinstance(logger, TensorBoardLogger):
            logger.experiment.add_figure("test/reliability", figure, close=False)
    save_figure(figure, out_dir / "reliability.png")
    log.info("calibration: %s", json.dumps(outcome.calibration.to_dict()))
    return outcome.metrics


@hydra.main(version_base="1.3", config_path="conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    """Hydra entry point; returns the best value of ``task.monitor`` (for sweepers)."""
    try:
        return train(cfg)[f"best/{cfg.task.monitor}"]
    except ResumeConflict as error:
        log.error("%s", error)
        sys.exit(1)


if __name__ == "__main__":
    main()
