"""``CageDataModule``: train / val / test sets of a dataset on disk, split by object.

* **mask** task: training set = every non-cage configuration of the training objects plus the
  C_cage ones oversampled with exact quarter-turn copies until C_cage makes ``cage_ratio`` of it
  (:func:`~cagelearn.data.composition.oversampled_train`); val / test = every C_cage
  configuration of the split plus a seeded sample of non-cage ones so that C_cage makes
  ``eval_cage_fraction`` (the paper: 50 %) of it (:func:`~.composition.balanced_eval`).
* **clearance** task: C_cage configurations only, the training ones in all four quarter turns if
  ``rotations`` (:func:`~.composition.cage_only`).

Batches: ``images`` float32 ``(B, 2, 64, 64)`` and ``targets`` with ``in_cage``, ``q_cl``,
``eps_col`` float32 ``(B,)`` and ``object_index`` int64 ``(B,)`` (see
:class:`~cagelearn.data.torch_dataset.CageDataset`). See docs/training_data.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from torch.utils.data import DataLoader

from cagelearn.data.composition import (
    SPLITS,
    Composition,
    balanced_eval,
    cage_only,
    check_fraction,
    objects_by_split,
    oversampled_train,
    subset_objects,
)
from cagelearn.data.loaders import split_loader, trainer_steps
from cagelearn.data.schema import LABELLER_CODES
from cagelearn.data.store import DatasetStore
from cagelearn.data.torch_dataset import CageDataset
from cagelearn.validation import check_int

TASKS: tuple[str, ...] = ("mask", "clearance")

_STREAMS = {"objects": 0, "train": 1, "val": 2, "test": 3}
"""Random stream of each use: ``numpy.random.default_rng([seed, _STREAMS[use]])``, so e.g. the
val / test sets do not change with ``n_objects`` or ``cage_ratio``."""


class CageDataModule(L.LightningDataModule):
    """The sets of the dataset at ``root`` for ``task`` (see the module docstring).

    Args:
        root: dataset folder (``manifest.json`` inside).
        task: ``"mask"`` (CageMaskNN) or ``"clearance"`` (CageClearanceNN).
        n_objects: train on a seeded subset of this many training objects (None: all), drawn
            among those with a C_cage configuration; subsets of one seed are nested. Val / test
            always use all their objects.
        cage_ratio: fraction of C_cage items in the mask training set, in (0, 1).
        rotations: augment with exact quarter turns (mask: the oversampled C_cage copies cycle
            through 0/90/180/270° and non-cage items get random quarter turns; clearance: every
            training item in all four turns). Val / test are never rotated.
        eval_cage_fraction: fraction of C_cage items in the mask val / test sets, in (0, 1).
        batch_size: items per batch.
        num_workers: DataLoader worker processes (persistent when > 0).
        seed: seeds the object subset, the set compositions and the training shuffle.
        pin_memory: passed to the DataLoaders.
        oversample_near_boundary: in a dataset made with ``boundary_children``, repeat the
            near-boundary non-cage rows of the mask training set about as often as the C_cage
            rows (``oversampled_train``'s ``near_boundary``); no effect on other datasets.
    """

    def __init__(
        self,
        root: str,
        task: str = "mask",
        n_objects: int | None = None,
        cage_ratio: float = 0.1,
        rotations: bool = True,
        eval_cage_fraction: float = 0.5,
        batch_size: int = 100,
        num_workers: int = 0,
        seed: int = 0,
        pin_memory: bool = False,
        oversample_near_boundary: bool = True,
    ) -> None:
        super().__init__()
        if task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {task!r}")
        self.root = Path(root)
        self.task = task
        self.n_objects = None if n_objects is None else check_int("n_objects", n_objects, 1)
        self.cage_ratio = check_fraction("cage_ratio", cage_ratio)
        self.rotations = bool(rotations)
        self.eval_cage_fraction = check_fraction("eval_cage_fraction", eval_cage_fraction)
        self.batch_size = check_int("batch_size", batch_size, 1)
        self.num_workers = check_int("num_workers", num_workers, 0)
        self.seed = check_int("seed", seed, 0)
        self.pin_memory = bool(pin_memory)
        self.oversample_near_boundary = bool(oversample_near_boundary)
        self._near_boundary: np.ndarray | None = None
        self.datasets: dict[str, CageDataset] = {}
        self._objects: dict[str, np.ndarray] = {}
        self._candidates: dict[str, np.ndarray] = {}

    def setup(self, stage: str | None = None) -> None:
        """Open the dataset and compose all three sets (once; later calls do nothing)."""
        if self.datasets:
            return
        store = DatasetStore.open(self.root)
        shard = store.load_all()
        objects = objects_by_split({rec.index: rec.split for rec in store.objects})
        labelled = shard.labels.labeller != LABELLER_CODES["none"]
        # a subset draws only objects with a C_cage configuration: an object without one
        # trains no clearance at all, and a one-object mask set without it has one class
        caged = np.unique(shard.object_index[labelled & shard.labels.in_cage])
        try:
            objects["train"] = subset_objects(
                objects["train"], self.n_objects, self._rng("objects"), eligible=caged
            )
        except ValueError as exc:
            raise ValueError(
                f"{self.root}: split 'train' (objects with a C_cage configuration): {exc}"
            ) from exc
        if self.oversample_near_boundary:
            self._near_boundary = ~store.sampled_rows(shard.object_index)
        object_disks = store.object_disks()
        datasets, candidates = {}, {}
        for split in SPLITS:
            rows = np.flatnonzero(np.isin(shard.object_index, objects[split]) & labelled)
            try:
                composition = self._compose(split, shard.labels.in_cage, rows)
            except ValueError as exc:
                raise ValueError(
                    f"{self.root}: split {split!r} ({objects[split].size} objects), "
                    f"task {self.task!r}: {exc}"
                ) from exc
            datasets[split] = CageDataset(
                object_disks, shard, store.tool_kinds, composition.rows, composition.rotations
            )
            candidates[split] = rows
        self.datasets, self._candidates, self._objects = datasets, candidates, objects
        self.natural_datasets = {
            split: CageDataset(object_disks, shard, store.tool_kinds, rows)
            for split, rows in candidates.items()
        }

    def _rng(self, use: str) -> np.random.Generator:
        return np.random.default_rng([self.seed, _STREAMS[use]])

    def _compose(self, split: str, in_cage: np.ndarray, rows: np.ndarray) -> Composition:
        """The items of ``split`` drawn from its labelled shard rows ``rows``."""
        if self.task == "clearance":
            return cage_only(in_cage, rows, rotations=self.rotations and split == "train")
        if split == "train":
            return oversampled_train(
                in_cage, rows, self.cage_ratio, self.rotations, self._rng(split),
                self._near_boundary,
            )
        return balanced_eval(in_cage, rows, self.eval_cage_fraction, self._rng(split))

    def _loader(self, split: str) -> DataLoader:
        self.setup()
        return split_loader(self.datasets[split], self.batch_size, False, self.seed,
                            self.num_workers, self.pin_memory)

    def train_dataloader(self) -> DataLoader:
        """Shuffled (seeded by ``seed``) batches of the training set; a resumed fit goes on
        with the batches of the run it resumes (``loaders.ResumableLoader``)."""
        self.setup()
        return split_loader(self.datasets["train"], self.batch_size, True, self.seed,
                            self.num_workers, self.pin_memory, steps=trainer_steps(self))

    def val_dataloader(self) -> DataLoader:
        """Batches of the validation set, in set order."""
        return self._loader("val")

    def test_dataloader(self) -> DataLoader:
        """Batches of the test set, in set order."""
        return self._loader("test")

    def natural_dataloader(self, split: str) -> DataLoader:
        """Batches of every labelled configuration of ``split``'s objects, unturned, in shard
        order: the split at the sampler's natural C_cage prevalence (for calibration)."""
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        self.setup()
        return split_loader(self.natural_datasets[split], self.batch_size, False, self.seed,
                            self.num_workers, self.pin_memory)

    def summary(self) -> dict[str, Any]:
        """Plain-typed description for logging: dataset, task and, per split, ``objects``, the
        split's labelled ``configurations`` and ``cage_configurations`` on disk, and the set's
        ``size``, ``cage`` items, ``cage_fraction`` and ``rotated`` (items with a quarter turn)."""
        self.setup()
        out: dict[str, Any] = {"root": str(self.root), "task": self.task}
        for split in SPLITS:
            dataset = self.datasets[split]
            in_cage = dataset.shard.labels.in_cage
            candidates = self._candidates[split]
            cage = int(np.count_nonzero(in_cage[dataset.rows]))
            out[split] = {
                "objects": int(self._objects[split].size),
                "configurations": int(candidates.size),
                "cage_configurations": int(np.count_nonzero(in_cage[candidates])),
                "size": len(dataset),
                "cage": cage,
                "cage_fraction": cage / len(dataset),
                "rotated": int(np.count_nonzero(dataset.rotations)),
            }
        return out
