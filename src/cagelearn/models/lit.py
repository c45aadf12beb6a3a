"""``CageLitModule``: CageMaskNN / CageClearanceNN training, evaluation and prediction.

Batches are ``(images (B, 2, 64, 64) float32, targets)`` with ``targets`` a dict holding
``"in_cage"`` and ``"q_cl"`` ``(B,)`` float32 (see :mod:`cagelearn.data.torch_dataset`).

* task ``"mask"``: ``forward`` gives P(in C_cage) = sigmoid(net). Loss ``"mse"`` is the paper's
  MSE between that probability and the label; ``"bce"`` is BCE on the logits.
* task ``"clearance"``: the net regresses ``q_scale * Q_cl`` (the paper's 0.1) with MSE;
  ``forward`` gives Q_cl in workspace units (the scale undone).

Training steps see one view of each image. Evaluation (``forward``, the predictor, val / test
steps) averages the raw outputs over ``symmetry_views`` symmetric copies of each image
(:mod:`cagelearn.models.symmetry`; 1: the image alone).

All hyperparameters are plain ``str`` / ``int`` / ``float`` / ``bool``, so checkpoints load with
``CageLitModule.load_from_checkpoint(path, weights_only=True)``.
"""

from __future__ import annotations

import functools
import math

import lightning as L
import torch
import torch.nn.functional as F
from lightning.pytorch.loggers import TensorBoardLogger
from matplotlib.figure import Figure
from torch import nn

from cagelearn.metrics import ClearanceMetrics, MaskMetrics, ThresholdCurve
from cagelearn.models.nets import ARCHS, DEFAULT_WIDTH, build_net, count_parameters
from cagelearn.models.symmetry import check_views, symmetric_raw
from cagelearn.plotting.training import (
    clearance_scatter_figure,
    interval_mse_figure,
    sample_grid_figure,
    threshold_curves_figure,
)

TASKS = ("mask", "clearance")
LR_SCHEDULES = ("constant", "cosine")
LOSSES = {"mask": ("mse", "bce"), "clearance": ("mse",)}
SAMPLE_GRID_SIZE = 16
"""Inputs of the first evaluation batch shown in the TensorBoard sample grid."""

Batch = tuple[torch.Tensor, dict[str, torch.Tensor]]


def raw_outputs(net: nn.Module, images: torch.Tensor, channels_last: bool) -> torch.Tensor:
    """``net``'s raw outputs ``(B,)`` of images ``(B, 2, 64, 64)`` (in channels-last memory
    format if ``channels_last``)."""
    if channels_last:
        images = images.contiguous(memory_format=torch.channels_last)
    return net(images)


def cosine_factor(step: int, total: int) -> float:
    """The cosine schedule's factor of the learning rate after ``step`` of ``total`` steps:
    1 at step 0, 0.5 halfway, 0 from ``total`` on."""
    return 0.5 * (1.0 + math.cos(math.pi * min(step, total) / total))


def outputs_from_raw(raw: torch.Tensor, task: str, q_scale: float) -> torch.Tensor:
    """P(in C_cage) (task ``mask``) or Q_cl in workspace units (``clearance``) of raw outputs."""
    return torch.sigmoid(raw) if task == "mask" else raw / q_scale


class CagePredictor(nn.Module):
    """A trained net and its output transform: images ``(B, 2, 64, 64)`` -> ``(B,)`` P(in
    C_cage) or Q_cl, averaged over ``views`` symmetric copies, as
    :meth:`CageLitModule.forward` (see :meth:`CageLitModule.predictor`)."""

    def __init__(self, net: nn.Module, task: str, q_scale: float, channels_last: bool,
                 views: int = 1):
        super().__init__()
        self.net, self.task, self.q_scale, self.channels_last = net, task, q_scale, channels_last
        self.views = check_views(views)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        raw = symmetric_raw(functools.partial(raw_outputs, self.net,
                                              channels_last=self.channels_last),
                            images, self.views)
        return outputs_from_raw(raw, self.task, self.q_scale)


class CageLitModule(L.LightningModule):
    """CageMaskNN (``task="mask"``) or CageClearanceNN (``task="clearance"``).

    Args:
        task: ``"mask"`` or ``"clearance"``.
        arch: ``"multires"`` (paper Fig. 9) or ``"singleres"`` (the ablation).
        width: channels at 32 x 32 of the net (:func:`cagelearn.models.blocks.channels_at`).
        dropout: dropout probability in the net's head.
        loss: ``"mse"`` or (mask only) ``"bce"``.
        lr, weight_decay: Adam's learning rate and L2 weight decay.
        lr_schedule: ``"constant"`` (the paper) or ``"cosine"``: ``lr`` decays per step along a
            half cosine to 0 at the trainer's last step (``max_steps``; annealing a plateaued
            network, e.g. warm-started with ``train.py init_from=...``).
        q_scale: factor of the clearance labels (the paper's 0.1); > 0.
        channels_last: run the net in channels-last memory format (about 2x faster on CPU).
        compile: ``torch.compile`` the net (``nn.Module.compile``; parameter names unchanged).
        symmetry_views: evaluate as the mean raw output over this many symmetric copies of
            each image (1, 2, 4 or 8; :mod:`cagelearn.models.symmetry`); training is unchanged.
    """

    def __init__(
        self,
        task: str = "mask",
        arch: str = "multires",
        width: int = DEFAULT_WIDTH,
        dropout: float = 0.0,
        loss: str = "mse",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_schedule: str = "constant",
        q_scale: float = 0.1,
        channels_last: bool = True,
        compile: bool = False,
        symmetry_views: int = 1,
    ):
        super().__init__()
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; choose one of {TASKS}")
        if arch not in ARCHS:
            raise ValueError(f"unknown arch {arch!r}; choose one of {tuple(ARCHS)}")
        if lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"unknown lr_schedule {lr_schedule!r}; choose one of {LR_SCHEDULES}")
        if loss not in LOSSES[task]:
            raise ValueError(f"loss {loss!r} is not available for task {task!r}: {LOSSES[task]}")
        for name, value in (("lr", lr), ("q_scale", q_scale)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0; got {value}")
        if not weight_decay >= 0:
            raise ValueError(f"weight_decay must be >= 0; got {weight_decay}")
        check_views(symmetry_views)
        self.save_hyperparameters()
        self.net = build_net(arch, width=width, dropout=dropout)
        if channels_last:
            self.net.to(memory_format=torch.channels_last)
        if compile:
            self.net.compile()
        self.val_metrics = self._new_metrics()
        self.test_metrics = self._new_metrics()
        self._samples: dict[str, tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = {}
        self.test_curve: ThresholdCurve | None = None
        """Mask task: F1 / accuracy over thresholds of the last test epoch (paper Fig. 10)."""

    def _new_metrics(self) -> MaskMetrics | ClearanceMetrics:
        if self.hparams.task == "mask":
            return MaskMetrics()
        return ClearanceMetrics(q_scale=self.hparams.q_scale)

    # ---- outputs ---------------------------------------------------------------------------

    def raw(self, images: torch.Tensor) -> torch.Tensor:
        """The net's raw outputs ``(B,)``: logits (mask) or ``q_scale * Q_cl`` (clearance)."""
        return raw_outputs(self.net, images, self.hparams.channels_last)

    def evaluation_raw(self, images: torch.Tensor) -> torch.Tensor:
        """:meth:`raw` averaged over ``symmetry_views`` symmetric copies of the images."""
        return symmetric_raw(self.raw, images, self.hparams.symmetry_views)

    def output_from_raw(self, raw: torch.Tensor) -> torch.Tensor:
        """P(in C_cage) (mask) or Q_cl in workspace units (clearance), ``(B,)``."""
        return outputs_from_raw(raw, self.hparams.task, self.hparams.q_scale)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """P(in C_cage) (mask) or Q_cl in workspace units (clearance) of ``(B, 2, 64, 64)``."""
        return self.output_from_raw(self.evaluation_raw(images))

    def predictor(self) -> CagePredictor:
        """``forward`` as a plain module sharing this module's net, without Lightning's state
        (so ``torch.jit.trace`` can take it)."""
        return CagePredictor(self.net, self.hparams.task, self.hparams.q_scale,
                             self.hparams.channels_last, self.hparams.symmetry_views)

    def label(self, targets: dict[str, torch.Tensor]) -> torch.Tensor:
        """The label ``(B,)`` in output units: ``in_cage`` (mask) or ``q_cl`` (clearance)."""
        return targets["in_cage"] if self.hparams.task == "mask" else targets["q_cl"]

    # ---- loss ------------------------------------------------------------------------------

    def loss_from_raw(self, raw: torch.Tensor, targets: dict[str, torch.Tensor]) -> torch.Tensor:
        """The training loss of raw outputs ``(B,)`` (see the module docstring)."""
        label = self.label(targets).to(raw.dtype)
        if self.hparams.task == "clearance":
            return F.mse_loss(raw, label * self.hparams.q_scale)
        if self.hparams.loss == "bce":
            return F.binary_cross_entropy_with_logits(raw, label)
        return F.mse_loss(torch.sigmoid(raw), label)

    def compute_loss(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """``(loss, raw outputs (B,))`` of a batch."""
        images, targets = batch
        raw = self.raw(images)
        return self.loss_from_raw(raw, targets), raw

    # ---- Lightning hooks -------------------------------------------------------------------

    def configure_optimizers(self) -> torch.optim.Optimizer | dict[str, object]:
        """Adam (the paper); the fused kernel on CPU and CUDA (~6 % faster steps on the CPU);
        with ``lr_schedule="cosine"`` its per-step half-cosine decay to 0 at the last step."""
        optimizer = torch.optim.Adam(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay,
            fused=self.device.type in ("cpu", "cuda"),
        )
        if self.hparams.lr_schedule == "constant":
            return optimizer
        total = self.trainer.estimated_stepping_batches
        if not math.isfinite(total) or total < 1:
            raise ValueError(f"lr_schedule 'cosine' needs a finite number of steps "
                             f"(trainer.max_steps or max_epochs); got {total}")
        scheduler = torch.optim.lr_scheduler.LambdaLR(
            optimizer, functools.partial(cosine_factor, total=int(total)))
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}

    def on_train_start(self) -> None:
        self.log("model/params", float(count_parameters(self.net)))

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor:
        loss, _ = self.compute_loss(batch)
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True,
                 batch_size=batch[0].shape[0])
        return loss

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        self._evaluation_step(batch, batch_idx, "val")

    def test_step(self, batch: Batch, batch_idx: int) -> None:
        self._evaluation_step(batch, batch_idx, "test")

    def predict_step(self, batch: Batch | torch.Tensor, batch_idx: int) -> torch.Tensor:
        images = batch[0] if isinstance(batch, (tuple, list)) else batch
        return self(images)

    def on_validation_epoch_end(self) -> None:
        self._end_evaluation_epoch("val")

    def on_test_epoch_end(self) -> None:
        self._end_evaluation_epoch("test")

    # ---- evaluation ------------------------------------------------------------------------

    def _metrics(self, stage: str) -> MaskMetrics | ClearanceMetrics:
        return self.val_metrics if stage == "val" else self.test_metrics

    def _evaluation_step(self, batch: Batch, batch_idx: int, stage: str) -> None:
        images, targets = batch
        raw = self.evaluation_raw(images)
        loss = self.loss_from_raw(raw, targets)
        self.log(f"{stage}/loss", loss, on_epoch=True, prog_bar=stage == "val",
                 batch_size=images.shape[0])
        output, label = self.output_from_raw(raw), self.label(targets)
        self._metrics(stage).update(output, label)
        if batch_idx == 0:
            n = SAMPLE_GRID_SIZE
            self._samples[stage] = (images[:n].cpu(), output[:n].cpu(), label[:n].cpu())

    def _end_evaluation_epoch(self, stage: str) -> None:
        metrics = self._metrics(stage)
        if stage not in self._samples:  # no batch evaluated (empty loader): nothing to log
            return
        values = metrics.compute()
        self.log_dict({f"{stage}/{k}": v for k, v in values.items() if math.isfinite(v)})
        if not self.trainer.sanity_checking:
            self._log_figures(stage, metrics)
        if stage == "test" and isinstance(metrics, MaskMetrics):
            self.test_curve = metrics.curve()
        metrics.reset()
        self._samples.pop(stage, None)

    def _log_figures(self, stage: str, metrics: MaskMetrics | ClearanceMetrics) -> None:
        writers = [lg.experiment for lg in self.loggers if isinstance(lg, TensorBoardLogger)]
        if not writers:
            return
        figures: dict[str, Figure] = {}
        if isinstance(metrics, MaskMetrics):
            figures["threshold_curves"] = threshold_curves_figure({stage: metrics.curve()})
        else:
            pred, true = metrics.pairs()
            figures["scatter"] = clearance_scatter_figure(true, pred)
            figures["interval_mse"] = interval_mse_figure(metrics.interval_errors())
        if stage in self._samples:
            images, output, label = self._samples[stage]
            name = "p" if self.hparams.task == "mask" else "Q_cl"
            figures["samples"] = sample_grid_figure(images, output, label, value_name=name)
        for writer in writers:
            for tag, fig in figures.items():
                writer.add_figure(f"{stage}/{tag}", fig, global_step=self.global_step)
