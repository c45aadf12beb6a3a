"""``python -m cagelearn.report SWEEP_DIR [--out DIR]``: tables and figure of a finished sweep.

Writes into ``--out`` (default: ``SWEEP_DIR/report``) ``<sweep>.md`` (one row per configuration,
mean ± 95 % t interval over its seeds beside the paper's numbers, and the findings with their
verdicts), ``<sweep>.csv`` (one row per run), ``<sweep>.png`` (means with error bars) and
``<sweep>_findings.json`` (the findings, :func:`cagelearn.report.findings.read_findings`). Jobs
still running or failed (no ``metrics.json``) are listed and left out.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from cagelearn.plotting.io import save_figure
from cagelearn.report.findings import markdown_lines, write_findings
from cagelearn.report.runs import read_sweep
from cagelearn.report.sweeps import SWEEPS, Report


def markdown(report: Report, sweep_dir: Path, missing: list[Path]) -> str:
    """The report as a Markdown page."""
    lines = [f"# {report.title}", "", f"Sweep: `{sweep_dir.name}` ({len(report.rows)} finished "
             f"runs, {len(report.table_rows)} configurations). Test sets: unseen objects; mask "
             "task test sets 50 % C_cage. Empty cells: no value.", "",
             "## Over seeds", "", "One row per configuration: mean ± half-width of the 95 % "
             "Student-t interval over its n seeds (the value itself where n = 1); the CSV holds "
             "every run.", ""]
    lines += ["| " + " | ".join(report.table_columns) + " |",
              "|" + "---|" * len(report.table_columns)]
    lines += ["| " + " | ".join(row) + " |" for row in report.table_rows]
    if report.notes:
        lines += ["", report.notes]
    findings = markdown_lines(report.findings)
    if findings:
        lines += ["", *findings]
    if missing:
        lines += ["", "Not finished (left out): " + ", ".join(p.name for p in missing)]
    return "\n".join(lines) + "\n"


def write_report(sweep_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Path]:
    """Write the Markdown, CSV, PNG and findings JSON of the sweep at ``sweep_dir``; return
    their paths."""
    root = Path(sweep_dir)
    runs, missing = read_sweep(root)
    name = runs[0].sweep_name
    if name not in SWEEPS:
        raise ValueError(f"{root}: no report for sweep {name!r}; known: {sorted(SWEEPS)}")
    report = SWEEPS[name](runs)
    out = Path(out_dir) if out_dir is not None else root / "report"
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / f"{name}.md", "csv": out / f"{name}.csv", "png": out / f"{name}.png",
             "findings": out / f"{name}_findings.json"}
    paths["md"].write_text(markdown(report, root, missing))
    with paths["csv"].open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(report.columns)
        writer.writerows([["" if v is None else v for v in row] for row in report.rows])
    save_figure(report.figure, paths["png"])
    write_findings(report.findings, name, paths["findings"])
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
