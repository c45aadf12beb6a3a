"""What every evaluation task is given: where to write, the seed, the data and the networks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # torch and Lightning load only when a task asks for the networks
    from cagelearn.checkpoints import ModelRef
    from cagelearn.pipeline import CagePipeline


@dataclass(frozen=True)
class EvalContext:
    """Inputs shared by the evaluation tasks.

    Attributes:
        out_dir: the run directory; figures, tables and ``results.json`` go here.
        seed: the task's random seed (every random draw derives from it).
        data_root: a dataset folder (``manifest.json`` inside), by default the shipped PC-band.
        mask_model, clearance_model: model references of the CageMaskNN and CageClearanceNN:
            ``"pretrained"`` (the shipped networks), checkpoint files or ``train.py`` run
            directories (see :func:`cagelearn.checkpoints.resolve_checkpoint`).
        device: where the networks run (``"cpu"``, ``"cuda"``).
        symmetry_views: the symmetric copies both networks average over (None: their own; see
            :meth:`cagelearn.pipeline.CagePipeline.from_checkpoints`).
    """

    out_dir: Path
    seed: int
    data_root: Path
    mask_model: ModelRef = "pretrained"
    clearance_model: ModelRef = "pretrained"
    device: str = "cpu"
    symmetry_views: int | None = None

    def pipeline(self, threshold: float | None = None) -> CagePipeline:
        """The CagePipeline of the two networks, its p_cage calibrated when the mask network
        carries a calibration; ``threshold`` None: the calibrated one (else 0.5)."""
        from cagelearn.pipeline import CagePipeline

        return CagePipeline.from_checkpoints(
            self.mask_model, self.clearance_model, device=self.device, threshold=threshold,
            symmetry_views=self.symmetry_views,
        )


class EvalTask(Protocol):
    """An evaluation task: ``run`` writes its outputs into ``context.out_dir`` and returns the
    JSON-serialisable results. A task that runs no network may say so with an attribute
    ``uses_torch = False``: ``eval.py`` then leaves torch unimported (its start-up alone takes
    seconds)."""

    def run(self, context: EvalContext) -> dict[str, Any]: ...
