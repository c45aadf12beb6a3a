"""What every evaluation task is given: where to write, the seed, the data and the networks."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from cagelearn.pipeline import CagePipeline

TRAIN_DEFAULT_MODELS = (
    "python train.py -m task=mask,clearance hydra.sweep.dir=outputs/models/pc_band "
    "hydra.sweep.subdir='${task.name}'"
)
"""The one command that trains the default networks of ``eval.py`` on the shipped PC-band data
(run directories ``outputs/models/pc_band/mask`` and ``.../clearance``)."""


def resolve_checkpoint(path: str | Path) -> Path:
    """The checkpoint file that ``path`` names: the file itself, or for a ``train.py`` run
    directory the best checkpoint recorded in its ``metrics.json`` (else ``checkpoints/last.ckpt``).

    Raises:
        FileNotFoundError: nothing usable at ``path``; the message gives the command that
            trains the default networks.
    """
    path = Path(path)
    if path.is_file():
        return path
    candidates = []
    metrics = path / "metrics.json"
    if metrics.is_file():
        best = json.loads(metrics.read_text()).get("best_model_path") or ""
        if best:
            candidates.append(Path(best))
    candidates.append(path / "checkpoints" / "last.ckpt")
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"no checkpoint at {path} (neither a file nor a train.py run directory with one); "
        f"train the default networks with:\n  {TRAIN_DEFAULT_MODELS}\n"
        "or pass models.mask=... models.clearance=... (checkpoint files or run directories)"
    )


@dataclass(frozen=True)
class EvalContext:
    """Inputs shared by the evaluation tasks.

    Attributes:
        out_dir: the run directory; figures, tables and ``results.json`` go here.
        seed: the task's random seed (every random draw derives from it).
        data_root: a dataset folder (``manifest.json`` inside), by default the shipped PC-band.
        mask_model, clearance_model: checkpoint files or ``train.py`` run directories of the
            CageMaskNN and CageClearanceNN (see :func:`resolve_checkpoint`).
        device: where the networks run (``"cpu"``, ``"cuda"``).
    """

    out_dir: Path
    seed: int
    data_root: Path
    mask_model: Path
    clearance_model: Path
    device: str = "cpu"

    def pipeline(self, threshold: float = 0.5) -> CagePipeline:
        """The CagePipeline of the two networks (``FileNotFoundError`` with the training
        command if they are missing)."""
        return CagePipeline.from_checkpoints(
            resolve_checkpoint(self.mask_model),
            resolve_checkpoint(self.clearance_model),
            device=self.device,
            threshold=threshold,
        )


class EvalTask(Protocol):
    """An evaluation task: ``run`` writes its outputs into ``context.out_dir`` and returns the
    JSON-serialisable results."""

    def run(self, context: EvalContext) -> dict[str, Any]: ...
