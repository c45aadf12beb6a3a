"""``task=timing``: latency and throughput of the pipeline, and time per configuration of the
two labellers, beside the paper's numbers (``< 6 ms`` per configuration through CageMaskNN +
CageClearanceNN on a GTX 1080; Alg. 1 takes minutes per C_cage configuration).

The measuring functions (:func:`median_seconds`, :func:`time_pipeline`,
:func:`seconds_per_config`) are shared with ``python -m benchmarks.pipeline``.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from cagelearn.caging import label_batch
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.scenes import split_objects
from cagelearn.pipeline import CagePipeline

log = logging.getLogger(__name__)

WORST_CASE_THRESHOLD = 1e-9
"""Every configuration counts as caged: the clearance network always runs."""

PAPER_PIPELINE_MS = 6.0
"""The paper's time for one configuration through both networks (GeForce GTX 1080, Sec. 8.2)."""

PAPER_ITERATIONS = 4_000_000
"""The paper's RRT iteration cap of Alg. 1."""

TABLE_FILE = "timing.md"


def median_seconds(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time (s) of ``fn()`` over ``repeats`` runs after ``warmup`` untimed runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


@dataclass(frozen=True)
class PipelineTimings:
    """Timings of a CagePipeline on ``batch`` configurations of one object (seconds).

    Attributes:
        single_s: wall time of each single-configuration ``evaluate`` call, worst case (both
            networks run), ``(singles,)``.
        batch: configurations per batch; ``chunk_size``: the pipeline's chunk size.
        batch_s: ``evaluate_batch`` of the batch, worst case, in chunks.
        one_chunk_s: the same in one chunk (the baseline the chunking beats).
        typical_s: ``evaluate_batch`` at ``threshold`` (clearance network only where caged),
            which ran the clearance network on ``typical_caged`` (fraction) of the batch.
        mask_s, clearance_s, render_s: the mask network, the clearance network and the
            renderer alone on the whole batch in one call (for a network averaging over
            symmetric copies, all ``views x batch`` images at once).
    """

    single_s: NDArray[np.float64]
    batch: int
    chunk_size: int
    threshold: float
    batch_s: float
    one_chunk_s: float
    typical_s: float
    typical_caged: float
    mask_s: float
    clearance_s: float
    render_s: float

    def single_ms(self, q: float) -> float:
        """Quantile ``q`` of the single-configuration latency, milliseconds."""
        return float(1000 * np.quantile(self.single_s, q))

    def rate(self, seconds: float) -> float:
        """Configurations per second of the batch timed at ``seconds``."""
        return self.batch / seconds


def time_pipeline(
    pipe: CagePipeline,
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    singles: int = 300,
    repeats: int = 5,
    warmup: int = 20,
) -> PipelineTimings:
    """Time ``pipe`` on one object (disks ``(N, 3)``) among ``tools`` (one ``(M, 3)`` array per
    configuration; the batch is all of them, the single calls the first ``singles``). The
    worst-case rows run both networks on every configuration; the typical row uses
    ``pipe.threshold``."""
    if singles < 1 or len(tools) < 1:
        raise ValueError(f"need singles >= 1 and at least one tool set, got {singles}, "
                         f"{len(tools)}")
    worst = pipe.with_threshold(WORST_CASE_THRESHOLD)
    for t in tools[:warmup]:  # numba compilation, torch kernels
        worst.evaluate(object_disks, t)
    single = []
    for t in [tools[k % len(tools)] for k in range(singles)]:
        t0 = time.perf_counter()
        worst.evaluate(object_disks, t)
        single.append(time.perf_counter() - t0)
    images = torch.from_numpy(worst.render(object_disks, tools)).to(worst.device)
    with torch.inference_mode():
        mask_s = median_seconds(lambda: worst.mask_model(images), repeats)
        clearance_s = median_seconds(lambda: worst.clearance_model(images), repeats)
    one_chunk = CagePipeline(pipe.mask_model, pipe.clearance_model,
                             threshold=WORST_CASE_THRESHOLD, device=pipe.device,
                             chunk_size=len(tools) * pipe.views,  # one network call
                             calibration=pipe.calibration)
    return PipelineTimings(
        single_s=np.array(single),
        batch=len(tools),
        chunk_size=pipe.chunk_size,
        threshold=pipe.threshold,
        batch_s=median_seconds(lambda: worst.evaluate_batch(object_disks, tools), repeats),
        one_chunk_s=median_seconds(lambda: one_chunk.evaluate_batch(object_disks, tools), repeats),
        typical_s=median_seconds(lambda: pipe.evaluate_batch(object_disks, tools), repeats),
        typical_caged=float(np.mean(pipe.evaluate_batch(object_disks, tools)[0] >= pipe.threshold)),
        mask_s=mask_s,
        clearance_s=clearance_s,
        render_s=median_seconds(lambda: worst.render(object_disks, tools), repeats),
    )


def seconds_per_config(
    object_disks: ArrayLike, tools: Sequence[ArrayLike], method: str, **options: Any
) -> float:
    """Wall time (s) per configuration of ``label_batch(object_disks, tools, method)``."""
    t0 = time.perf_counter()
    label_batch(object_disks, tools, method=method, **options)
    return (time.perf_counter() - t0) / len(tools)


class TimingTask:
    """One table: pipeline latency (p50/p95) and batched throughput on a novel (test) object of
    ``context.data_root``, and the grid and rrt labellers' time per configuration on test
    configurations (a mix as sampled, and C_cage ones, where Alg. 1 is slow).

    Args:
        batch: configurations per batch for the throughput rows.
        singles: single-configuration calls timed for the latency.
        repeats: timed repeats of each batch measurement (median reported).
        grid_configs: configurations of the mix timed with the grid labeller.
        cage_configs: C_cage configurations timed with the grid labeller.
        rrt_configs: configurations (of the mix, and of the C_cage set) timed with rrt.
        rrt_iterations: the RRT iteration cap timed (the paper's 4,000,000 extrapolated
            linearly from it on C_cage configurations, where each failing query runs to the cap).
        threshold: the pipeline's threshold for the typical-case row (None: the calibrated one).
    """

    def __init__(
        self,
        batch: int = 1000,
        singles: int = 300,
        repeats: int = 5,
        grid_configs: int = 200,
        cage_configs: int = 20,
        rrt_configs: int = 3,
        rrt_iterations: int = 10_000,
        threshold: float | None = None,
    ) -> None:
        for name, value in [("batch", batch), ("singles", singles), ("repeats", repeats),
                            ("grid_configs", grid_configs), ("cage_configs", cage_configs),
                            ("rrt_configs", rrt_configs), ("rrt_iterations", rrt_iterations)]:
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        self.batch, self.singles, self.repeats = batch, singles, repeats
        self.grid_configs, self.cage_configs = grid_configs, cage_configs
        self.rrt_configs, self.rrt_iterations = rrt_configs, rrt_iterations
        self.threshold = threshold

    def run(self, context: EvalContext) -> dict[str, Any]:
        pipe = context.pipeline(self.threshold)
        objects = split_objects(context.data_root)
        first = objects[0]
        n_rows = len(first.configs)
        tools = first.tool_disks(np.arange(self.batch) % n_rows)
        log.info("timing the pipeline on %d configurations of object %s", self.batch,
                 first.record.id)
        timings = time_pipeline(pipe, first.record.disks, tools, self.singles, self.repeats)

        rng = np.random.default_rng(context.seed)
        mix = first.tool_disks(rng.choice(n_rows, min(self.grid_configs, n_rows), replace=False))
        cage_obj = max(objects, key=lambda o: int(o.labels.in_cage.sum()))
        cage_rows = np.flatnonzero(cage_obj.labels.in_cage)
        if cage_rows.size == 0:
            raise ValueError(f"no C_cage configuration among the test objects of "
                             f"{context.data_root}")
        cages = cage_obj.tool_disks(cage_rows[: self.cage_configs])
        obj, cage_disks = first.record.disks, cage_obj.record.disks
        label_batch(obj, mix[:2])  # compile the grid labeller
        log.info("timing the labellers")
        grid_mix = seconds_per_config(obj, mix, "grid")
        grid_cage = seconds_per_config(cage_disks, cages, "grid")
        k = self.rrt_configs
        rrt_mix = seconds_per_config(obj, mix[:k], "rrt", max_iterations=self.rrt_iterations)
        rrt_cage = seconds_per_config(cage_disks, cages[:k], "rrt",
                                      max_iterations=self.rrt_iterations)
        rrt_paper = rrt_cage * PAPER_ITERATIONS / self.rrt_iterations

        results = {
            "device": context.device,
            "torch_threads": torch.get_num_threads(),
            "load_average_1min": os.getloadavg()[0],
            "object": first.record.id,
            "pipeline_single_p50_ms": timings.single_ms(0.5),
            "pipeline_single_p95_ms": timings.single_ms(0.95),
            "pipeline_batch": self.batch,
            "pipeline_batch_configs_per_s": timings.rate(timings.batch_s),
            "pipeline_batch_typical_configs_per_s": timings.rate(timings.typical_s),
            "pipeline_typical_caged_fraction": timings.typical_caged,
            "mask_net_configs_per_s": timings.rate(timings.mask_s),
            "clearance_net_configs_per_s": timings.rate(timings.clearance_s),
            "render_configs_per_s": timings.rate(timings.render_s),
            "grid_mix_ms_per_config": 1000 * grid_mix,
            "grid_cage_ms_per_config": 1000 * grid_cage,
            "rrt_iterations": self.rrt_iterations,
            "rrt_mix_s_per_config": rrt_mix,
            "rrt_cage_s_per_config": rrt_cage,
            "rrt_cage_paper_cap_min_per_config": rrt_paper / 60,
            "paper_pipeline_ms": PAPER_PIPELINE_MS,
        }
        table = timing_table(results, timings)
        (context.out_dir / TABLE_FILE).write_text(table)
        log.info("\n%s", table)
        return results


def timing_table(results: dict[str, Any], timings: PipelineTimings) -> str:
    """The Markdown table of :class:`TimingTask`'s results."""
    r = results
    n = r["pipeline_batch"]
    it = f"{r['rrt_iterations']:,}"
    rows = [
        ("one configuration through CageMaskNN + CageClearanceNN, p50",
         f"{r['pipeline_single_p50_ms']:.2f} ms", f"< {PAPER_PIPELINE_MS:g} ms (GTX 1080)"),
        ("one configuration, p95", f"{r['pipeline_single_p95_ms']:.2f} ms", ""),
        (f"batch of {n}, both networks on every configuration (chunks of {timings.chunk_size})",
         f"{r['pipeline_batch_configs_per_s']:,.0f} configs/s", ""),
        (f"batch of {n}, threshold {timings.threshold:g} (clearance network on "
         f"{r['pipeline_typical_caged_fraction']:.0%})",
         f"{r['pipeline_batch_typical_configs_per_s']:,.0f} configs/s", ""),
        (f"batch of {n}: CageMaskNN alone", f"{r['mask_net_configs_per_s']:,.0f} configs/s", ""),
        (f"batch of {n}: CageClearanceNN alone",
         f"{r['clearance_net_configs_per_s']:,.0f} configs/s", ""),
        (f"batch of {n}: rendering alone", f"{r['render_configs_per_s']:,.0f} configs/s", ""),
        ("grid labeller, test configurations as sampled",
         f"{r['grid_mix_ms_per_config']:.2f} ms per config", ""),
        ("grid labeller, C_cage configurations",
         f"{r['grid_cage_ms_per_config']:.1f} ms per config", ""),
        (f"rrt labeller (Alg. 1, cap {it}), as sampled", f"{r['rrt_mix_s_per_config']:.3f} s per "
         "config", ""),
        (f"rrt labeller (Alg. 1, cap {it}), C_cage configurations",
         f"{r['rrt_cage_s_per_config']:.2f} s per config", ""),
        (f"rrt labeller, C_cage, cap {PAPER_ITERATIONS:,} (extrapolated linearly)",
         f"~{r['rrt_cage_paper_cap_min_per_config']:.1f} min per config", "minutes"),
    ]
    lines = [
        f"Device {r['device']}, {r['torch_threads']} torch threads, load average "
        f"{r['load_average_1min']:.1f} at the end; pipeline on test object `{r['object']}`; "
        "medians of repeated runs.",
        "",
        "| measure | here | paper |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in rows],
    ]
    return "\n".join(lines) + "\n"
