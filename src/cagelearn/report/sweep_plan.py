"""What a sweep of ``conf/sweep/`` runs: its grid, how many runs it makes and the ``train.py``
arguments that run it. One rule for the programme (``sweeps/programme.py``) and the verdict page
(:mod:`cagelearn.report.reproduction`).

* The seed list is given on the command line (``seed=0,1,2``), except for a sweep whose grid
  sweeps a list of seeds of its own (``threads``: ``seed: 0,1,2``) and for the sweeps whose
  intervals come from the evaluation rather than from seeds (:data:`SEEDS_OVER_QUERIES`). A
  single seed in a grid (``clearance_intervals``: ``seed: 0``) is a placeholder the list replaces.
* Runs go side by side (joblib) unless the grid sweeps ``num_threads``: runs of more than one
  thread side by side share the cores (two 2-thread runs on 2 cores took 2,054 s for a run
  that takes ~300 s alone).
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml

SWEEP_CONF = Path("conf") / "sweep"
"""The sweeps' configs, relative to the repository root."""
PLANNED_SEEDS: tuple[int, ...] = (0, 1, 2)
"""The seeds every sweep runs (``seed=0,1,2``); a run at another seed was added to a cell."""
SEEDS_OVER_QUERIES = ("vae",)
"""Sweeps trained at seed 0 alone: their intervals come from the evaluation, not from seeds."""

PAPER_SIZE_SCALE = "medium_paper"
"""The scale of the object-count sweeps on the paper-size datasets (conf/scale/medium_paper)."""

PAPER_SIZE_COUNTS: dict[str, str] = {"pc_general": "1000,null,100,10,1",
                                     "pc_band": "null,100,10,1"}
"""Training objects per dataset at :data:`PAPER_SIZE_SCALE`: the paper's 1 / 10 / 100 / 1,000 /
all, largest first (PC-band's 617 training objects take no 1,000). Each dataset is a multirun of
its own into the sweep's folder, whose jobs that scale names by their overrides."""

OBJECT_COUNT_SWEEPS = ("mask_objects", "clearance_objects")
"""The sweeps whose grid :data:`PAPER_SIZE_COUNTS` replaces at :data:`PAPER_SIZE_SCALE`."""


def sweep_grid(name: str, conf_dir: Path = SWEEP_CONF) -> dict[str, str]:
    """The sweeper params of ``<conf_dir>/<name>.yaml`` as ``{key: "v1,v2,..."}``;
    ``ValueError`` naming the known sweeps for an unknown one."""
    path = conf_dir / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in conf_dir.glob("*.yaml"))
        raise ValueError(f"no sweep {name!r} ({path}); the sweeps: {known}")
    conf = yaml.safe_load(path.read_text()) or {}
    params = ((conf.get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    return {str(key): str(value) for key, value in params.items()}


def takes_seed_list(name: str, grid: dict[str, str]) -> bool:
    """Whether the command line gives sweep ``name`` its seeds (module docstring)."""
    return name not in SEEDS_OVER_QUERIES and len(grid.get("seed", "").split(",")) < 2


def _paper_sized(name: str, scale: str) -> bool:
    return scale == PAPER_SIZE_SCALE and name in OBJECT_COUNT_SWEEPS


def planned_runs(name: str, seeds: int = len(PLANNED_SEEDS), conf_dir: Path = SWEEP_CONF,
                 scale: str = "medium") -> int | None:
    """The runs sweep ``name`` makes at ``scale`` with ``seeds`` seeds on the command line: the
    product of its grid's axes, the seed axis replaced by ``seeds`` where the command line gives
    the seeds (and the dataset and object axes by :data:`PAPER_SIZE_COUNTS` at
    :data:`PAPER_SIZE_SCALE`); None where its config is not there (e.g. outside a checkout)."""
    try:
        grid = sweep_grid(name, conf_dir)
    except ValueError:
        return None
    seeded = takes_seed_list(name, grid)
    replaced = {"data", "data.n_objects"} if _paper_sized(name, scale) else set()
    axes = [len(values.split(",")) for key, values in grid.items()
            if (key != "seed" or not seeded) and key not in replaced]
    cells = (sum(len(c.split(",")) for c in PAPER_SIZE_COUNTS.values()) if replaced else 1)
    return math.prod(axes) * cells * (seeds if seeded else 1)


def sweep_arguments(name: str, scale: str, seeds: str, jobs: int,
                    conf_dir: Path = SWEEP_CONF) -> list[str]:
    """The ``train.py`` arguments of sweep ``name`` at ``scale`` with the seed list ``seeds``
    (e.g. ``"0,1,2"``) and ``jobs`` runs side by side (module docstring)."""
    grid = sweep_grid(name, conf_dir)
    jobs = 1 if "num_threads" in grid else jobs
    launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"] if jobs > 1 else []
    seed = [f"seed={seeds}"] if takes_seed_list(name, grid) else []
    return ["-m", f"+sweep={name}", f"scale={scale}", *seed, *launcher]


def sweep_argument_lists(name: str, scale: str, seeds: str, jobs: int,
                         conf_dir: Path = SWEEP_CONF) -> list[list[str]]:
    """The multiruns that make sweep ``name`` at ``scale``: :func:`sweep_arguments`, once per
    dataset with its :data:`PAPER_SIZE_COUNTS` for an object-count sweep at
    :data:`PAPER_SIZE_SCALE`, else once."""
    base = sweep_arguments(name, scale, seeds, jobs, conf_dir)
    if not _paper_sized(name, scale):
        return [base]
    return [[*base, f"data={dataset}", f"data.n_objects={counts}"]
            for dataset, counts in PAPER_SIZE_COUNTS.items()]
