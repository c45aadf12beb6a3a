"""The DataLoaders of cagelearn's DataModules: seeded shuffling, persistent workers."""

from __future__ import annotations

import torch
from torch.utils.data import DataLoader, Dataset


def split_loader(
    dataset: Dataset,
    batch_size: int,
    train: bool,
    seed: int,
    num_workers: int = 0,
    pin_memory: bool = False,
    drop_last: bool = False,
) -> DataLoader:
    """A loader of one split: the training split shuffled by a generator seeded with ``seed``
    (same seed, same batches), the others in order; workers persist across epochs.
    ``drop_last`` applies to the training split only."""
    return DataLoader(
        dataset,
        batch_size=batch_size,
        shuffle=train,
        drop_last=drop_last and train,
        generator=torch.Generator().manual_seed(seed) if train else None,
        num_workers=num_workers,
        persistent_workers=num_workers > 0,
        pin_memory=pin_memory,
    )
