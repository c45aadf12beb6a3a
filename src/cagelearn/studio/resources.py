"""What every session shares, loaded once: the dataset, its known cages, the networks and
their placement region model.

The networks run on one thread of their own (:meth:`Resources.run_network`):
:class:`~cagelearn.pipeline.CagePipeline` caches the last object's image, which two sessions'
threads must not interleave, and a frozen network called from ever new threads ran ~100x slower
here than from one.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from cagelearn.acquisition.known import known_set
from cagelearn.data.store import DatasetStore
from cagelearn.evaluation.acquisition import labeller_options
from cagelearn.evaluation.region_rule import RegionModel
from cagelearn.evaluation.shipped_region import load_region_model
from cagelearn.planning.candidates import TransferSource
from cagelearn.tools import ToolKind

if TYPE_CHECKING:
    from cagelearn.pipeline import CagePipeline

T = TypeVar("T")
WARM_CALLS = 12
WARM_BATCH = 64
TRANSFER_METRIC = "hamming"
"""The query CLI's default transfer retrieval (``task.rerank_metric``)."""


class Resources:
    """The dataset at ``data_root`` and, on first use, its known cages and the networks."""

    def __init__(self, data_root: Path, load_networks: bool = True) -> None:
        self.store = DatasetStore.open(data_root)
        self.kinds: tuple[ToolKind, ...] = tuple(self.store.tool_kinds)
        self.labeller_options: dict[str, Any] = labeller_options(self.store)
        self.load_networks = load_networks
        self._network = ThreadPoolExecutor(max_workers=1, thread_name_prefix="studio-networks")
        self._load_lock = threading.Lock()

    def kind(self, name: str) -> ToolKind:
        """The tool kind called ``name``; ``ValueError`` for an unknown one."""
        for k in self.kinds:
            if k.name == name:
                return k
        raise ValueError(f"unknown tool kind {name!r}; the dataset has "
                         f"{[k.name for k in self.kinds]}")

    @cached_property
    def transfer(self) -> TransferSource:
        """The training split's partial cages, retrieved by Hamming distance (as the CLI)."""
        with self._load_lock:
            return TransferSource(known_set(self.store, "train"), TRANSFER_METRIC)

    @cached_property
    def pipelines(self) -> tuple[CagePipeline, CagePipeline] | None:
        """The shipped networks at their calibrated threshold, and a copy that runs the
        clearance network on every configuration (None with ``load_networks`` off)."""
        if not self.load_networks:
            return None
        with self._load_lock:
            import torch

            from cagelearn.evaluation.timing import WORST_CASE_THRESHOLD
            from cagelearn.pipeline import CagePipeline

            pipe = CagePipeline.from_pretrained()
            # one torch thread: as fast here on one configuration and on a heatmap's batch,
            # and no thread team spinning against the labeller's threads
            self.run_network(torch.set_num_threads, 1)
            return pipe, pipe.with_threshold(WORST_CASE_THRESHOLD)

    @cached_property
    def region_model(self) -> RegionModel:
        """The shipped placement region model of the shipped networks (the heatmap's region)."""
        return load_region_model().model

    def warm_up(self) -> None:
        """Load the known cages and the networks now, and run the networks a few times (the
        server does it in the background): TorchScript's profiling executor optimises a frozen
        network over its first calls, which take ~0.5 s each instead of ~2 ms."""
        _ = self.transfer
        pipes = self.pipelines
        if pipes is None:
            return
        obj = np.array([[0.0, 0.0, 6.0]])
        tools = [np.array([[x, 9.0, 2.0]]) for x in np.linspace(-8.0, 8.0, WARM_BATCH)]
        for _ in range(WARM_CALLS):
            self.run_network(pipes[1].evaluate_batch, obj, tools[:1])
        self.run_network(pipes[1].evaluate_batch, obj, tools)

    def run_network(self, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)`` on the networks' own thread (waits for it)."""
        return self._network.submit(fn, *args).result()
