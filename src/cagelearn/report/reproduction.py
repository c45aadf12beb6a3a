"""``python -m cagelearn.report.reproduction``: one page of verdicts on the paper's findings.

Gathers what the reproduction programme has finished (docs/results/reproduction.md):

* every archived sweep (``sweeps.archive``: ``<runs>/sweep_<name>/<scale>``): its report is
  written to ``<out dir>/reproduction/<name>/`` and its findings (:mod:`.findings`) are grouped
  by the paper's claim, one table row per claim with the verdict of each context;
* the object-count sweeps on the paper-size datasets (scale ``medium_paper``), in a section of
  their own (their reports in ``<out dir>/reproduction/<name>-medium_paper/``);
* the escape experiment (``task=escape_full``'s ``results.json``, copied into the results
  folder): Pearson r of escape time and Q_cl with its Fisher-z interval per object and escape
  test; the paper's claim (r < 0) holds where the interval lies below 0;
* cage acquisition (``task=acquisition``'s ``results.json``): Table 2's paired bootstrap
  differences between retrieval methods over the query objects;
* the VAE sweep (``sweeps.vae_table2``'s ``vae_table2.json``): the same Table 2 claims for the
  VAE chosen on the validation queries among the sweep's variants;
* the thread-count spread beside the seed spread (the ``threads`` sweep).

Sources that are missing are listed with the command that makes them, verdict "not run".
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cagelearn.report import sweeps as sweep_reports
from cagelearn.report.__main__ import write_report
from cagelearn.report.differences import excluded_text
from cagelearn.report.findings import (
    DOES_NOT_HOLD,
    HOLDS,
    INCONCLUSIVE,
    Finding,
    difference_text,
    interval_text,
)
from cagelearn.report.runs import Run, read_sweep
from cagelearn.report.sweep_plan import (
    OBJECT_COUNT_SWEEPS,
    PAPER_SIZE_SCALE,
    PLANNED_SEEDS,
    planned_runs,
    sweep_argument_lists,
)

NOT_RUN = "not run"

PAPER_NUMBERS: dict[str, str] = {
    sweep_reports.CAGE_RATIO_CLAIM: "mask test MSE 0.063 (multi-res) vs 0.155 (single-res) at "
                                    "10 % C_cage",
    sweep_reports.BEST_RATIO_CLAIM: "multi-res test MSE 0.076 / 0.063 / 0.097 / 0.072 at "
                                    "5 / 10 / 15 / 20 %",
    sweep_reports.MORE_OBJECTS_CLAIM: "AUC 0.92 → 1.00 (PC-general), 0.88 → 1.00 (PC-band) "
                                      "from 1 to all objects",
    sweep_reports.GENERAL_OVER_BAND_CLAIM: "AUC / AP 0.97 / 0.92 vs 0.92 / 0.89 at 100 objects",
    sweep_reports.FEWER_ERRORS_CLAIM: "Fig. 12: MSE falls quickly with objects",
    sweep_reports.NO_GAIN_CLAIM: "Fig. 12: no multi-res gain below ~1,000 objects",
    sweep_reports.GAIN_CLAIM: "Fig. 12: multi-res better from ~1,000 objects",
    sweep_reports.FEW_OBJECTS_CLAIM: "Fig. 13 left: large error at low Q_cl with few objects",
    sweep_reports.LOW_QCL_CLAIM: "Fig. 13 right: largest error at low Q_cl",
}
"""The paper's numbers behind each sweep claim (its text, Table 1, Figs. 10-13)."""

PRIMARY_METRICS: dict[str, str] = {
    sweep_reports.CAGE_RATIO_CLAIM: "test/mse",
    sweep_reports.MORE_OBJECTS_CLAIM: "test/auroc",
    sweep_reports.GENERAL_OVER_BAND_CLAIM: "test/auroc",
}
"""The metric a claim's row quotes where its findings hold several (the others: the sweep's
own page)."""

SWEEP_ORDER = ("cage_ratio", "mask_objects", "clearance_objects", "clearance_intervals")
"""The paper's sweeps, in the order of its Sec. 7."""

PAPER_ESCAPE_R: dict[str, float] = {"disk": -0.608, "clench": -0.462, "cone": -0.666,
                                    "balloon_animal": -0.566, "hook": -0.599}
"""Fig. 17: Pearson r of the mean escape time and Q_cl per object."""

ESCAPE_CLAIM = "escape time falls as Q_cl rises"
ESCAPE_NOTE = (
    "Escape rows made on the old pymunk simulation are superseded: it let objects sink into "
    "tools by up to 11 smaller radii and leave complete cages (49 of 240 trials in "
    "`python -m benchmarks.escape_engines`); on Box2D, 0 of 2,400 ([physics.md](../physics.md)). "
    "Escape: `hull` is our reading of the paper's escape test (the object's centre of mass "
    "outside the convex hull of the tool disk centres), `separated` asks the object to get "
    "clear of the tools. Each carries a confound (the hull test fires early when a claw wraps "
    "a tool; the separated test takes longer for wide formations, which have the larger Q_cl), "
    "and complete cages escape in 1.6-25 % of the trials under the separated test: see "
    "[eval_pipeline_tasks.md](../eval_pipeline_tasks.md#both-escape-tests-at-the-papers-size).")

PAPER_TRIALS = 100
"""Sec. 8.3: shaking trials per configuration (``task=escape_full``'s default)."""

PAPER_TABLE2: dict[str, dict[str, float]] = {
    "vae": {"cf_top1": 90.9, "cf_top5": 86.6, "cage_top1": 53.2, "qcl_top1": 5.05},
    "hausdorff": {"cf_top1": 75.5, "cf_top5": 75.2, "cage_top1": 33.6, "qcl_top1": 5.21},
    "hamming": {"cf_top1": 74.4, "cf_top5": 73.9, "cage_top1": 35.4, "qcl_top1": 3.87},
    "random": {"cf_top1": 61.6, "cf_top5": 62.3, "cage_top1": 27.0, "qcl_top1": 13.31},
}
"""Table 2 (500 novel objects): collision-free top 1 / top 5 (%), in C_cage top 1 (%) and the
mean Q_cl of the top cage."""

ACQUISITION_CLAIMS: tuple[tuple[str, str, str, str, str], ...] = (
    # (claim, column, a, b, expected sign of a - b: "+" / "-" / "0" = no resolved difference)
    ("the VAE finds the most collision-free placements (Table 2)", "cf_top1", "vae",
     "hausdorff", "+"),
    ("the VAE finds the most collision-free placements (Table 2)", "cf_top1", "vae", "hamming",
     "+"),
    ("Hamming gives better cages than the VAE (lower Q_cl, Table 2)", "qcl_top1", "hamming",
     "vae", "-"),
    ("no significant difference between Hausdorff and the VAE (Table 2)", "cage_top1",
     "hausdorff", "vae", "0"),
    ("every distance beats random retrieval (Table 2)", "cage_top1", "vae", "random", "+"),
    ("every distance beats random retrieval (Table 2)", "cage_top1", "hamming", "random", "+"),
    ("every distance beats random retrieval (Table 2)", "cage_top1", "hausdorff", "random", "+"),
)
"""The paper's Table 2 claims as paired differences of two rows in one column."""

COLUMN_NAMES = {"cf_top1": "collision-free top 1 (%)", "cf_top5": "collision-free top 5 (%)",
                "cage_top1": "in C_cage top 1 (%)", "qcl_top1": "Q_cl of the top cage"}


@dataclass(frozen=True)
class Row:
    """One row of the verdict table."""

    finding: str
    paper: str
    ours: str
    verdict: str
    command: str
    compute: str


def sweep_command(name: str, scale: str) -> str:
    """The commands that run (or resume) sweep ``name`` at ``scale`` at :data:`PLANNED_SEEDS`,
    two runs side by side where :func:`~cagelearn.report.sweep_plan.sweep_arguments` allows (one
    per dataset at the paper-size scale, apart by ``<br>``)."""
    seeds = ",".join(map(str, PLANNED_SEEDS))
    return "<br>".join(f"`python train.py {' '.join(arguments)}`"
                       for arguments in sweep_argument_lists(name, scale, seeds, 2))


def compute_text(runs: Sequence[Run], planned: int | None = None,
                 planned_seeds: Sequence[int] = PLANNED_SEEDS) -> str:
    """``"<n> [of <planned>] runs[ + <m> at added seeds <s>], <h> run-hours at <t> thread(s)"``:
    the runs' wall time (``perf/wall_s``, summed, added seeds included; two ran side by side) and
    their torch threads. Runs at seeds outside ``planned_seeds`` (added where a paired interval
    held 0) are counted apart from the plan."""
    seconds = sum(float(r.metrics.get("perf/wall_s") or 0.0) for r in runs)
    threads = sorted({int(r.metrics.get("run/num_threads", 0)) for r in runs})
    added = [r for r in runs if r.seed not in planned_seeds]
    n_planned = len(runs) - len(added)
    done = f"{n_planned}" if planned is None else f"{n_planned} of {planned}"
    seeds = ", ".join(str(s) for s in sorted({r.seed for r in added}))
    extra = f" + {len(added)} at added seeds {seeds}" if added else ""
    return (f"{done} runs{extra}, {seconds / 3600:.1f} run-hours at "
            f"{'/'.join(map(str, threads))} thread(s)")


def eval_compute(results: dict[str, Any]) -> str:
    """``"<m> min"`` of an eval task's ``run/wall_s`` (empty where it was not recorded)."""
    wall = results.get("run/wall_s")
    return "" if wall is None else f"{wall / 60:.0f} min wall"


def verdict_of(verdicts: Sequence[tuple[str, str]]) -> str:
    """One verdict over ``(context, verdict)`` pairs: the common one, else ``"mixed: ..."``
    naming the contexts of each (apart by " / ": a context may hold a comma)."""
    kinds = {v for _, v in verdicts}
    if len(kinds) == 1:
        return f"**{kinds.pop()}**"
    parts = [f"{kind} ({' / '.join(c for c, v in verdicts if v == kind)})"
             for kind in (HOLDS, DOES_NOT_HOLD, INCONCLUSIVE) if kind in kinds]
    return "mixed: " + "; ".join(parts)


def _finding_text(f: Finding) -> str:
    """The context's two values, their paired and unpaired ``a − b`` and, where inconclusive,
    the smallest difference the interval excludes."""
    bound = f.bound()
    return (f"{f.context}: {f.a} {interval_text(f.a_value)} vs {f.b} "
            f"{interval_text(f.b_value)}; {difference_text(f)}"
            + (f" → **{bound}**" if bound else ""))


def sweep_rows(findings: Sequence[Finding], command: str, compute: str) -> list[Row]:
    """One row per claim of a sweep's findings (its primary metric only, where it has one)."""
    by_claim: dict[str, list[Finding]] = defaultdict(list)
    for f in findings:
        if f.metric == PRIMARY_METRICS.get(f.claim, f.metric):
            by_claim[f.claim].append(f)
    return [Row(claim, PAPER_NUMBERS.get(claim, ""),
                "<br>".join(_finding_text(f) for f in group) + f" ({group[0].metric})",
                verdict_of([(f.context, f.verdict) for f in group]), command, compute)
            for claim, group in by_claim.items()]


SUPERSEDED = ("superseded: made on the old pymunk simulation, in which objects sank into tools "
              "and left complete cages ([physics.md](../physics.md)); to be rerun on Box2D")
"""The verdict of escape results made before the sound physics (no ``engine`` recorded)."""


def escape_rows(results: dict[str, Any], command: str) -> list[Row]:
    """One row per object of ``task=escape_full``'s results: r with its interval per test
    (:data:`SUPERSEDED` for results made before the engine was recorded)."""
    rows = []
    tests = results.get("escape_tests", ["hull"])
    if results["trials"] != PAPER_TRIALS:  # the command that made these results
        command = command.rstrip("`") + f" task.trials={results['trials']}`"
    for name, row in results["objects"].items():
        by_test = row.get("by_test", {tests[0]: row})
        cells, verdicts = [], []
        for test in tests:
            stats = by_test[test]
            r, ci = stats["pearson_q_cl"], stats["pearson_q_cl_ci95"]
            cells.append(f"{test}: r = {r:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]"
                         + _controlled_text(stats))
            verdicts.append((f"{test} test", HOLDS if ci[1] < 0 else DOES_NOT_HOLD
                             if ci[0] > 0 else INCONCLUSIVE))
        rows.append(Row(f"{ESCAPE_CLAIM}: {name} (Fig. 17)",
                        f"r = {PAPER_ESCAPE_R.get(name, float('nan')):+.3f}",
                        "<br>".join(cells) + f" (n = {row['configs']} configurations, "
                        f"{results['trials']} trials each)",
                        verdict_of(verdicts) if "engine" in results else SUPERSEDED,
                        command, eval_compute(results)))
    return rows


def _controlled_text(stats: dict[str, Any]) -> str:
    """The partial r given the formation radius, and the hold rate's r with Q_cl, where the
    results hold them (``task=escape`` since the Box2D physics)."""
    text = ""
    for label, key in (("given formation radius", "partial_q_cl_given_radius"),
                       ("hold rate given formation radius", "hold_rate_partial_q_cl_given_radius")):
        found = stats.get(key)
        if found:
            low, high = found["ci95"]
            text += f"; {label}: partial r = {found['r']:+.2f} [{low:+.2f}, {high:+.2f}]"
    if stats.get("mean_hold_rate") is not None:
        text += f"; mean hold rate {stats['mean_hold_rate']:.2f}"
    return text


def acquisition_rows(results: dict[str, Any], command: str, label: str = "") -> list[Row]:
    """One row per Table 2 claim, from the paired bootstrap differences of ``results`` (claims
    without their pair are left out); ``label`` is appended to each claim."""
    paired = {(p["a"], p["b"], p["column"]): p for p in results.get("table2_paired", [])}
    n = results.get("bootstrap", {}).get("n_queries")
    by_claim: dict[str, list[tuple[str, str, str]]] = defaultdict(list)
    for claim, column, a, b, sign in ACQUISITION_CLAIMS:
        pair = paired.get((a, b, column))
        flipped = pair is None and (b, a, column) in paired
        if flipped:
            pair = paired[(b, a, column)]
        if pair is None or pair["low"] is None:
            continue
        d, low, high = (pair[k] * (-1 if flipped else 1) for k in ("difference", "low", "high"))
        low, high = min(low, high), max(low, high)
        resolved = low > 0 or high < 0
        if sign == "0":
            verdict = DOES_NOT_HOLD if resolved else HOLDS
        else:
            observed = "+" if low > 0 else "-" if high < 0 else "0"
            verdict = (HOLDS if observed == sign else
                       INCONCLUSIVE if observed == "0" else DOES_NOT_HOLD)
        paper = PAPER_TABLE2.get(a, {}).get(column), PAPER_TABLE2.get(b, {}).get(column)
        bound = f" → **{excluded_text(low, high)}**" if verdict == INCONCLUSIVE else ""
        by_claim[claim].append((
            f"{a} − {b}, {COLUMN_NAMES.get(column, column)}: {d:+.3g} [{low:+.3g}, {high:+.3g}]"
            f"{bound}", f"{a} {paper[0]} vs {b} {paper[1]}", verdict))
    rows = []
    for claim, items in by_claim.items():
        rows.append(Row(claim + label, "; ".join(p for _, p, _ in items),
                        "<br>".join(t for t, _, _ in items) + f" (bootstrap over n = {n} query "
                        "objects)", verdict_of([(t.split(":")[0], v) for t, _, v in items]),
                        command, eval_compute(results)))
    return rows


VAE_SWEEP_COMMAND = ("`python train.py -m +sweep=vae scale=medium hydra/launcher=joblib "
                     "hydra.launcher.n_jobs=2`, then `python -m sweeps.vae_table2 "
                     "outputs/multirun/sweep_vae/medium`")


def vae_sweep_rows(table: dict[str, Any], command: str) -> list[Row]:
    """The Table 2 claims on the VAE of ``table`` (``sweeps.vae_table2``) chosen on the
    validation queries: its paired differences against Hausdorff and Hamming."""
    chosen = next((v for v in table["vaes"] if v["job"] == table["selected"]), None)
    if chosen is None:
        return []
    training_h = sum(float(v["training"].get("wall_s") or 0.0) for v in table["vaes"]) / 3600
    results = {"table2_paired": chosen["paired"], "bootstrap": table["bootstrap"],
               "run/wall_s": table.get("run/wall_s")}
    rows = acquisition_rows(results, command, f"; VAE sweep: {chosen['job']}, chosen on val "
                                              f"among {len(table['vaes'])}")
    training = f"{len(table['vaes'])} VAEs, {training_h:.1f} run-hours"
    return [Row(r.finding, r.paper, r.ours, r.verdict, r.command,
                f"{training}; {r.compute}" if r.compute else training) for r in rows]


VERDICT_KINDS = (HOLDS, DOES_NOT_HOLD, INCONCLUSIVE, "mixed", "superseded")


def verdict_counts(rows: Sequence[Row]) -> dict[str, int]:
    """Rows per kind of verdict (:data:`VERDICT_KINDS`: a row's common verdict, ``mixed`` or
    ``superseded``)."""
    counts = dict.fromkeys(VERDICT_KINDS, 0)
    for row in rows:
        kind = row.verdict.strip("*").split(":")[0]
        counts[kind] = counts.get(kind, 0) + 1
    return counts


def counts_text(rows: Sequence[Row]) -> str:
    """``"Verdicts of the 19 rows: 1 holds, 3 does not hold, ..."``."""
    counts = verdict_counts(rows)
    return (f"Verdicts of the {len(rows)} rows: "
            + ", ".join(f"{n} {kind}" for kind, n in counts.items()) + ".")


def _table(rows: Sequence[Row]) -> list[str]:
    lines = ["| finding (paper) | paper | ours: mean [95 % interval] (n); a − b | verdict | "
             "command | compute |", "|---|---|---|---|---|---|"]
    lines += [f"| {r.finding} | {r.paper} | {r.ours} | {r.verdict} | {r.command} | {r.compute} |"
              for r in rows]
    return lines


def _sweep_section(names: Sequence[str], runs_dir: Path, results_dir: Path, scale: str,
                   suffix: str = "") -> tuple[list[Row], list[str], list[str], str]:
    """Rows, missing sweeps, report links and the thread-count notes of sweeps ``names`` at
    ``scale``; each report goes to ``<results_dir>/reproduction/<name><suffix>/``."""
    rows: list[Row] = []
    missing: list[str] = []
    reports: list[str] = []
    threads_text = ""
    for name in names:
        archive = runs_dir / f"sweep_{name}" / scale
        command = sweep_command(name, scale)
        try:
            runs, _ = read_sweep(archive)
        except (FileNotFoundError, ValueError):
            missing.append(f"sweep `{name}` at scale {scale}: {command}")
            continue
        folder = f"{name}{suffix}"
        write_report(archive, results_dir / "reproduction" / folder)
        reports.append(f"[{folder}](reproduction/{folder}/{name}.md)")
        if name == "threads":
            threads_text = sweep_reports.threads(runs).notes
            continue
        rows += sweep_rows(sweep_reports.SWEEPS[name](runs).findings, command,
                           compute_text(runs, planned_runs(name, scale=scale)))
    return rows, missing, reports, threads_text


PAPER_SIZE_INTRO = (
    "The object-count sweeps again on the paper-size datasets (PC-general 3,811 objects, 3,049 "
    "of them for training; PC-band 772, 617 for training) at the paper's counts 1 / 10 / 100 / "
    "1,000 / all, at the medium budget (`scale=medium_paper`: 5,000 steps of batch 100, 1 "
    "thread, early stopping). The multi-res gain is expected from 1,000 training objects "
    "(Fig. 12), so only these rows can test it.")


def build(runs_dir: Path, results_dir: Path, scale: str) -> tuple[str, dict[str, Any]]:
    """The Markdown page and a JSON summary of every row (see the module docstring)."""
    rows, missing, reports, threads_text = _sweep_section(
        (*SWEEP_ORDER, "threads"), runs_dir, results_dir, scale)
    paper_rows, paper_missing, paper_reports, _ = _sweep_section(
        OBJECT_COUNT_SWEEPS, runs_dir, results_dir, PAPER_SIZE_SCALE, f"-{PAPER_SIZE_SCALE}")
    missing += paper_missing
    reports += paper_reports
    for stem, command, make in (
            ("escape_full", "`python eval.py task=escape_full task.workers=2`", escape_rows),
            ("acquisition", "`python eval.py task=acquisition data_root=outputs/datasets/"
                            "pc_band-cpu task.compare=[cf_top1,cage_top1,qcl_top1]`",
             acquisition_rows),
            ("vae_table2", VAE_SWEEP_COMMAND, vae_sweep_rows)):
        path = results_dir / "reproduction" / f"{stem}.json"
        if path.is_file():
            rows += make(json.loads(path.read_text()), command)
        else:
            missing.append(f"`{stem}`: {command}, its JSON copied to reproduction/{path.name}")
    lines = ["# Reproduction: the paper's findings at a real budget", "",
             "Made by `python -m cagelearn.report.reproduction` from the archived sweep runs "
             f"(`docs/results/runs/*/{scale}`) and the eval results in `reproduction/`. A "
             "verdict needs the 95 % interval of the difference to exclude 0: **holds** in the "
             "paper's direction, **does not hold** in the other, **inconclusive** where it "
             "holds 0; an inconclusive comparison states the smallest difference its interval "
             "excludes (**no difference larger than X**, X = the larger bound's size). Sweeps: "
             "the two arms of a comparison ran at the same seeds (the same seed gives the same "
             "initialisation stream and shuffle, and on one dataset the same object subset and "
             "set compositions), so the verdict rests on the paired interval, the Student t "
             "interval of the per-seed differences a − b (valid whatever the seed shares, as "
             "seeds are independent); the unpaired one (the values of a − b that the two arms' own "
             "Student t intervals allow) stands beside it, and is used only where two arms "
             "share fewer than two seeds. Escape: Fisher z over configurations; acquisition: "
             "paired percentile bootstrap over query objects.", "",
             *_table(rows), "", counts_text(rows)]
    if any(r.finding.startswith(ESCAPE_CLAIM) for r in rows):
        lines += ["", ESCAPE_NOTE]
    if paper_rows:
        lines += ["", "## At the paper's dataset sizes", "", PAPER_SIZE_INTRO, "",
                  *_table(paper_rows), "", counts_text(paper_rows)]
    if reports:
        lines += ["", "Each sweep's tables, figure and every finding: " + ", ".join(reports)
                  + "."]
    if threads_text:
        lines += ["", "## Thread count against seed", "", threads_text]
    if missing:
        lines += ["", "## Not run yet", "", *[f"- {m}" for m in missing]]
    summary = {"rows": [r.__dict__ for r in rows],
               "paper_size_rows": [r.__dict__ for r in paper_rows], "missing": missing,
               "threads": threads_text}
    return "\n".join(lines) + "\n", summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="docs/results/runs",
                        help="the archive of sweep runs (sweeps.archive)")
    parser.add_argument("--results", default="docs/results",
                        help="where the page, the sweep reports and the eval results live")
    parser.add_argument("--scale", default="medium")
    args = parser.parse_args(argv)
    results = Path(args.results)
    page, summary = build(Path(args.runs), results, args.scale)
    (results / "reproduction.md").write_text(page)
    (results / "reproduction" / "verdicts.json").parent.mkdir(parents=True, exist_ok=True)
    (results / "reproduction" / "verdicts.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(results / "reproduction.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
