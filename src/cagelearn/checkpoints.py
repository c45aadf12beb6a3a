"""Loading networks, in one place: the shipped pretrained weights, user checkpoints and
``train.py`` run directories, all read with ``torch.load(weights_only=True)`` and checked.

A checkpoint is a dict with the model's ``state_dict`` and ``hyper_parameters`` (plain values
only, which is what makes ``weights_only=True`` possible) and, for a calibrated CageMaskNN, its
``calibration`` (:class:`cagelearn.calibration.Calibration` as plain values). Lightning's
``ModelCheckpoint`` files are such dicts; the shipped weights (:data:`PRETRAINED_DIR`) are the
same dict without the training state, listed with their sha256 in ``manifest.json``.

A *model reference* (:func:`resolve_checkpoint`) is ``"pretrained"`` (the shipped network of the
task), a checkpoint file, or a ``train.py`` run directory (its best checkpoint). Missing,
truncated, tampered or wrong-kind files raise an error naming the file and how to restore it.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Callable, Mapping
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cagelearn.calibration import Calibration
from cagelearn.models.lit import CageLitModule
from cagelearn.models.vae import VAE, VAELitModule
from cagelearn.validation import check_int

TASKS = ("mask", "clearance", "vae")
_MARKER = {"mask": "arch", "clearance": "arch", "vae": "latent_dim"}
"""A hyperparameter every checkpoint of the task's module holds."""

PRETRAINED = "pretrained"
"""The model reference of the shipped network of a task."""

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
"""The shipped weights (package data): ``<task>.pt``, ``manifest.json``, model cards."""

PRETRAINED_MANIFEST = PRETRAINED_DIR / "manifest.json"

RETRAIN_PRETRAINED = "python -m sweeps.pretrained --task {task}"
"""The one command that retrains a shipped network and rewrites its entry (docs/pretrained.md)."""

ModelRef = str | PathLike[str]


def pretrained_manifest() -> dict[str, Any]:
    """The shipped weights' manifest: ``{"files": {task: {"file", "sha256", "bytes", ...}}}``."""
    if not PRETRAINED_MANIFEST.is_file():
        raise FileNotFoundError(
            f"the pretrained weights' manifest {PRETRAINED_MANIFEST} is missing; restore it with "
            "`git checkout -- src/cagelearn/pretrained` or reinstall cagelearn"
        )
    return json.loads(PRETRAINED_MANIFEST.read_text())


def sha256_of(path: Path) -> str:
    """Hex sha256 of the file at ``path``."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def pretrained_file(task: str) -> Path:
    """The shipped weights of ``task`` after checking them against the manifest's sha256.

    Raises ``FileNotFoundError`` (missing) or ``ValueError`` (checksum mismatch: truncated or
    tampered) naming the file and saying how to restore or retrain it.
    """
    _check_task(task)
    entry = pretrained_manifest()["files"].get(task)
    if entry is None:
        raise FileNotFoundError(f"no pretrained {task!r} network is shipped (manifest "
                                f"{PRETRAINED_MANIFEST}); train one with "
                                f"{RETRAIN_PRETRAINED.format(task=task)}")
    path = PRETRAINED_DIR / entry["file"]
    restore = (f"restore it with `git checkout -- src/cagelearn/pretrained/{entry['file']}` "
               f"(or reinstall cagelearn), or retrain it with "
               f"`{RETRAIN_PRETRAINED.format(task=task)}`")
    if not path.is_file():
        raise FileNotFoundError(f"pretrained weights file {path} is missing; {restore}")
    found = sha256_of(path)
    if found != entry["sha256"]:
        raise ValueError(
            f"pretrained weights file {path} does not match its sha256 in {PRETRAINED_MANIFEST} "
            f"({found[:12]}... instead of {entry['sha256'][:12]}...: truncated or changed); "
            f"{restore}"
        )
    return path


def resolve_checkpoint(ref: ModelRef, task: str | None = None) -> Path:
    """The checkpoint file that the model reference ``ref`` names: ``"pretrained"`` (the shipped
    network of ``task``, checksum-verified), a file, or for a ``train.py`` run directory the
    best checkpoint recorded in its ``metrics.json`` (else ``checkpoints/last.ckpt``).

    Raises ``FileNotFoundError`` when nothing usable is there.
    """
    if str(ref) == PRETRAINED:
        if task is None:
            raise ValueError("model reference 'pretrained' needs the task (mask, clearance, vae)")
        return pretrained_file(task)
    path = Path(ref)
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
    kind = f"{task} " if task else ""
    raise FileNotFoundError(
        f"no {kind}checkpoint at {path} (neither a file nor a train.py run directory with one); "
        f"use the shipped network ({PRETRAINED!r}) or a checkpoint file or run directory"
    )


def _check_task(task: str | None) -> None:
    if task is not None and task not in TASKS:
        raise ValueError(f"task must be one of {TASKS} or None, got {task!r}")


def read_checkpoint(
    path: str | PathLike[str], task: str | None = None, map_location: str | torch.device = "cpu"
) -> dict[str, Any]:
    """The checkpoint dict at ``path``, loaded with ``weights_only=True`` and checked.

    ``task`` (``"mask"`` or ``"clearance"``: a CageLitModule, ``"vae"``: a VAELitModule; None:
    any) is the kind of model the checkpoint must hold. Raises ``FileNotFoundError`` for a
    missing file and ``ValueError`` naming the file for a truncated or non-checkpoint file or a
    checkpoint of another kind.
    """
    _check_task(task)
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
    ref: ModelRef, task: str | None = None, device: str | torch.device = "cpu",
    symmetry_views: int | None = None,
) -> CageLitModule | VAELitModule:
    """The CageLitModule (task mask / clearance) or VAELitModule (task vae) that the model
    reference ``ref`` names (see :func:`resolve_checkpoint` and :func:`read_checkpoint`), in
    float32 on ``device``, in eval mode. ``symmetry_views``: the symmetric copies a
    CageLitModule evaluates over (None: the checkpoint's own; a mask network's calibration
    stays the one fitted for those)."""
    path = resolve_checkpoint(ref, task)
    content = read_checkpoint(path, task, map_location=device)
    hparams = content["hyper_parameters"]
    module = VAELitModule if hparams["task"] == "vae" else CageLitModule
    if symmetry_views is not None:
        if module is VAELitModule:
            raise ValueError(f"symmetry_views is for CageMaskNN / CageClearanceNN; "
                             f"{str(path)!r} holds a VAE")
        hparams = {**hparams, "symmetry_views": symmetry_views}
    try:
        model = module(**hparams)
        model.load_state_dict(content["state_dict"])  # fp16 weights are widened on copy
    except (TypeError, RuntimeError) as exc:
        raise ValueError(
            f"checkpoint {str(path)!r} does not match this version of {module.__name__}: {exc}"
        ) from exc
    return model.to(device).eval()


WARM_START_KEYS = ("task", "arch", "width")
"""The hyperparameters a warm start's checkpoint must share with the model it starts."""


def warm_start(model: CageLitModule, ref: ModelRef) -> Path:
    """Copy the network weights of the model reference ``ref`` (:func:`resolve_checkpoint`)
    into ``model`` (training state, optimizer and calibration are not taken); return the file.
    ``ValueError`` naming the hyperparameters of :data:`WARM_START_KEYS` that differ."""
    if not isinstance(model, CageLitModule):
        raise ValueError(f"warm starts are for CageMaskNN / CageClearanceNN; got a "
                         f"{type(model).__name__}")
    path = resolve_checkpoint(ref, model.hparams.task)
    content = read_checkpoint(path, model.hparams.task)
    found = content["hyper_parameters"]
    differ = [f"{key} {found.get(key)!r} != {model.hparams[key]!r}" for key in WARM_START_KEYS
              if found.get(key) != model.hparams[key]]
    if differ:
        raise ValueError(f"cannot warm-start from {str(path)!r}: its network differs "
                         f"({'; '.join(differ)})")
    net_state = {key.removeprefix("net."): value for key, value in content["state_dict"].items()
                 if key.startswith("net.")}
    model.net.load_state_dict(net_state)  # fp16 weights are widened on copy
    return path


def load_calibration(ref: ModelRef) -> Calibration | None:
    """The calibration stored with the CageMaskNN that ``ref`` names (None if it has none)."""
    content = read_checkpoint(resolve_checkpoint(ref, "mask"), "mask")
    values = content.get("calibration")
    return None if values is None else Calibration.from_dict(dict(values))


def store_calibration(path: str | PathLike[str], calibration: Calibration) -> None:
    """Add ``calibration`` to the CageMaskNN checkpoint file at ``path`` (rewritten atomically:
    a kill leaves the old or the new file, never half of one)."""
    file = Path(path)
    content = read_checkpoint(file, "mask")
    content["calibration"] = calibration.to_dict()
    _atomic_save(content, file)


def export_weights(
    source: str | PathLike[str], target: str | PathLike[str], half: bool = False,
    hyperparameters: Mapping[str, Any] | None = None,
) -> Path:
    """Write the checkpoint ``source`` as a weights-only file at ``target``: its
    ``state_dict`` (floating tensors in float16 if ``half``), ``hyper_parameters`` (updated
    by ``hyperparameters``, e.g. ``{"symmetry_views": 8}``) and its ``calibration`` if any; no
    optimizer or trainer state."""
    content = read_checkpoint(source)
    state = {
        k: (v.half() if half and v.is_floating_point() else v).contiguous()
        for k, v in content["state_dict"].items()
    }
    out: dict[str, Any] = {"state_dict": state, "hyper_parameters": {
        **content["hyper_parameters"], **(hyperparameters or {})}}
    if "calibration" in content:
        out["calibration"] = content["calibration"]
    file = Path(target)
    file.parent.mkdir(parents=True, exist_ok=True)
    _atomic_save(out, file)
    return file


def _atomic_save(content: dict[str, Any], file: Path) -> None:
    partial = file.with_name(file.name + ".partial")
    torch.save(content, partial)
    partial.replace(file)


def load_encoder(
    ref: ModelRef = PRETRAINED, device: str | torch.device = "cpu", batch_size: int = 64
) -> Callable[[np.ndarray], np.ndarray]:
    """The encoder of the VAE that ``ref`` names (default: the shipped one) as a function:
    float images ``(B, S, S)`` in [0, 1] (object = 1, ``S`` the model's image size, 256 by
    default) -> latent means ``(B, latent_dim)`` float32 (128 by default), computed in eval
    mode under ``torch.inference_mode()`` in chunks of ``batch_size`` on ``device``.

    A missing file raises ``FileNotFoundError``, a file that is not a VAE checkpoint
    ``ValueError``; the function raises ``ValueError`` for images of another shape or outside
    [0, 1].
    """
    batch_size = check_int("batch_size", batch_size, 1)
    net: VAE = load_model(ref, task="vae", device=device).net
    size = net.image_size

    def encode(images: np.ndarray) -> np.ndarray:
        arr = np.asarray(images, dtype=np.float32)
        if arr.ndim != 3 or arr.shape[1:] != (size, size):
            raise ValueError(f"images must have shape (B, {size}, {size}), got {arr.shape}")
        if arr.size and not (np.all(np.isfinite(arr)) and arr.min() >= 0 and arr.max() <= 1):
            raise ValueError("images must hold finite values in [0, 1]")
        out = np.empty((arr.shape[0], net.latent_dim), dtype=np.float32)
        with torch.inference_mode():
            for start in range(0, arr.shape[0], batch_size):
                chunk = torch.from_numpy(arr[start : start + batch_size, None]).to(device)
                out[start : start + batch_size] = net.encode(chunk)[0].float().cpu().numpy()
        return out

    return encode
