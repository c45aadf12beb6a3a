"""Tables 2 and 3 as Markdown and CSV."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

TABLE2_COLUMNS: tuple[tuple[str, str], ...] = (
    ("cf_top1", "collision-free top 1 (%)"),
    ("cf_top5", "collision-free top 5 (%)"),
    ("cage_top1", "in C_cage top 1 (%)"),
    ("qcl_top1", "Q_cl top 1"),
    ("cage_top25", "in C_cage top 25 (%)"),
    ("qcl_top25", "Q_cl top 25"),
    ("qcl_cage_top1", "Q_cl in C_cage top 1"),
    ("qcl_cage_top1_median", "median Q_cl in C_cage top 1"),
    ("qcl_cage_top25", "Q_cl in C_cage top 25"),
)
"""Table 2's columns: key of :func:`cagelearn.acquisition.scoring.summarize`, header."""

TABLE3_COLUMNS: tuple[tuple[str, str], ...] = (
    ("cf_top1", "C_free (%)"), ("cage_top1", "C_cage (%)"), ("qcl_top1", "Q_cl"),
)
"""Table 3's columns per metric (the top-1 numbers of Table 2)."""


def _cell(value: float, key: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.1f}" if "qcl" not in key else f"{value:.2f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table of string cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_table2(rows: Mapping[str, Mapping[str, float]], stem: Path) -> list[Path]:
    """Table 2 (one row per method) to ``stem.md`` and ``stem.csv``; returns the paths."""
    header = ["method", *(title for _, title in TABLE2_COLUMNS), "queries"]
    cells = [[name, *(_cell(row.get(key), key) for key, _ in TABLE2_COLUMNS),
              str(row["n_queries"])]
             for name, row in rows.items()]
    keys = ["method", *(key for key, _ in TABLE2_COLUMNS), "n_queries"]
    values = [[name, *(row.get(k, float("nan")) for k in keys[1:])] for name, row in rows.items()]
    return _write(stem, markdown_table(header, cells), keys, values)


def write_table3(rows: Mapping[str, Mapping[str, Mapping[str, float]]], stem: Path
                 ) -> list[Path]:
    """Table 3 (one row per disturbance, the columns of :data:`TABLE3_COLUMNS` per metric) to
    ``stem.md`` and ``stem.csv``; ``rows[disturbance][metric]`` is a summarize() row."""
    metrics = list(next(iter(rows.values())))
    header = ["disturbance", *(f"{m} {title}" for m in metrics for _, title in TABLE3_COLUMNS)]
    cells = [[dist, *(_cell(by_metric[m][key], key) for m in metrics
                      for key, _ in TABLE3_COLUMNS)] for dist, by_metric in rows.items()]
    keys = ["disturbance", *(f"{m}_{key}" for m in metrics for key, _ in TABLE3_COLUMNS)]
    values = [[dist, *(by_metric[m][key] for m in metrics for key, _ in TABLE3_COLUMNS)]
              for dist, by_metric in rows.items()]
    return _write(stem, markdown_table(header, cells), keys, values)


def _write(stem: Path, markdown: str, keys: list[str], values: list[list]) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    md, csv_path = stem.with_suffix(".md"), stem.with_suffix(".csv")
    md.write_text(markdown)
    with csv_path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(keys)
        writer.writerows(values)
    return [md, csv_path]
