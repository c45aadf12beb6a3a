"""Reading CageLitModule / VAELitModule checkpoints safely: ``torch.load(weights_only=True)``
and checks.

A checkpoint is the dict Lightning's ``ModelCheckpoint`` writes; this module needs its
``state_dict`` and ``hyper_parameters`` (plain values only, which is what makes
``weights_only=True`` possible). Files that are truncated, are not torch checkpoints, or hold
another kind of model raise a ``ValueError`` naming the file.
"""

from __future__ import annotations

import pickle
from os import PathLike
from pathlib import Path
from typing import Any

import torch

from cagelearn.models.lit import CageLitModule
from cagelearn.models.vae import VAELitModule

TASKS = ("mask", "clearance", "vae")
_MARKER = {"mask": "arch", "clearance": "arch", "vae": "latent_dim"}
"""A hyperparameter every checkpoint of the task's module holds."""


def read_checkpoint(
    path: str | PathLike[str], task: str | None = None, map_location: str | torch.device = "cpu"
) -> dict[str, Any]:
    """The checkpoint dict at ``path``, loaded with ``weights_only=True`` and checked.

    ``task`` (``"mask"`` or ``"clearance"``: a CageLitModule, ``"vae"``: a VAELitModule; None:
    any) is the kind of model the checkpoint must hold. Raises ``FileNotFoundError`` for a
    missing file and ``ValueError`` naming the file for a truncated or non-checkpoint file or a
    checkpoint of another kind.
    """
    if task is not None and task not in TASKS:
        raise ValueError(f"task must be one of {TASKS} or None, got {task!r}")
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"checkpoint {str(file)!r} does not exist")
    try:
        content = torch.load(file, map_location=map_location, weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, EOFError, ValueError) as exc:
        raise ValueError(
            f"checkpoint {str(file)!r} cannot be read (truncated, or not a torch checkpoint): {exc}"
        ) from exc
    if not (
        isinstance(content, dict)
        and isinstance(content.get("state_dict"), dict)
        and isinstance(content.get("hyper_parameters"), dict)
    ):
        raise ValueError(
            f"checkpoint {str(file)!r} is not a Lightning checkpoint with state_dict and "
            "hyper_parameters"
        )
    found = content["hyper_parameters"].get("task")
    if found not in TASKS or _MARKER[found] not in content["hyper_parameters"]:
        raise ValueError(
            f"checkpoint {str(file)!r} does not hold a CageLitModule or VAELitModule "
            f"(task {found!r})"
        )
    if task is not None and found != task:
        raise ValueError(f"checkpoint {str(file)!r} holds a {found!r} model, expected {task!r}")
    return content


def load_model(
    path: str | PathLike[str], task: str | None = None, device: str | torch.device = "cpu"
) -> CageLitModule | VAELitModule:
    """The CageLitModule (task mask / clearance) or VAELitModule (task vae) stored at ``path``
    (see :func:`read_checkpoint`), on ``device``, in eval mode."""
    content = read_checkpoint(path, task, map_location=device)
    hparams = content["hyper_parameters"]
    module = VAELitModule if hparams["task"] == "vae" else CageLitModule
    try:
        model = module(**hparams)
        model.load_state_dict(content["state_dict"])
    except (TypeError, RuntimeError) as exc:
        raise ValueError(
            f"checkpoint {str(path)!r} does not match this version of {module.__name__}: {exc}"
        ) from exc
    return model.to(device).eval()
