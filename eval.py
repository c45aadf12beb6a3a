"""Evaluation tasks: ``python eval.py task=NAME [key=value ...]`` (see docs/evaluation.md).

Composes ``conf/eval/eval.yaml`` with ``conf/eval/task/NAME.yaml``, builds the task from its
``_target_`` (plain arguments), runs it with an :class:`~cagelearn.evaluation.context.EvalContext`
and writes the results it returns to ``results.json`` in the run directory, beside the figures
the task wrote and the resolved config (``.hydra/config.yaml``).
"""

from __future__ import annotations

import gc
import json
import logging
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

os.environ.setdefault("PROJECT_ROOT", str(Path(__file__).resolve().parent))

import hydra
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig

from cagelearn.evaluation.context import EvalContext, EvalTask
from cagelearn.runtime import resolve_num_threads

log = logging.getLogger(__name__)

RESULTS_FILE = "results.json"


@contextmanager
def loading_modules() -> Iterator[None]:
    """Load modules without garbage collections, then freeze everything loaded: the modules
    live until exit, and every later collection skips them (the interpreter's last one over
    them took ~0.6 s of the query command here, the collections while they load ~0.3 s)."""
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()


def torch_threads(task: EvalTask, setting: int | str | None) -> int | None:
    """Apply ``num_threads`` to torch for a task that uses it (a task without networks says so
    with ``uses_torch = False``; it then never imports torch); return torch's thread count
    (None: torch is not used)."""
    if not getattr(task, "uses_torch", True):
        return None
    import torch

    num_threads = resolve_num_threads(setting)
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    return torch.get_num_threads()


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Run the task of ``cfg`` (the composed ``conf/eval/eval.yaml``); return its results, also
    written to ``<paths.output_dir>/results.json``, with ``run/wall_s`` (the task's wall time,
    s) and ``run/num_threads`` (torch threads of this process; None where the task uses no
    torch)."""
    started = time.perf_counter()
    with loading_modules():
        task: EvalTask = instantiate(cfg.task, _convert_="all")
        num_threads = torch_threads(task, cfg.num_threads)
    context = EvalContext(
        out_dir=Path(cfg.paths.output_dir),
        seed=int(cfg.seed),
        data_root=Path(cfg.data_root),
        mask_model=str(cfg.models.mask),
        clearance_model=str(cfg.models.clearance),
        device=str(cfg.device),
        symmetry_views=cfg.models.get("symmetry_views"),
    )
    context.out_dir.mkdir(parents=True, exist_ok=True)
    results = task.run(context)
    results.update({"run/wall_s": time.perf_counter() - started, "run/num_threads": num_threads})
    path = context.out_dir / RESULTS_FILE
    path.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    log.info("results: %s", path)
    return results


@hydra.main(version_base="1.3", config_path="conf/eval", config_name="eval")
def main(cfg: DictConfig) -> None:
    """Hydra entry point; a missing input (file, checkpoint) or a bad value exits with status 1
    and one clear message."""
    try:
        evaluate(cfg)
    except InstantiationException as error:  # a task's constructor refused a setting
        cause = error.__cause__
        if not isinstance(cause, FileNotFoundError | ValueError):
            raise
        log.error("%s", cause)
        sys.exit(1)
    except (FileNotFoundError, ValueError) as error:
        log.error("%s", error)
        sys.exit(1)


if __name__ == "__main__":
    main()
