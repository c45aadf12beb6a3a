"""``python -m benchmarks.cli [--query PATH ...] [--runs 5]``: the query command line's time.

Runs ``python eval.py task=acquisition query=PATH`` ``--runs`` times per query (after one
warm-up run: numba's cache and the page cache filled) and prints, as a Markdown table, the
medians of its wall time, of the planner's own time (``stats.seconds.total`` in
``proposals.json``) and of their difference, the overhead (start-up, imports, Hydra, the known
objects, the figure); then the median wall time of ``import cagelearn.planning`` in a fresh
interpreter. Each run writes into a temporary directory.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_QUERY = "tests/data/drill_photo.jpg"


def run_query(query: str, out: Path, overrides: list[str]) -> tuple[float, float]:
    """``(wall s, planner s)`` of one ``eval.py task=acquisition query=QUERY`` into ``out``."""
    command = [sys.executable, str(ROOT / "eval.py"), "task=acquisition", f"query={query}",
               f"hydra.run.dir={out}", *overrides]
    started = time.perf_counter()
    run = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if run.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{run.stderr[-3000:]}")
    stats = json.loads((out / "proposals.json").read_text())["stats"]
    return wall, float(stats["seconds"]["total"])


def import_seconds(module: str) -> float:
    """Wall time of ``python -c "import MODULE"`` less that of ``python -c pass`` (s)."""
    def wall(code: str) -> float:
        started = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
        return time.perf_counter() - started

    return wall(f"import {module}") - wall("pass")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--query", nargs="+", default=[DEFAULT_QUERY])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("overrides", nargs="*", help="more eval.py overrides (key=value)")
    args = parser.parse_args()
    print("| query | runs | CLI wall (s) | planner `stats.seconds.total` (s) | overhead (s) |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for q, query in enumerate(args.query):
            run_query(query, Path(tmp) / f"warm-{q}", args.overrides)
            times = [run_query(query, Path(tmp) / f"{q}-{i}", args.overrides)
                     for i in range(args.runs)]
            walls, plans = zip(*times, strict=True)
            overheads = [w - p for w, p in times]
            print(f"| `{query}` | {args.runs} | {statistics.median(walls):.2f} | "
                  f"{statistics.median(plans):.2f} | {statistics.median(overheads):.2f} "
                  f"({min(overheads):.2f}–{max(overheads):.2f}) |")
    seconds = [import_seconds("cagelearn.planning") for _ in range(args.runs)]
    print(f"\n`import cagelearn.planning`: {statistics.median(seconds):.2f} s "
          f"(median of {args.runs}, fresh interpreters, less the interpreter's own start)")


if __name__ == "__main__":
    main()
