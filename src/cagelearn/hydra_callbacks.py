"""Hydra callbacks of the entry points (registered in ``conf/hydra/default.yaml``)."""

from __future__ import annotations

import sys
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from cagelearn.report.seeds import check_seed_list


def seed_values(config: DictConfig) -> list[str]:
    """The seed values a multirun sweeps over: from a ``seed=a,b,...`` command-line override
    or the sweeper's ``params.seed`` (empty if neither sweeps the seed)."""
    for override in config.hydra.overrides.task:
        key, _, value = str(override).partition("=")
        if key.lstrip("+~") == "seed" and "," in value:
            return value.split(",")
    swept = config.hydra.sweeper.get("params", None) or {}
    value = swept.get("seed")
    return str(value).split(",") if value is not None else []


class SeedListCheck(Callback):
    """Refuses, before any job starts, a multirun whose seed list repeats a seed: prints the
    reason and exits with status 2 (Hydra turns a callback's exceptions into warnings)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        values = seed_values(config)
        try:
            check_seed_list([int(v) for v in values])
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            sys.exit(2)
