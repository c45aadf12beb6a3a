"""The paper's pipeline (Sec. VI-C, Fig. 14): CageMaskNN, then CageClearanceNN where it says cage.

``CagePipeline`` renders a scene (object and tool disk unions, workspace units) into the
``(2, 64, 64)`` network input, asks the mask network for the probability ``p_cage`` that the
configuration is in C_cage (calibrated to the sampler's natural C_cage rate when the network
carries a :class:`~cagelearn.calibration.Calibration`) and, where ``p_cage >= threshold``, the
clearance network for Q_cl (workspace units); elsewhere ``q_cl = -1``.
``CagePipeline.from_pretrained()`` gives the shipped networks (docs/pretrained.md).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from torch import nn

from cagelearn.calibration import Calibration
from cagelearn.checkpoints import PRETRAINED, ModelRef, load_calibration, load_model
from cagelearn.geometry import as_disks
from cagelearn.models.lit import CageLitModule
from cagelearn.render import NETWORK_INPUT_SIZE, render_disks, render_disks_batch

DEFAULT_CHUNK_SIZE = 256
"""Configurations per network call of :class:`CagePipeline` (see its ``chunk_size``)."""

SMALL_BATCH = 16
"""Chunks of at most this many configurations run through TorchScript-frozen copies of
CageLitModules: on tiny batches PyTorch's per-module overhead dominates, and one configuration
took 1.05 ms through the frozen copies against 1.68 ms eagerly (docs/training.md)."""

NOT_CAGED: float = -1.0
"""``q_cl`` reported where the mask network says the configuration is not in C_cage."""


@dataclass(frozen=True)
class PipelineResult:
    """One configuration: ``p_cage`` in [0, 1] and ``q_cl`` in workspace units (-1: not caged)."""

    p_cage: float
    q_cl: float


def frozen_copy(model: nn.Module, device: torch.device) -> nn.Module:
    """A frozen TorchScript trace of a CageLitModule's forward (its net and output transform);
    any other module is returned as it is."""
    if not isinstance(model, CageLitModule):
        return model
    example = torch.zeros(1, 2, NETWORK_INPUT_SIZE, NETWORK_INPUT_SIZE, device=device)
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", torch.jit.TracerWarning)  # the input-shape check
        # Deprecated since PyTorch 2.13 for torch.compile / torch.export, but on this CPU only
        # the frozen trace cuts the per-call overhead (per network: 0.35 ms traced, 0.96 ms
        # eager, 0.99 ms exported; docs/training.md).
        warnings.filterwarnings("ignore", r"`torch\.jit\.", DeprecationWarning)
        return torch.jit.freeze(torch.jit.trace(model.predictor().eval(), example))


class CagePipeline:
    """Mask network, then clearance network, on rendered scenes (see the module docstring).

    Args:
        mask_model: maps images ``(B, 2, 64, 64)`` float32 to ``p_cage`` ``(B,)``.
        clearance_model: maps images ``(B, 2, 64, 64)`` float32 to Q_cl ``(B,)`` (workspace units).
        threshold: ``p_cage`` at or above which a configuration counts as caged, in (0, 1);
            None: the calibration's threshold (chosen on val), else 0.5.
        device: where the models run.
        chunk_size: configurations rendered and run through the networks at a time. On a CPU,
            chunks of a few hundred stay in cache and run ~1.5x faster than one batch of
            thousands (docs/training.md). A network averaging over ``symmetry_views`` copies
            is run on ``chunk_size // views`` configurations at a time, so each call still
            sees about ``chunk_size`` images.
        calibration: maps the mask network's raw probability to ``p_cage`` (None: as it is).

    Chunks of at most :data:`SMALL_BATCH` configurations go through frozen TorchScript copies
    of the models that are CageLitModules (same outputs), made on first use: build a new
    pipeline after changing the models' weights.
    """

    def __init__(
        self,
        mask_model: nn.Module,
        clearance_model: nn.Module,
        threshold: float | None = None,
        device: str | torch.device = "cpu",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        calibration: Calibration | None = None,
    ) -> None:
        if threshold is None:
            threshold = calibration.threshold if calibration is not None else 0.5
        if not 0 < threshold < 1:
            raise ValueError(f"threshold must lie strictly between 0 and 1, got {threshold!r}")
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive int, got {chunk_size!r}")
        self.chunk_size = chunk_size
        self.device = torch.device(device)
        self.mask_model = mask_model.to(self.device).eval()
        self.clearance_model = clearance_model.to(self.device).eval()
        self.threshold = float(threshold)
        self.calibration = calibration
        self._small_batch_models: tuple[nn.Module, nn.Module] | None = None
        self._object_key: bytes | None = None
        self._object_image: NDArray[np.float32] | None = None

    @classmethod
    def from_checkpoints(
        cls,
        mask: ModelRef,
        clearance: ModelRef,
        device: str | torch.device = "cpu",
        threshold: float | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        calibrated: bool = True,
        symmetry_views: int | None = None,
    ) -> CagePipeline:
        """The pipeline of a mask-task and a clearance-task CageLitModule, each named by a model
        reference (``"pretrained"``, a checkpoint file or a ``train.py`` run directory; loaded
        with ``weights_only=True``; a file of the wrong kind raises ``ValueError`` naming it).
        ``calibrated``: use the mask network's calibration if it carries one.
        ``symmetry_views``: the symmetric copies both networks average over (None: each
        network's own, 8 for the shipped ones; 1 runs them 8x faster, less accurately)."""
        return cls(
            load_model(mask, task="mask", device=device, symmetry_views=symmetry_views),
            load_model(clearance, task="clearance", device=device,
                       symmetry_views=symmetry_views),
            threshold=threshold,
            device=device,
            chunk_size=chunk_size,
            calibration=load_calibration(mask) if calibrated else None,
        )

    @classmethod
    def from_pretrained(
        cls,
        device: str | torch.device = "cpu",
        threshold: float | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        symmetry_views: int | None = None,
    ) -> CagePipeline:
        """The shipped CageMaskNN (calibrated) and CageClearanceNN, checksum-verified (see
        docs/pretrained.md for their data, training and test metrics); ``symmetry_views`` as
        in :meth:`from_checkpoints`."""
        return cls.from_checkpoints(PRETRAINED, PRETRAINED, device, threshold, chunk_size,
                                    symmetry_views=symmetry_views)

    def with_threshold(self, threshold: float) -> CagePipeline:
        """A pipeline of the same networks and calibration at another ``threshold``."""
        return CagePipeline(self.mask_model, self.clearance_model, threshold, self.device,
                            self.chunk_size, self.calibration)

    def object_image(self, object_disks: ArrayLike) -> NDArray[np.float32]:
        """The object channel ``(64, 64)`` (read-only); the last object's image is kept and
        reused."""
        disks = as_disks(object_disks, "object_disks")
        key = disks.tobytes()
        if key != self._object_key:
            image = render_disks(disks)
            image.flags.writeable = False  # shared by every later call for this object
            self._object_image, self._object_key = image, key
        return self._object_image

    def render(
        self, object_disks: ArrayLike, tool_disks_list: Sequence[ArrayLike]
    ) -> NDArray[np.float32]:
        """Network inputs ``(B, 2, 64, 64)`` of one object among ``B`` tool sets ``(M_b, 3)``:
        equal to stacking ``cagelearn.render.render_scene`` of each scene, but laid out
        channels-last in memory (the layout the networks run in, so no copy is needed)."""
        tools = [as_disks(t, f"tool_disks_list[{b}]") for b, t in enumerate(tool_disks_list)]
        counts = np.array([t.shape[0] for t in tools], dtype=np.int64)
        padded = np.zeros((len(tools), int(counts.max(initial=1)), 3))
        for b, t in enumerate(tools):
            padded[b, : t.shape[0]] = t
        n = NETWORK_INPUT_SIZE
        images = np.empty((len(tools), n, n, 2), np.float32).transpose(0, 3, 1, 2)
        images[:, 0] = self.object_image(object_disks)
        images[:, 1] = render_disks_batch(padded, counts)
        return images

    def predict(self, images: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``p_cage`` and ``q_cl`` ``(B,)`` of network inputs ``(B, 2, 64, 64)``, in chunks of
        ``chunk_size``; the clearance network runs only on configurations with
        ``p_cage >= threshold``."""
        x = torch.as_tensor(np.asarray(images, dtype=np.float32), device=self.device)
        if x.ndim != 4 or x.shape[1:] != (2, NETWORK_INPUT_SIZE, NETWORK_INPUT_SIZE):
            raise ValueError(f"images must have shape (B, 2, 64, 64), got {tuple(x.shape)}")
        x = x.contiguous(memory_format=torch.channels_last)
        p_cage = torch.empty(x.shape[0], dtype=torch.float64)
        q_cl = torch.full_like(p_cage, NOT_CAGED)
        with torch.inference_mode():
            step = max(1, self.chunk_size // self.views)
            for start in range(0, x.shape[0], step):
                chunk = x[start : start + step]
                mask_model, clearance_model = self._models_for(chunk.shape[0])
                p = self._calibrated(mask_model(chunk).double().cpu())
                p_cage[start : start + chunk.shape[0]] = p
                caged = p >= self.threshold
                if bool(caged.all()):
                    q = clearance_model(chunk).double().cpu()
                    q_cl[start : start + chunk.shape[0]] = q
                elif bool(caged.any()):
                    rows = torch.nonzero(caged).squeeze(1)
                    q = clearance_model(chunk[rows.to(self.device)]).double().cpu()
                    q_cl[start + rows] = q
        return p_cage.numpy(), q_cl.numpy()

    def _calibrated(self, p: torch.Tensor) -> torch.Tensor:
        """``p_cage`` of the mask network's raw probabilities (float64)."""
        if self.calibration is None:
            return p
        return torch.from_numpy(self.calibration(p.numpy()))

    def _models_for(self, batch: int) -> tuple[nn.Module, nn.Module]:
        """The (mask, clearance) models to run on a chunk of ``batch`` configurations."""
        if batch > SMALL_BATCH:
            return self.mask_model, self.clearance_model
        if self._small_batch_models is None:
            self._small_batch_models = (
                frozen_copy(self.mask_model, self.device),
                frozen_copy(self.clearance_model, self.device),
            )
        return self._small_batch_models

    @property
    def views(self) -> int:
        """The most symmetric copies either network averages over (1 for plain modules)."""
        return max(int(getattr(model, "hparams", {}).get("symmetry_views", 1))
                   for model in (self.mask_model, self.clearance_model))

    def evaluate_batch(
        self, object_disks: ArrayLike, tool_disks_list: Sequence[ArrayLike]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``p_cage`` and ``q_cl`` ``(B,)`` of one object (disks ``(N, 3)``) among ``B`` tool
        sets (disks ``(M_b, 3)`` each); ``q_cl = -1`` where ``p_cage < threshold``."""
        if len(tool_disks_list) == 0:
            raise ValueError("tool_disks_list is empty: at least one tool set is needed")
        size = self.chunk_size
        results = [
            self.predict(self.render(object_disks, tool_disks_list[start : start + size]))
            for start in range(0, len(tool_disks_list), size)
        ]
        return tuple(np.concatenate(parts) for parts in zip(*results, strict=True))

    def evaluate(self, object_disks: ArrayLike, tool_disks: ArrayLike) -> PipelineResult:
        """The result of one configuration: object disks ``(N, 3)``, tool disks ``(M, 3)``."""
        p_cage, q_cl = self.evaluate_batch(object_disks, [tool_disks])
        return PipelineResult(p_cage=float(p_cage[0]), q_cl=float(q_cl[0]))
