"""Lightning callbacks of cagelearn: end-to-end training throughput and loader starvation; the
global random state in checkpoints."""

from __future__ import annotations

import time
from typing import Any

import lightning as L
import torch


def batch_size_of(batch: Any) -> int:
    """Samples in a batch: an ``(images, targets)`` pair of
    :class:`~cagelearn.data.torch_dataset.CageDataset` or a bare image tensor (the VAE's)."""
    images = batch[0] if isinstance(batch, (tuple, list)) else batch
    if not isinstance(images, torch.Tensor):
        raise TypeError(f"cannot find the images tensor of a {type(batch).__name__} batch")
    return int(images.shape[0])


class TrainingThroughput(L.Callback):
    """Logs, per training epoch, ``perf/train_samples_per_s`` (samples over the wall time from
    the epoch's first batch request to its last step, s⁻¹) and ``perf/data_wait_fraction`` (the
    share of that time spent outside training steps: mostly waiting for the next batch, so a
    value near 0 means the loader never starves the model).

    ``summary()`` gives the same two figures over the whole fit (every epoch so far), for
    ``metrics.json``.
    """

    def __init__(self) -> None:
        self._epoch = {"samples": 0, "wait": 0.0, "step": 0.0}
        self._fit = dict(self._epoch)
        self._mark = 0.0

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._epoch = {"samples": 0, "wait": 0.0, "step": 0.0}
        self._mark = time.perf_counter()

    def on_train_batch_start(
        self, trainer: L.Trainer, pl_module: L.LightningModule, batch: Any, batch_idx: int
    ) -> None:
        now = time.perf_counter()
        self._epoch["wait"] += now - self._mark
        self._mark = now

    def on_train_batch_end(
        self,
        trainer: L.Trainer,
        pl_module: L.LightningModule,
        outputs: Any,
        batch: Any,
        batch_idx: int,
    ) -> None:
        now = time.perf_counter()
        self._epoch["step"] += now - self._mark
        self._epoch["samples"] += batch_size_of(batch)
        self._mark = now

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        for key, value in self._epoch.items():
            self._fit[key] += value
        figures = self._figures(self._epoch)
        if figures:
            pl_module.log_dict(figures, on_epoch=True, sync_dist=True)

    def summary(self) -> dict[str, float]:
        """``perf/train_samples_per_s`` and ``perf/data_wait_fraction`` over the fit so far
        (empty before the first training epoch ends)."""
        return self._figures(self._fit)

    @staticmethod
    def _figures(totals: dict[str, float]) -> dict[str, float]:
        elapsed = totals["wait"] + totals["step"]
        if totals["samples"] == 0 or elapsed <= 0:
            return {}
        return {
            "perf/train_samples_per_s": totals["samples"] / elapsed,
            "perf/data_wait_fraction": totals["wait"] / elapsed,
        }


class RandomState(L.Callback):
    """Puts torch's global random state (the CPU's, and CUDA's once initialised) in every
    checkpoint and gives it back when a fit resumes, at the start of training (after the
    sanity check), so that dropout and the VAE's sampling in a resumed run draw what they drew
    in the run it resumes."""

    def __init__(self) -> None:
        self._loaded: dict[str, Any] | None = None

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"cpu": torch.get_rng_state()}
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            state["cuda"] = torch.cuda.get_rng_state_all()
        return state

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self._loaded = state_dict

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        loaded, self._loaded = self._loaded, None
        if loaded is None:
            return
        torch.set_rng_state(loaded["cpu"])
        if "cuda" in loaded and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(loaded["cuda"])
