"""Tables 2 and 3 as Markdown and CSV; Table 2 with bootstrap intervals and paired
differences (:mod:`cagelearn.acquisition.bootstrap`)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from cagelearn.acquisition.bootstrap import Interval, Paired, PerQuery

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


def column_digits(key: str) -> int:
    """Decimals of a column: 2 for Q_cl (units), 1 for percentages."""
    return 2 if "qcl" in key else 1


def _cell(value: float, key: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.{column_digits(key)}f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table of string cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_table2(rows: Mapping[str, Mapping[str, float]], stem: Path,
                 intervals: Mapping[str, Mapping[str, Interval]] | None = None, note: str = ""
                 ) -> list[Path]:
    """Table 2 (one row per method) to ``stem.md`` and ``stem.csv``; returns the paths. With
    ``intervals[row][column]``, those cells read ``value [low, high]`` and the CSV gains
    ``{column}_low``, ``{column}_high`` after each such column; ``note`` follows the Markdown
    table."""
    intervals = intervals or {}
    ranged = [key for key, _ in TABLE2_COLUMNS
              if any(key in by_key for by_key in intervals.values())]

    def cell(name: str, key: str) -> str:
        iv = intervals.get(name, {}).get(key)
        if iv is None:
            return _cell(rows[name].get(key), key)
        return iv.text(column_digits(key)) + _partial(iv)

    header = ["method", *(title for _, title in TABLE2_COLUMNS), "queries"]
    cells = [[name, *(cell(name, key) for key, _ in TABLE2_COLUMNS), str(row["n_queries"])]
             for name, row in rows.items()]
    keys, values = ["method"], [[name] for name in rows]
    for key, _ in TABLE2_COLUMNS:
        keys.append(key)
        for name, line in zip(rows, values, strict=True):
            line.append(rows[name].get(key, float("nan")))
        if key in ranged:
            keys += [f"{key}_low", f"{key}_high"]
            for name, line in zip(rows, values, strict=True):
                iv = intervals.get(name, {}).get(key)
                line += [float("nan"), float("nan")] if iv is None else [iv.low, iv.high]
    keys.append("n_queries")
    for name, line in zip(rows, values, strict=True):
        line.append(rows[name]["n_queries"])
    if any(_partial(iv) for by_key in intervals.values() for iv in by_key.values()):
        note = f"{note} {PARTIAL_NOTE}".strip()
    return _write(stem, markdown_table(header, cells) + _note(note), keys, values)


def write_paired(pairs: Sequence[Paired], stem: Path, note: str = "") -> list[Path]:
    """Paired differences ``a − b`` (one line per pair of rows, one column per compared Table 2
    column, cells ``+d [low, high], resolved|unresolved``) to ``stem.md`` (``note`` after the
    table) and ``stem.csv`` (one line per pair and column)."""
    titles = dict(TABLE2_COLUMNS)
    columns = list(dict.fromkeys(p.column for p in pairs))
    by_pair: dict[tuple[str, str], dict[str, Paired]] = {}
    for p in pairs:
        by_pair.setdefault((p.a, p.b), {})[p.column] = p
    header = ["a − b", *(f"Δ {titles.get(c, c)}" for c in columns)]
    cells = [[f"{a} − {b}", *(by[c].text(column_digits(c), _partial(by[c].difference))
                              if c in by else "—" for c in columns)]
             for (a, b), by in by_pair.items()]
    keys = ["a", "b", "column", "difference", "low", "high", "undefined", "resolved"]
    values = [[p.a, p.b, p.column, p.difference.value, p.difference.low, p.difference.high,
               p.difference.undefined, p.difference.resolved] for p in pairs]
    if any(_partial(p.difference) for p in pairs):
        note = f"{note} {PARTIAL_NOTE}".strip()
    return _write(stem, markdown_table(header, cells) + _note(note), keys, values)


def write_per_query(rows: Mapping[str, PerQuery], queries: Sequence[str], path: Path) -> Path:
    """Every row's per-query numerators and denominators of Table 2's ratio columns
    (``scoring.per_query``) to the CSV ``path``, one line per row and query: ``row``, ``query``,
    then ``<column>_num``, ``<column>_den`` per column; :func:`read_per_query` reads it back
    exactly."""
    columns = list(next(iter(rows.values())))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["row", "query", *(f"{c}_{part}" for c in columns
                                           for part in ("num", "den"))])
        for name, per in rows.items():
            for i, query in enumerate(queries):
                writer.writerow([name, query, *(repr(float(per[c][k][i])) for c in columns
                                                for k in (0, 1))])
    return path


def read_per_query(path: Path) -> tuple[list[str], dict[str, PerQuery]]:
    """The query ids (in order) and the rows of a :func:`write_per_query` file."""
    with Path(path).open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        lines = list(reader)
    columns = [key.removesuffix("_num") for key in header[2::2]]
    names = list(dict.fromkeys(line[0] for line in lines))
    queries = [line[1] for line in lines if line[0] == names[0]]
    rows: dict[str, PerQuery] = {}
    for name in names:
        values = np.array([line[2:] for line in lines if line[0] == name], dtype=np.float64)
        rows[name] = {c: (values[:, 2 * j], values[:, 2 * j + 1]) for j, c in enumerate(columns)}
    return queries, rows


PARTIAL_MARK = "†"
"""Marks a cell whose interval left out some resamples (their statistic was undefined)."""

PARTIAL_NOTE = (f"{PARTIAL_MARK}: some resamples had no value (none of their queries counts "
                "towards the cell) and are left out; `undefined` in results.json counts them.")


def _partial(iv: Interval) -> str:
    return PARTIAL_MARK if 0 < iv.undefined < iv.n_resamples and math.isfinite(iv.value) else ""


def _note(text: str) -> str:
    return f"\n{text}\n" if text else ""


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
