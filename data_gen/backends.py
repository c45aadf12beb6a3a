"""Where jobs run: a local process pool or a Ray cluster. Both yield finished job sizes."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from data_gen.jobs import ObjectJob, run_job
from data_gen.params import GenerationParams


def run_jobs(jobs: Sequence[ObjectJob], params: GenerationParams) -> Iterator[int]:
    """Run ``jobs`` on ``params.backend``; yields each finished job's configuration count."""
    if not jobs:
        return iter(())
    if params.backend == "ray":
        return _run_ray(jobs, params)
    if params.workers == 1:
        return (run_job(j) for j in jobs)
    return _run_pool(jobs, params.workers)


def _die_with_parent() -> None:
    """Pool-worker initializer: end this worker when the parent dies (even by SIGKILL)."""
    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)
        return
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _run_pool(jobs: Sequence[ObjectJob], workers: int) -> Iterator[int]:
    ctx = get_context("spawn")  # no inherited OMPL / numba / thread state
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                             initializer=_die_with_parent) as pool:
        pending = {pool.submit(run_job, j) for j in jobs}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()


def _run_ray(jobs: Sequence[ObjectJob], params: GenerationParams) -> Iterator[int]:
    try:
        import ray
    except ImportError as err:  # pragma: no cover - depends on the install
        raise RuntimeError("backend=ray needs Ray: pip install -e '.[cluster]'") from err
    if not ray.is_initialized():
        if params.ray_address:
            ray.init(address=params.ray_address, log_to_driver=False)
        else:
            ray.init(num_cpus=params.workers, include_dashboard=False, log_to_driver=False)
    remote_job = ray.remote(num_cpus=1)(run_job)
    pending = [remote_job.remote(j) for j in jobs]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])
