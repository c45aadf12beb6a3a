"""Scoring trained networks outside the Trainer: on any loader, per group of objects.

Used for the model cards of the shipped networks (metrics per shape source on unseen objects)
and for checking that the shipped weights reproduce them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader
from torchmetrics.functional.classification import binary_auroc, binary_average_precision

from cagelearn.data.datamodule import CageDataModule
from cagelearn.data.object_images import render_objects
from cagelearn.data.store import DatasetStore
from cagelearn.models.lit import CageLitModule
from cagelearn.models.vae import VAE, VAELitModule, vae_loss
from cagelearn.render import OBJECT_IMAGE_SIZE


def predict(
    model: CageLitModule, loader: DataLoader
) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]:
    """The model's outputs ``(N,)`` (mask: raw ``p_cage``; clearance: Q_cl in workspace units)
    over every batch of ``loader``, in eval mode, and the batches' targets ``(N,)`` by name."""
    predictor = model.predictor().eval()
    outputs, targets = [], []
    with torch.inference_mode():
        for images, target in loader:
            outputs.append(predictor(images.to(model.device)).double().cpu().numpy())
            targets.append({k: v.double().numpy() for k, v in target.items()})
    return np.concatenate(outputs), {k: np.concatenate([t[k] for t in targets])
                                     for k in targets[0]}


def cage_scores(
    model: CageLitModule, loader: DataLoader, groups: Mapping[int, str] | None = None
) -> dict[str, dict[str, float]]:
    """Scores of ``model`` on ``loader``: mask ``auroc``, ``ap``, ``n``, ``cage_fraction``;
    clearance ``mse`` (on labels scaled by the model's ``q_scale``, as ``test/mse``), ``mae``
    (workspace units), ``n``; under ``"all"`` and under each group name of ``groups``
    (object index -> group, e.g. shape source)."""
    outputs, targets = predict(model, loader)
    objects = targets["object_index"].astype(np.int64)
    selections = {"all": np.ones(outputs.size, dtype=bool)}
    for name in sorted(set((groups or {}).values())):
        members = [i for i, g in (groups or {}).items() if g == name]
        selections[name] = np.isin(objects, members)
    out = {}
    for name, rows in selections.items():
        if rows.any():
            out[name] = scores_of(model, outputs[rows],
                                  {k: v[rows] for k, v in targets.items()})
    return out


def scores_of(model: CageLitModule, outputs: NDArray[np.float64],
              targets: Mapping[str, NDArray[np.float64]]) -> dict[str, float]:
    """The :func:`cage_scores` of ``model``'s ``outputs`` ``(N,)`` against ``targets``
    (``in_cage`` for the mask task, ``q_cl`` for the clearance task, ``(N,)`` each)."""
    if model.hparams.task == "mask":
        labels = torch.from_numpy(targets["in_cage"].round().astype(np.int64))
        probs = torch.from_numpy(outputs).float()
        both = 0 < int(labels.sum()) < labels.numel()
        return {
            "auroc": float(binary_auroc(probs, labels)) if both else float("nan"),
            "ap": float(binary_average_precision(probs, labels)) if both else float("nan"),
            "n": int(labels.numel()),
            "cage_fraction": float(labels.float().mean()),
        }
    scale = float(model.hparams.q_scale)
    error = outputs - targets["q_cl"]
    return {"mse": float(np.mean((scale * error) ** 2)), "mae": float(np.mean(np.abs(error))),
            "n": int(error.size)}


def vae_reconstruction(net: VAE, images: torch.Tensor, batch_size: int = 32) -> dict[str, float]:
    """``{"loss", "recon", "kl"}`` (nats per image) of ``net`` in eval mode (``z = mu``) on
    object images ``(N, 1, S, S)``, as they are (not inverted, not augmented)."""
    net.eval()
    sums = {"loss": 0.0, "recon": 0.0, "kl": 0.0}
    with torch.inference_mode():
        for start in range(0, images.shape[0], batch_size):
            x = images[start : start + batch_size]
            logits, mu, logvar = net(x)
            for key, value in vae_loss(logits, x, mu, logvar, beta=1.0).items():
                sums[key] += float(value) * x.shape[0]
    return {key: value / images.shape[0] for key, value in sums.items()}


def source_groups(root: str | Path) -> dict[int, str]:
    """Object index -> ``"mesh"`` or ``"procedural"`` (procedural families and glyphs) of the
    dataset at ``root``."""
    return {r.index: "mesh" if r.family == "mesh" else "procedural"
            for r in DatasetStore.open(root).objects}


def split_scores(
    task: str, model: CageLitModule | VAELitModule, root: str | Path
) -> dict[str, dict[str, float]]:
    """Scores of ``model`` (``task`` mask, clearance or vae) on the test split of the dataset
    at ``root``, under ``"all"``, ``"mesh"`` and ``"procedural"``: :func:`cage_scores` on the
    balanced (mask) or C_cage-only (clearance) test set with the training data's seed 0, or
    :func:`vae_reconstruction` of the test objects' images."""
    if task == "vae":
        objects = [r for r in DatasetStore.open(root).objects if r.split == "test"]
        out = {}
        for group in ("all", "mesh", "procedural"):
            disks = [r.disks for r in objects
                     if group == "all" or (r.family == "mesh") == (group == "mesh")]
            if disks:
                images = render_objects(disks, OBJECT_IMAGE_SIZE, "rendering test")
                out[group] = {**vae_reconstruction(model.net, images), "n": len(disks)}
        return out
    datamodule = CageDataModule(root=str(root), task=task, seed=0)
    return cage_scores(model, datamodule.test_dataloader(), source_groups(root))
