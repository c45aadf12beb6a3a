"""The DataLoaders of cagelearn's DataModules: seeded shuffling that a resumed run picks up where
the killed one stopped, persistent workers.

A training run killed mid-epoch and resumed from its last checkpoint must see the batches the
run that was never killed saw, or "same seed, same numbers" holds only for runs that were
lucky. torch's shuffling draws each epoch's order from the loader's generator, whose state is not
in a Lightning checkpoint, and a resumed loader starts its epoch from the first batch. The
:class:`ResumableShuffle` sampler keeps torch's order (a run that is never killed is unchanged,
bit for bit) and records what a resumed run needs; its :class:`ResumableLoader` hands that
record to Lightning, which keeps it in every checkpoint and gives it back on resuming.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sized
from typing import Any

import lightning as L
import torch
from torch.utils.data import DataLoader, Dataset, RandomSampler

SAMPLER_STATE_KEYS = ("epoch", "step", "start", "now")


class ResumableShuffle(RandomSampler):
    """torch's :class:`~torch.utils.data.RandomSampler` on ``generator`` (the order of
    ``DataLoader(shuffle=True, generator=generator)``) that resumes a pass where it stopped.

    ``state_dict()`` records the pass in progress: its epoch, the trainer's optimizer step at
    its start, the generator state at its start and now. After ``load_state_dict`` the sampler
    waits for Lightning's ``set_epoch``: the same epoch replays the pass from its start state
    and leaves out the batches already trained (``steps() - step`` optimizer steps of
    ``batch_size`` samples: one batch a step); a later epoch (the checkpoint was written at
    an epoch's end) continues from the generator state at the checkpoint.

    Args:
        data_source: the training set.
        generator: the shuffle's generator (also the DataLoader's).
        batch_size: samples per batch.
        steps: the trainer's optimizer steps so far (``trainer.global_step``).
    """

    def __init__(self, data_source: Sized, generator: torch.Generator, batch_size: int,
                 steps: Callable[[], int]) -> None:
        super().__init__(data_source, generator=generator)
        self.batch_size = batch_size
        self._steps = steps
        self._epoch = 0
        self._pass: dict[str, Any] | None = None  # the pass in progress: epoch, step, start
        self._loaded: dict[str, Any] | None = None  # a loaded state, until its pass resumes

    def set_epoch(self, epoch: int) -> None:
        """Lightning's hook, before each epoch's pass (on resuming, also before the loaded
        epoch's end when the checkpoint was written there); applies a loaded state."""
        self._epoch = epoch
        if self._loaded is None or epoch == self._loaded["epoch"]:
            return  # nothing loaded, or __iter__ resumes the loaded pass
        if epoch < self._loaded["epoch"]:
            raise ValueError(f"the loader state is of epoch {self._loaded['epoch']}, after the "
                             f"epoch {epoch} being resumed: a checkpoint of another run?")
        self.generator.set_state(self._loaded["now"])  # the loaded pass had finished
        self._loaded = None

    def __iter__(self) -> Iterator[int]:
        loaded, self._loaded = self._loaded, None
        if loaded is None or loaded["epoch"] != self._epoch:
            self._pass = {"epoch": self._epoch, "step": self._steps(),
                          "start": self.generator.get_state()}
            return super().__iter__()
        self.generator.set_state(loaded["start"])
        self._pass = {k: loaded[k] for k in ("epoch", "step", "start")}
        skip = (self._steps() - loaded["step"]) * self.batch_size
        return itertools.islice(super().__iter__(), skip, None)

    def state_dict(self) -> dict[str, Any]:
        """The pass in progress (class doc); empty before the first pass."""
        if self._pass is None:
            return {}
        return {**self._pass, "now": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Resume from ``state`` (:meth:`state_dict`) at the next ``set_epoch``."""
        if not state:
            return
        missing = [k for k in SAMPLER_STATE_KEYS if k not in state]
        if missing:
            raise ValueError(f"a loader state lacks {missing}: not a ResumableShuffle state")
        self._loaded = dict(state)


class ResumableLoader(DataLoader):
    """A DataLoader whose state (Lightning saves and restores it with the fit loop) is its
    :class:`ResumableShuffle`'s; empty where Lightning put in another sampler (DDP's)."""

    def state_dict(self) -> dict[str, Any]:
        return self.sampler.state_dict() if isinstance(self.sampler, ResumableShuffle) else {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if isinstance(self.sampler, ResumableShuffle):
            self.sampler.load_state_dict(state_dict)


def trainer_steps(module: L.LightningDataModule) -> Callable[[], int]:
    """The optimizer steps of ``module``'s trainer so far (0 without a trainer)."""
    return lambda: 0 if module.trainer is None else int(module.trainer.global_step)


def split_loader(
    dataset: Dataset,
    batch_size: int,
    train: bool,
    seed: int,
    num_workers: int = 0,
    pin_memory: bool = False,
    drop_last: bool = False,
    steps: Callable[[], int] | None = None,
) -> DataLoader:
    """A loader of one split: the training split a :class:`ResumableLoader` shuffled by a
    generator seeded with ``seed`` (same seed, same batches; ``steps`` gives the trainer's
    optimizer steps, none when omitted), the others in order; workers persist across epochs.
    ``drop_last`` applies to the training split only."""
    generator = torch.Generator().manual_seed(seed) if train else None
    sampler = (ResumableShuffle(dataset, generator, batch_size, steps or (lambda: 0))
               if train else None)
    return (ResumableLoader if train else DataLoader)(
        dataset,
        batch_size=batch_size,
        sampler=sampler,
        drop_last=drop_last and train,
        generator=generator,
        num_workers=num_workers,
        persistent_workers=num_workers > 0,
        pin_memory=pin_memory,
    )
