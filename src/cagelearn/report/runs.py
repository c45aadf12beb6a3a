"""The jobs of a ``train.py`` multirun directory, read back from what each job wrote."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

ALL_OBJECTS = "all"
"""How a run on every training object (``data.n_objects=null``) is shown."""


@dataclass(frozen=True)
class Run:
    """One finished job of a sweep.

    Attributes:
        job_dir: the job's directory.
        sweep_name: its ``task_name`` (``sweep_<name>``), without the ``sweep_`` prefix.
        choices: the config-group options it ran with (``data``, ``model``, ``task`` ...).
        config: its composed config as written (``.hydra/config.yaml``; interpolations kept).
        metrics: its ``metrics.json``.
        curves: its ``test_curves.json`` (mask task: thresholds, f1, accuracy) or None.
    """

    job_dir: Path
    sweep_name: str
    choices: dict[str, str]
    config: dict[str, Any]
    metrics: dict[str, Any]
    curves: dict[str, list[float]] | None

    @property
    def seed(self) -> int:
        return int(self.config["seed"])

    @property
    def dataset(self) -> str:
        return self.choices["data"]

    @property
    def arch(self) -> str:
        return str(self.config["model"]["arch"])

    @property
    def cage_ratio(self) -> float:
        return float(self.config["data"]["cage_ratio"])

    @property
    def n_objects(self) -> int | str:
        """Training objects: an int, or ``"all"``."""
        n = self.config["data"]["n_objects"]
        return ALL_OBJECTS if n is None else int(n)


def _read_yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text())


def read_run(job_dir: Path) -> Run:
    """The run of ``job_dir`` (``FileNotFoundError`` naming the missing file)."""
    hydra_dir = job_dir / ".hydra"
    for path in (hydra_dir / "config.yaml", hydra_dir / "hydra.yaml", job_dir / "metrics.json"):
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: is {job_dir} a finished train.py job?")
    config = _read_yaml(hydra_dir / "config.yaml")
    choices = _read_yaml(hydra_dir / "hydra.yaml")["hydra"]["runtime"]["choices"]
    curves_path = job_dir / "test_curves.json"
    name = str(config.get("task_name", ""))
    return Run(
        job_dir=job_dir,
        sweep_name=name.removeprefix("sweep_"),
        choices={k: str(v) for k, v in choices.items() if not k.startswith("hydra")},
        config=config,
        metrics=json.loads((job_dir / "metrics.json").read_text()),
        curves=json.loads(curves_path.read_text()) if curves_path.is_file() else None,
    )


def read_sweep(sweep_dir: str | Path) -> tuple[list[Run], list[Path]]:
    """The finished runs of a multirun directory (job order) and the job directories that have
    not finished (no ``metrics.json`` yet).

    Raises:
        FileNotFoundError: ``sweep_dir`` is not a multirun directory (no ``multirun.yaml``).
        ValueError: it holds no finished job, or jobs of different sweeps.
    """
    root = Path(sweep_dir)
    if not (root / "multirun.yaml").is_file():
        raise FileNotFoundError(f"{root} is not a Hydra multirun directory (no multirun.yaml)")
    jobs = sorted((p for p in root.iterdir() if (p / ".hydra").is_dir()),
                  key=lambda p: (len(p.name), p.name))
    finished = [p for p in jobs if (p / "metrics.json").is_file()]
    runs = [read_run(p) for p in finished]
    if not runs:
        raise ValueError(f"{root} holds no finished job (no */metrics.json)")
    names = {r.sweep_name for r in runs}
    if len(names) != 1:
        raise ValueError(f"{root} mixes jobs of several sweeps: {sorted(names)}")
    return runs, [p for p in jobs if p not in finished]
