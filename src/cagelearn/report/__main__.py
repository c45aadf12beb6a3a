"""``python -m cagelearn.report SWEEP_DIR [--out DIR]``: tables and figure of a finished sweep.

Writes ``<sweep>.md`` (Markdown table beside the paper's numbers), ``<sweep>.csv`` and
``<sweep>.png`` into ``--out`` (default: ``SWEEP_DIR/report``). Jobs still running or failed
(no ``metrics.json``) are listed and left out.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from cagelearn.plotting.io import save_figure
from cagelearn.report.runs import Run, read_sweep
from cagelearn.report.seeds import seed_table
from cagelearn.report.sweeps import SWEEPS, Cell, Report


def _format(value: Cell) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


SEED_METRICS = ("test/mse", "test/auroc", "test/ap")
"""The metrics summarized over seeds (those a sweep's runs have)."""


def markdown(report: Report, sweep_dir: Path, missing: list[Path], runs: list[Run]) -> str:
    """The report as a Markdown page."""
    lines = [f"# {report.title}", "", f"Sweep: `{sweep_dir.name}` "
             f"({len(report.rows)} finished runs). Test sets: unseen objects; mask task test "
             "sets 50 % C_cage. Empty cells: no value.", ""]
    lines += ["| " + " | ".join(report.columns) + " |",
              "|" + "---|" * len(report.columns)]
    lines += ["| " + " | ".join(_format(v) for v in row) + " |" for row in report.rows]
    if report.notes:
        lines += ["", f"Paper: {report.notes}"]
    over_seeds = seed_table(runs, SEED_METRICS)
    if over_seeds:
        lines += ["", "## Over seeds", "", "Mean ± half-width of the 95 % Student-t interval "
                  "(n seeds) per configuration; a difference is resolved only where the "
                  "intervals do not overlap.", "", *over_seeds]
    if missing:
        lines += ["", "Not finished (left out): " + ", ".join(p.name for p in missing)]
    return "\n".join(lines) + "\n"


def write_report(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Path]:
    """Write the Markdown, CSV and PNG of the sweep at ``sweep_dir``; return their paths."""
    root = Path(sweep_dir)
    runs, missing = read_sweep(root)
    name = runs[0].sweep_name
    if name not in SWEEPS:
        raise ValueError(f"{root}: no report for sweep {name!r}; known: {sorted(SWEEPS)}")
    report = SWEEPS[name](runs)
    out = Path(out_dir) if out_dir is not None else root / "report"
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / f"{name}.md", "csv": out / f"{name}.csv", "png": out / f"{name}.png"}
    paths["md"].write_text(markdown(report, root, missing, runs))
    with paths["csv"].open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(report.columns)
        writer.writerows([["" if v is None else v for v in row] for row in report.rows])
    save_figure(report.figure, paths["png"])
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", help="a multirun directory of train.py")
    parser.add_argument("--out", help="output directory (default: SWEEP_DIR/report)")
    args = parser.parse_args(argv)
    try:
        paths = write_report(args.sweep_dir, args.out)
    except (FileNotFoundError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    for path in paths.values():
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
