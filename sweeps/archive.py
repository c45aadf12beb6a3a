"""``python -m sweeps.archive SWEEP_DIR [--archive DIR]``: keep a sweep's finished runs in git.

A sweep directory (``outputs/multirun/<task_name>/<scale>``) is git-ignored and lives only as
long as the machine; a programme of sweeps that outlasts one session or one cluster allocation
needs its finished runs kept where the repository keeps them. This command syncs the two ways:

* every finished job of ``SWEEP_DIR`` (one with ``metrics.json``) is copied, reduced to the small
  files that the report and a resume need, to ``<archive>/<task_name>/<scale>/<job>/``;
* every archived job that ``SWEEP_DIR`` lacks is restored into it, so that rerunning the sweep
  command skips it (``resume: true`` finds its ``metrics.json`` and a matching
  ``run_config.yaml``) and the report sees it.

A job present on both sides with different numbers (other than timings) is a reproducibility
failure and is refused, naming the job and the metrics that differ. The archive is itself a
report input: ``python -m cagelearn.report <archive>/<task_name>/<scale>``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from cagelearn.data.schema import atomic_write_bytes

ARCHIVE_ROOT = Path(__file__).resolve().parent.parent / "docs" / "results" / "runs"
"""Where the repository keeps archived runs (``docs/results/runs``)."""

KEPT_FILES = (".hydra/config.yaml", ".hydra/overrides.yaml", "run_config.yaml", "metrics.json",
              "test_curves.json", "calibration.json")
"""The files of a finished job that are archived as they are (those that exist)."""

HYDRA_FILE = ".hydra/hydra.yaml"
"""Archived reduced to the keys the report reads (no machine-specific paths)."""

UNCOMPARED_PREFIXES = ("perf/",)
"""Metrics that measure time, not the model: not compared between two copies of a job."""


class ArchiveConflict(ValueError):
    """A job of the sweep directory and its archived copy hold different results."""


@dataclass
class SyncResult:
    """Job names archived, restored, and found identical on both sides."""

    archived: list[str] = field(default_factory=list)
    restored: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)


def archive_dir_of(sweep_dir: Path, archive_root: Path = ARCHIVE_ROOT) -> Path:
    """``<archive_root>/<task_name>/<scale>`` for a sweep directory named
    ``.../<task_name>/<scale>`` (the sweeps' named directories)."""
    sweep_dir = Path(sweep_dir).resolve()
    return Path(archive_root) / sweep_dir.parent.name / sweep_dir.name


def _finished(job_dir: Path) -> bool:
    return (job_dir / "metrics.json").is_file() and (job_dir / ".hydra" / "config.yaml").is_file()


def _jobs(root: Path) -> dict[str, Path]:
    """The finished jobs under ``root`` by name (``0``, ``1``, ...)."""
    if not root.is_dir():
        return {}
    return {p.name: p for p in root.iterdir() if p.is_dir() and _finished(p)}


def _comparable(metrics: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in metrics.items()
            if k != "best_model_path" and not k.startswith(UNCOMPARED_PREFIXES)}


def _reduced_metrics(job_dir: Path) -> dict[str, Any]:
    """``metrics.json`` with ``best_model_path`` relative to the job directory."""
    metrics = json.loads((job_dir / "metrics.json").read_text())
    best = metrics.get("best_model_path")
    if best:
        path = Path(best)
        metrics["best_model_path"] = (str(path.relative_to(job_dir.resolve()))
                                      if path.is_relative_to(job_dir.resolve()) else path.name)
    return metrics


def _reduced_hydra(job_dir: Path) -> dict[str, Any]:
    """The job's ``.hydra/hydra.yaml`` reduced to its config choices, overrides and job number."""
    hydra = yaml.safe_load((job_dir / HYDRA_FILE).read_text())["hydra"]
    return {"hydra": {"runtime": {"choices": hydra["runtime"]["choices"]},
                      "overrides": hydra.get("overrides", {}),
                      "job": {"num": hydra.get("job", {}).get("num")}}}


def _write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, data)


def _copy_job(src: Path, dest: Path, *, reduce: bool) -> None:
    """Copy the kept files of job ``src`` to ``dest`` (``reduce``: strip machine paths, for the
    archive); ``metrics.json`` is written last, so that a half-copied job is not finished."""
    for name in KEPT_FILES:
        if name != "metrics.json" and (src / name).is_file():
            _write(dest / name, (src / name).read_bytes())
    hydra = _reduced_hydra(src) if reduce else yaml.safe_load((src / HYDRA_FILE).read_text())
    _write(dest / HYDRA_FILE, yaml.safe_dump(hydra, sort_keys=False).encode())
    metrics = _reduced_metrics(src) if reduce else json.loads((src / "metrics.json").read_text())
    _write(dest / "metrics.json", (json.dumps(metrics, indent=2, sort_keys=True) + "\n").encode())


def _same_yaml(a: Path, b: Path) -> bool:
    """Whether two YAML files hold the same data (True where either is missing)."""
    return not (a.is_file() and b.is_file()) or (yaml.safe_load(a.read_text())
                                                 == yaml.safe_load(b.read_text()))


def _check_same(name: str, a: Path, b: Path) -> None:
    """Refuse two copies of job ``name`` whose configs or numbers differ."""
    for file in ("run_config.yaml", ".hydra/config.yaml"):
        if not _same_yaml(a / file, b / file):
            raise ArchiveConflict(f"job {name}: {a / file} and {b / file} differ: one of "
                                  "the two holds a run of another config")
    mine = _comparable(json.loads((a / "metrics.json").read_text()))
    theirs = _comparable(json.loads((b / "metrics.json").read_text()))
    # only the numbers both copies have: newer code may add keys (e.g. more ECE figures)
    differ = sorted(k for k in mine.keys() & theirs.keys() if mine[k] != theirs[k])
    if differ:
        raise ArchiveConflict(f"job {name}: {a} and {b} differ in {', '.join(differ)}: the same "
                              "config gave other numbers (check run/num_threads, the versions "
                              "and run/dataset_sha256)")


def _check_same_config(name: str, job: Path, archived: Path) -> None:
    """Refuse restoring over an unfinished run of another config."""
    if not _same_yaml(job / "run_config.yaml", archived / "run_config.yaml"):
        raise ArchiveConflict(f"job {name}: {job} holds an unfinished run of another config "
                              f"than the archived {archived}: name another hydra.sweep.dir")


def job_order(name: str) -> tuple[int, int, str]:
    """Sort key of job folder names: numbered jobs (``0``, ``1``, ... ``10``) in number order,
    then jobs named by their overrides (scale ``medium_paper``) in name order."""
    return (0, int(name), "") if name.isdigit() else (1, 0, name)


def sync(sweep_dir: str | Path, archive_dir: str | Path | None = None) -> SyncResult:
    """Archive the finished jobs of ``sweep_dir`` into ``archive_dir`` (default
    :func:`archive_dir_of`) and restore the archived ones it lacks (module docstring).

    Raises:
        ArchiveConflict: a job on both sides differs in config or in a compared metric.
        FileNotFoundError: neither side holds a finished job.
    """
    sweep = Path(sweep_dir)
    archive = Path(archive_dir) if archive_dir is not None else archive_dir_of(sweep)
    here, kept = _jobs(sweep), _jobs(archive)
    if not here and not kept:
        raise FileNotFoundError(f"no finished job in {sweep} nor in {archive}")
    result = SyncResult()
    for name in sorted(here.keys() & kept.keys(), key=job_order):
        _check_same(name, here[name], kept[name])
        result.unchanged.append(name)
    for name in sorted(here.keys() - kept.keys(), key=job_order):
        _copy_job(here[name], archive / name, reduce=True)
        result.archived.append(name)
    for name in sorted(kept.keys() - here.keys(), key=job_order):
        job = sweep / name
        _check_same_config(name, job, kept[name])
        _copy_job(kept[name], job, reduce=False)
        result.restored.append(name)
    for root in (archive, sweep):
        if not (root / "multirun.yaml").is_file():
            _write(root / "multirun.yaml", b"# the jobs of a train.py multirun (sweeps.archive)\n")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", nargs="+", help="named sweep directories "
                        "(outputs/multirun/<task_name>/<scale>)")
    parser.add_argument("--archive", help="the archive directory of the sweep (default: "
                        "docs/results/runs/<task_name>/<scale>; one sweep only)")
    args = parser.parse_args(argv)
    if args.archive and len(args.sweep_dirs) > 1:
        parser.error("--archive names the archive of one sweep")
    status = 0
    for sweep_dir in args.sweep_dirs:
        try:
            result = sync(sweep_dir, args.archive)
        except (ArchiveConflict, FileNotFoundError) as error:
            print(f"error: {error}", file=sys.stderr)
            status = 1
            continue
        print(f"{sweep_dir}: archived {len(result.archived)}, restored {len(result.restored)}, "
              f"unchanged {len(result.unchanged)}")
    return status


if __name__ == "__main__":
    sys.exit(main())
