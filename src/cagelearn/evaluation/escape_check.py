"""``task=escape_check`` (issue #13): why does an object's escape time not fall with Q_cl?

``task=escape`` found Pearson r(escape time, Q_cl) near zero or positive for the non-convex
objects (the clench +0.20 at 300 configurations, the paper -0.46) and complete cages (Q_cl = 0)
that "escape". This task tests the candidate causes on one object or a few (default the
clench), on C_cage configurations found as ``task=escape`` finds them
(:func:`cagelearn.evaluation.escape.find_cages`, the same random streams):

1. **The escape test.** Every trial is run once and watched by both escape tests of
   :mod:`cagelearn.simulation` (``hull``: the centre of mass leaves the hull of the tool disk
   centres, ``task=escape``'s test; ``separated``: the object is clear of the tools' bounding
   circle, the rrt labeller's escape region). Per test: r(mean escape time, Q_cl) with its
   Fisher-z interval, over all configurations and over the partial cages (Q_cl > 0), and the
   escape fraction and mean escape time of the complete cages. The hull test is scored on the
   configurations whose object centre starts inside the tools' hull (``task=escape``'s set);
   ``separated_all`` also counts those that start outside (``require_inside: false``, the
   default), which tests the sampling filter.
2. **Physics penetration.** The deepest overlap of an object disk and a tool disk per trial
   (:func:`cagelearn.simulation.penetration`), up to the escape or ``t_max``, for the complete
   cages' trials that escaped and those that did not. Beside it, per complete cage, the
   overlap an escape *needs*: the least shrinkage of the tool radii that opens the cage (grid
   labeller, bisection); an object can leave a complete cage only by overlapping a tool that
   deep (the tools shake rigidly, so the cage does not open).
3. **The labels.** ``rrt_configs`` configurations (first the complete cages that escape
   fastest, up to half, then a random draw of the others) re-labelled by the rrt labeller
   (Alg. 1): agreement on C_cage membership, complete cages and Q_cl with the grid.
4. **The fastest trials.** Per test, the ``fastest`` quickest escapes of complete cages (of the
   lowest-Q_cl configurations when no complete cage escapes), re-run with snapshots: the scene
   at the start with the path of the centre of mass, at the hull escape, at the separation and
   at the deepest overlap, all in the tools' frame.
5. **A physics knob** (``knob_substeps`` / ``knob_step``, off by default): every trial again
   with more physics steps per stride or a shorter step, the same statistics.

Writes ``escape_check.json`` (also returned, so ``results.json`` holds the same),
``escape_check.png`` (the summary) and ``escape_check_fastest_<test>.png``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray
from scipy.stats import spearmanr
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.caging.grid import GridObject
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.escape import (
    CageSet,
    EscapeTask,
    pearson,
    pearson_interval,
)
from cagelearn.evaluation.scenes import NamedObject
from cagelearn.geometry import Disks
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import draw_disks, draw_scene
from cagelearn.simulation import (
    ESCAPE_TESTS,
    ShakeParams,
    TrialRecord,
    shake_trial,
    starts_inside,
)

log = logging.getLogger(__name__)

CHECK_FILE = "escape_check.json"
FIGURE_FILE = "escape_check.png"
FASTEST_FILE = "escape_check_fastest_{test}.png"
FIELDS = tuple(f"{kind}_{test}" for kind in ("escape_s", "penetration", "relative_penetration")
               for test in ESCAPE_TESTS)
"""Columns of a trial row: escape time (s) per test, then the deepest overlap (units) until
it, then that overlap relative to the smaller radius of its pair."""
TEST_COLOURS = {"hull": "#1f77b4", "separated": "#d62728"}


def _check_trials(
    job: tuple[int, int], obj: Disks, tools: list[Disks], params: ShakeParams, seed: int,
    trials: int,
) -> tuple[tuple[int, int], NDArray[np.float64]]:
    """Worker: ``(trials, len(FIELDS))`` rows of configuration ``job = (object, config)``, trial
    ``t`` seeded ``[seed, object, config, t]`` as in ``task=escape``."""
    o, c = job
    rows = []
    for t in range(trials):
        rec = shake_trial(obj, tools, params, np.random.default_rng([seed, o, c, t]))
        rows.append([getattr(rec, kind)[test] for kind in
                     ("escape_s", "penetration", "relative_penetration") for test in ESCAPE_TESTS])
    return job, np.array(rows)


def column(rows: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Column ``name`` (one of :data:`FIELDS`) of trial rows ``(..., len(FIELDS))``."""
    return rows[..., FIELDS.index(name)]


def summary(values: NDArray[np.float64]) -> dict[str, float | int | None]:
    """Count, mean, median, 90th percentile and maximum of ``values`` (None where empty)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        return {"n": 0, "mean": None, "median": None, "p90": None, "max": None}
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)),
            "p90": float(np.quantile(v, 0.9)), "max": float(v.max())}


def escape_summary(
    norm: NDArray[np.float64], q_cl: NDArray[np.float64], eps_col: NDArray[np.float64]
) -> dict[str, Any]:
    """Escape statistics of normalised escape times ``norm`` ``(C, T)`` (1: never escaped) of
    configurations with Q_cl ``q_cl`` and clearance ``eps_col`` ``(C,)``."""
    mean = norm.mean(axis=1)
    complete = q_cl <= 0

    def group(mask: NDArray[np.bool_]) -> dict[str, Any]:
        return {"configs": int(mask.sum()),
                "mean_escape_normalised": float(mean[mask].mean()) if mask.any() else None,
                "escaped_fraction": float(np.mean(norm[mask] < 1)) if mask.any() else None}

    partial = ~complete
    return {
        "configs": len(mean),
        "pearson_q_cl": pearson(mean, q_cl),
        "pearson_q_cl_ci95": pearson_interval(mean, q_cl),
        "pearson_q_cl_partial": pearson(mean[partial], q_cl[partial]),
        "pearson_q_cl_partial_ci95": pearson_interval(mean[partial], q_cl[partial]),
        "spearman_q_cl": spearman(mean, q_cl),
        "pearson_eps_col": pearson(mean, eps_col),
        "mean_escape_normalised": float(mean.mean()),
        "escaped_fraction": float(np.mean(norm < 1)),
        "complete": group(complete),
        "partial": group(partial),
    }


def spearman(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Spearman rank correlation (None where :func:`pearson` would be None)."""
    if pearson(a, b) is None:
        return None
    return float(spearmanr(a, b).statistic)


def escape_stats(
    rows: NDArray[np.float64], cage: CageSet, inside: NDArray[np.bool_], t_max: float
) -> dict[str, Any]:
    """Per escape test, :func:`escape_summary` on the configurations starting inside the hull;
    ``separated_all``: the separated test on all of them; ``hull_vs_separated``: of the trials
    (starting inside) that escaped by the hull test, the fraction never separated by ``t_max``
    and the median delay from the hull escape to the separation (s)."""
    out: dict[str, Any] = {}
    for test in ESCAPE_TESTS:
        norm = column(rows, f"escape_s_{test}") / t_max
        out[test] = escape_summary(norm[inside], cage.q_cl[inside], cage.eps_col[inside])
    norm = column(rows, "escape_s_separated") / t_max
    out["separated_all"] = escape_summary(norm, cage.q_cl, cage.eps_col)
    hull = column(rows[inside], "escape_s_hull").ravel()
    sep = column(rows[inside], "escape_s_separated").ravel()
    escaped = hull < t_max
    both = escaped & (sep < t_max)
    out["hull_vs_separated"] = {
        "hull_escapes": int(escaped.sum()),
        "never_separated_fraction": float(np.mean(sep[escaped] >= t_max)) if escaped.any()
        else None,
        "median_delay_s": float(np.median(sep[both] - hull[both])) if both.any() else None,
    }
    return out


def penetration_stats(
    rows: NDArray[np.float64], q_cl: NDArray[np.float64], t_max: float
) -> dict[str, Any]:
    """Deepest overlap per trial (units, and relative to the smaller radius), for complete and
    partial cages, per test, split by whether the trial escaped by that test."""
    out: dict[str, Any] = {}
    for name, mask in [("complete", q_cl <= 0), ("partial", q_cl > 0)]:
        out[name] = {}
        for test in ESCAPE_TESTS:
            escaped = column(rows[mask], f"escape_s_{test}") < t_max
            depth = column(rows[mask], f"penetration_{test}")
            relative = column(rows[mask], f"relative_penetration_{test}")
            out[name][test] = {
                "escaped": {"depth": summary(depth[escaped]),
                            "relative": summary(relative[escaped])},
                "stayed": {"depth": summary(depth[~escaped]),
                           "relative": summary(relative[~escaped])},
            }
    return out


def required_penetration(
    grid: GridObject, tool_disks: Disks, high: float, tol: float
) -> tuple[float, bool]:
    """The least overlap ``delta`` (units) with which the object can leave a complete cage:
    the smallest shrinkage of every tool radius at which the grid labeller finds an escape
    (an overlap of ``delta`` with the real tools is clearance 0 with the shrunk ones), by
    bisection to ``tol``. Returns ``(delta, found)``; ``(high, False)`` if the cage holds even
    with the radii ``high`` smaller."""

    def opens(delta: float) -> bool:
        shrunk = tool_disks.copy()
        shrunk[:, 2] -= delta
        return not grid.label(shrunk).complete_cage

    if not opens(high):
        return high, False
    low = 0.0
    while high - low > tol:
        mid = (low + high) / 2
        low, high = (low, mid) if opens(mid) else (mid, high)
    return high, True


def rrt_sample(
    q_cl: NDArray[np.float64], mean_separated: NDArray[np.float64], n: int,
    rng: np.random.Generator,
) -> list[int]:
    """``n`` configurations to re-label: the complete cages that escape fastest (mean
    separated escape time), up to half, then a random draw of the rest."""
    complete = np.flatnonzero(q_cl <= 0)
    first = complete[np.argsort(mean_separated[complete], kind="stable")][: n // 2].tolist()
    rest = np.setdiff1d(np.arange(len(q_cl)), first)
    more = rng.choice(rest, size=min(n - len(first), len(rest)), replace=False).tolist()
    return [int(i) for i in first + more]


def rrt_agreement(grid_rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Agreement of rrt and grid labels (rows with ``grid_*`` / ``rrt_*`` keys)."""
    if not grid_rows:
        return {"configs": 0}
    g = {k: np.array([r[f"grid_{k}"] for r in grid_rows]) for k in ("q_cl", "in_cage",
                                                                   "complete_cage")}
    r = {k: np.array([row[f"rrt_{k}"] for row in grid_rows]) for k in ("q_cl", "in_cage",
                                                                      "complete_cage")}
    dq = np.abs(g["q_cl"] - r["q_cl"])
    grid_complete = g["complete_cage"].astype(bool)
    return {
        "configs": len(grid_rows),
        "in_cage_agreement": float(np.mean(g["in_cage"] == r["in_cage"])),
        "complete_cage_agreement": float(np.mean(g["complete_cage"] == r["complete_cage"])),
        "grid_complete_rrt_escapes": int(np.sum(grid_complete & ~r["complete_cage"].astype(bool))),
        "grid_complete": int(grid_complete.sum()),
        "median_abs_dq_cl": float(np.median(dq)),
        "max_abs_dq_cl": float(dq.max()),
        "pearson_q_cl": pearson(g["q_cl"], r["q_cl"]),
    }


class EscapeCheckTask(EscapeTask):
    """Tests why escape time and Q_cl disagree (module docstring).

    Args:
        objects: named shapes (default ``["clench"]``).
        n_configs: C_cage configurations per object (``find_cages``).
        trials: shaking trials per configuration.
        alpha, step, t_max, substeps, damping, friction, independent, workers, sample_batch,
            max_samples: as in :class:`~cagelearn.evaluation.escape.EscapeTask`.
        require_inside: keep only configurations whose object centre starts inside the tools'
            hull (``task=escape``'s set); default False: keep all, score the hull test on
            those inside.
        rrt_configs: configurations per object re-labelled by the rrt labeller (0: none).
        rrt_iterations, rrt_tol: its RRT cap per escape query and bisection tolerance (units).
        fastest: fastest escaping trials drawn per test.
        penetration_tol: bisection tolerance of the required overlap (units).
        knob_substeps, knob_step: if either is set, every trial again with these
            ``substeps`` / ``step`` (the others unchanged).
    """

    def __init__(
        self, objects: list[str] | None = None, n_configs: int = 60, trials: int = 30,
        alpha: float = 0.05, step: float = 2.0, t_max: float = 10.0,
        substeps: int | None = None,
        damping: float = 0.2, friction: float = 0.6, independent: bool = False,
        engine: str = "box2d", workers: int = 2, sample_batch: int = 500,
        max_samples: int = 20_000, require_inside: bool = False, rrt_configs: int = 20,
        rrt_iterations: int = 10_000,
        rrt_tol: float = 0.05, fastest: int = 6, penetration_tol: float = 0.02,
        knob_substeps: int | None = None, knob_step: float | None = None,
        setting: str = "check",
    ) -> None:
        super().__init__(
            objects=list(objects or ["clench"]), n_configs=n_configs, trials=trials, alpha=alpha,
            step=step, t_max=t_max, substeps=substeps, damping=damping, friction=friction,
            independent=independent, engine=engine, workers=workers, sample_batch=sample_batch,
            max_samples=max_samples, use_pipeline=False, setting=setting,
            escape_tests=("separated",),  # its own worker watches every test
            require_inside=require_inside,
        )
        for name, value in [("rrt_configs", rrt_configs), ("fastest", fastest)]:
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an int >= 0, got {value!r}")
        if not penetration_tol > 0:
            raise ValueError(f"penetration_tol must be > 0, got {penetration_tol!r}")
        self.rrt_configs, self.rrt_iterations, self.rrt_tol = rrt_configs, rrt_iterations, rrt_tol
        self.fastest, self.penetration_tol = fastest, penetration_tol
        changes = {k: v for k, v in [("substeps", knob_substeps), ("step", knob_step)]
                   if v is not None}
        self.knob = dataclasses.replace(self.params, **changes) if changes else None

    def run(self, context: EvalContext) -> dict[str, Any]:
        objects, cages = self._objects_and_cages(context.seed)
        rows = self._simulate(objects, cages, context.seed, worker=_check_trials)
        knob_rows = (None if self.knob is None else
                     self._simulate(objects, cages, context.seed, worker=_check_trials,
                                    params=self.knob))
        t_max = self.params.t_max
        results: dict[str, Any] = {}
        figures = [FIGURE_FILE]
        for o, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
            inside = np.array([starts_inside(obj.disks, t) for t in cage.tools])
            complete = np.flatnonzero(cage.q_cl <= 0)
            grid = GridObject(obj.disks)
            needed = [required_penetration(grid, np.concatenate(cage.tools[c]),
                                           0.9 * float(np.concatenate(cage.tools[c])[:, 2].min()),
                                           self.penetration_tol)
                      for c in tqdm(complete, desc="required overlap", unit="config")]
            mean_sep = column(rows[o], "escape_s_separated").mean(axis=1)
            rrt_rows = self._relabel(obj, cage, rrt_sample(
                cage.q_cl, mean_sep, min(self.rrt_configs, len(cage.tools)),
                np.random.default_rng([context.seed, o, 13])), context.seed)
            fastest = {test: self._fastest(obj, cage, rows[o], test, o, context.seed)
                       for test in ESCAPE_TESTS}
            escape_frac_sep = np.mean(column(rows[o], "escape_s_separated") < t_max, axis=1)
            row: dict[str, Any] = {
                "configs": len(cage.tools),
                "sampled": cage.sampled,
                "starts_inside": int(inside.sum()),
                "complete_cages": len(complete),
                "tests": escape_stats(rows[o], cage, inside, t_max),
                "penetration": penetration_stats(rows[o], cage.q_cl, t_max),
                "required_penetration": {
                    "per_complete_cage": [{"config": int(c), "delta": d, "found": f,
                                           "escaped_fraction_separated":
                                               float(escape_frac_sep[c])}
                                          for c, (d, f) in zip(complete, needed, strict=True)],
                    "delta": summary(np.array([d for d, _ in needed])),
                    "pearson_delta_escaped_fraction": pearson(
                        np.array([d for d, _ in needed]), escape_frac_sep[complete]),
                },
                "rrt": {**rrt_agreement(rrt_rows), "per_config": rrt_rows},
                "fastest": {test: f["trials"] for test, f in fastest.items()},
                "knob": None if knob_rows is None else {
                    "params": dataclasses.asdict(self.knob),  # type: ignore[arg-type]
                    "tests": escape_stats(knob_rows[o], cage, inside, t_max),
                    "penetration": penetration_stats(knob_rows[o], cage.q_cl, t_max),
                },
                "per_config": {"q_cl": cage.q_cl.tolist(), "eps_col": cage.eps_col.tolist(),
                               "starts_inside": inside.tolist()},
                "per_trial": {name: column(rows[o], name).tolist() for name in FIELDS},
            }
            results[obj.name] = row
            for test, f in fastest.items():
                if f["figure"] is not None:
                    name = (FASTEST_FILE.format(test=test) if len(objects) == 1
                            else FASTEST_FILE.format(test=f"{obj.name}_{test}"))
                    save_figure(f["figure"], context.out_dir / name)
                    figures.append(name)
            stats = row["tests"]
            log.info("%s: r(Q_cl) hull %s, separated %s; complete cages escaped hull %s, "
                     "separated %s", obj.name, stats["hull"]["pearson_q_cl"],
                     stats["separated"]["pearson_q_cl"],
                     stats["hull"]["complete"]["escaped_fraction"],
                     stats["separated"]["complete"]["escaped_fraction"])
        save_figure(check_figure(objects, cages, rows, results, knob_rows, t_max),
                    context.out_dir / FIGURE_FILE)
        out = {
            "setting": self.setting,
            "trials": self.trials,
            "t_max_s": t_max,
            "params": dataclasses.asdict(self.params),
            "require_inside": self.require_inside,
            "rrt": {"iterations": self.rrt_iterations, "tol": self.rrt_tol},
            "objects": results,
            "figures": figures,
        }
        (context.out_dir / CHECK_FILE).write_text(json.dumps(out, indent=2, sort_keys=True)
                                                  + "\n")
        return out

    def _relabel(
        self, obj: NamedObject, cage: CageSet, sample: list[int], seed: int
    ) -> list[dict[str, Any]]:
        """Grid and rrt labels of the configurations ``sample``."""
        if not sample:
            return []
        tools = [np.concatenate(cage.tools[c]) for c in sample]
        grid = label_batch(obj.disks, tools, method="grid")
        rrt = [label_batch(obj.disks, [t], method="rrt", max_iterations=self.rrt_iterations,
                           tol=self.rrt_tol, seed=seed)[0]
               for t in tqdm(tools, desc="rrt labels", unit="config")]
        return [{"config": c, **{f"{name}_{k}": getattr(lab, k) if k != "q_cl"
                                 else float(lab.q_cl)
                                 for name, lab in [("grid", g), ("rrt", r)]
                                 for k in ("q_cl", "in_cage", "complete_cage", "tolerance")}}
                for c, g, r in zip(sample, grid, rrt, strict=True)]

    def _fastest(
        self, obj: NamedObject, cage: CageSet, rows: NDArray[np.float64], test: str, o: int,
        seed: int,
    ) -> dict[str, Any]:
        """The ``fastest`` quickest escapes by ``test`` among the complete cages (else among the
        lowest-Q_cl tenth of the configurations), re-run with snapshots, and their figure."""
        times = column(rows, f"escape_s_{test}")
        pool = np.flatnonzero(cage.q_cl <= 0)
        if pool.size == 0 or not np.any(times[pool] < self.params.t_max):
            pool = np.argsort(cage.q_cl, kind="stable")[: max(1, len(cage.q_cl) // 10)]
        candidates = [(times[c, t], int(c), t) for c in pool for t in range(times.shape[1])
                      if times[c, t] < self.params.t_max]
        chosen = sorted(candidates)[: self.fastest]
        trials, records = [], []
        for _, c, t in chosen:
            rec = shake_trial(obj.disks, cage.tools[c], self.params,
                              np.random.default_rng([seed, o, c, t]), snapshots=True)
            records.append(rec)
            trials.append({"config": c, "trial": t, "q_cl": float(cage.q_cl[c]),
                           "escape_s": rec.escape_s, "penetration": rec.penetration,
                           "relative_penetration": rec.relative_penetration,
                           "deepest_s": rec.scenes["deepest"].t,
                           "same_as_recorded": bool(rec.escape_s[test] == times[c, t])})
        figure = fastest_figure(obj, test, trials, records) if records else None
        return {"trials": trials, "figure": figure}


def _half(scenes: list[tuple[Disks, Disks]], least: float = 24.0) -> float:
    """Half side of a square view centred at the origin holding all disks of ``scenes``."""
    extent = max(float(np.max(np.abs(d[:, :2]) + d[:, 2:3])) for pair in scenes for d in pair)
    return max(least, extent + 1.0)


def fastest_figure(
    obj: NamedObject, test: str, trials: list[dict[str, Any]], records: list[TrialRecord]
) -> plt.Figure:
    """One row per trial, in the tools' frame: the start with the path of the centre of mass up
    to the escape (by ``test``), the scene at the hull escape, at the separation, and at the
    deepest overlap (object disks overlapping a tool in red)."""
    keys = [("start", "start"), ("hull", "hull escape"), ("separated", "separated"),
            ("deepest", "deepest overlap")]
    fig, axes = plt.subplots(len(records), len(keys), figsize=(2.2 * len(keys),
                                                                2.3 * len(records)),
                             squeeze=False)
    for k, (info, rec) in enumerate(zip(trials, records, strict=True)):
        frames = {key: rec.scenes[key].in_tools_frame() for key, _ in keys if key in rec.scenes}
        half = _half(list(frames.values()))
        for j, (key, label) in enumerate(keys):
            ax = axes[k, j]
            if key not in frames:
                draw_scene(ax, np.zeros((0, 3)), None, title=f"{label}: never", half=half)
                continue
            obj_disks, tool_disks = frames[key]
            scene = rec.scenes[key]
            title = f"{label} t={scene.t:.2f}s"
            if j == 0:
                title = (f"config {info['config']} (Q_cl={info['q_cl']:.2f}) trial "
                         f"{info['trial']}")
            draw_scene(ax, obj_disks, tool_disks, polygon=obj.polygon if j == 0 else None,
                       title=title, half=half)
            if j == 0 and rec.path is not None:
                _draw_path(ax, rec.path, rec.escape_s[test], TEST_COLOURS[test])
            if key == "deepest":
                _mark_overlaps(ax, obj_disks, tool_disks)
                ax.set_xlabel(f"depth {info['penetration']['separated']:.2f} "
                              f"(rel. {info['relative_penetration']['separated']:.2f})",
                              fontsize=6)
    fig.suptitle(f"{obj.name}: fastest escapes by the {test} test", fontsize=8)
    return fig


def _draw_path(ax: Axes, path: NDArray[np.float64], t_end: float, colour: str) -> None:
    """The centre of mass's path ``(T, 3)`` rows ``(t, x, y)`` (tools' frame) up to ``t_end``
    (s), its end marked."""
    part = path[path[:, 0] <= t_end + 1e-9]
    ax.plot(part[:, 1], part[:, 2], color=colour, lw=0.6)
    ax.plot(part[-1, 1], part[-1, 2], marker="x", color=colour, ms=3)


def _mark_overlaps(ax: Axes, obj_disks: Disks, tool_disks: Disks, least: float = 0.05) -> None:
    """Draw in red the object disks that overlap a tool disk by more than ``least`` units."""
    gap = np.hypot(obj_disks[:, None, 0] - tool_disks[None, :, 0],
                   obj_disks[:, None, 1] - tool_disks[None, :, 1])
    overlap = (obj_disks[:, None, 2] + tool_disks[None, :, 2] - gap).max(axis=1)
    if np.any(overlap > least):
        draw_disks(ax, obj_disks[overlap > least], "#d62728", alpha=0.9)


def check_figure(
    objects: list[NamedObject], cages: list[CageSet], rows: list[NDArray[np.float64]],
    results: dict[str, dict[str, Any]], knob_rows: list[NDArray[np.float64]] | None,
    t_max: float,
) -> plt.Figure:
    """One row per object: mean escape time against Q_cl by the hull and the separated test
    (complete cages red, configurations starting outside the hull hollow); the deepest overlap
    of the complete cages' trials, escaped or not, against the overlap an escape needs; rrt
    against grid Q_cl; with a knob, the separated test under it."""
    n_cols = 5 if knob_rows is None else 6
    fig, axes = plt.subplots(len(objects), n_cols, figsize=(2.6 * n_cols, 2.6 * len(objects)),
                             squeeze=False)
    for k, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
        res = results[obj.name]
        inside = np.array(res["per_config"]["starts_inside"])
        complete = cage.q_cl <= 0
        panels = [("hull", rows[k], inside, res["tests"]["hull"]),
                  ("separated", rows[k], np.ones_like(inside), res["tests"]["separated_all"])]
        if knob_rows is not None:
            panels.append(("separated", knob_rows[k], np.ones_like(inside),
                           res["knob"]["tests"]["separated_all"]))
        for j, (test, r, shown, stats) in enumerate(panels):
            ax = axes[k, j if j < 2 else 5]
            mean = column(r, f"escape_s_{test}").mean(axis=1) / t_max
            for mask, face in [(shown & inside, None), (shown & ~inside, "none")]:
                colours = np.where(complete[mask], "#d62728", TEST_COLOURS["hull"])
                ax.scatter(cage.q_cl[mask], mean[mask], s=8, c=colours if face is None else "none",
                           edgecolors=colours, linewidths=0.6)
            lo_hi = stats["pearson_q_cl_ci95"]
            rr = stats["pearson_q_cl"]
            text = "n/a" if rr is None else f"r = {rr:.2f}" + (
                "" if lo_hi is None else f" [{lo_hi[0]:.2f}, {lo_hi[1]:.2f}]")
            label = {0: "hull test", 1: "separated test"}.get(j, "separated, knob")
            ax.set_title(f"{obj.name}, {label}\n{text}", fontsize=7)
            ax.set_xlabel("Q_cl (grid)", fontsize=6)
            ax.set_ylabel("mean escape time / t_max", fontsize=6)
            ax.set_ylim(-0.02, 1.05)
        ax = axes[k, 2]
        sub = rows[k][complete]
        depth = column(sub, "penetration_separated").ravel()
        escaped = (column(sub, "escape_s_separated") < t_max).ravel()
        bins = np.linspace(0, max(float(depth.max()) if depth.size else 1.0, 0.1), 25)
        ax.hist([depth[escaped], depth[~escaped]], bins=bins, label=["escaped", "stayed"],
                color=["#d62728", "#7f7f7f"], stacked=False)
        needed = [d["delta"] for d in res["required_penetration"]["per_complete_cage"]]
        if needed:
            ax.axvline(float(np.median(needed)), color="k", ls="--", lw=0.8,
                       label="median needed")
        ax.set_title(f"complete cages ({int(complete.sum())}): deepest overlap\n"
                     "per trial (separated test)", fontsize=7)
        ax.set_xlabel("overlap, workspace units", fontsize=6)
        ax.legend(fontsize=5)
        ax = axes[k, 3]
        per = res["required_penetration"]["per_complete_cage"]
        if per:
            ax.scatter([p["delta"] for p in per], [p["escaped_fraction_separated"] for p in per],
                       s=10, color="#d62728")
        ax.set_title("complete cages: needed overlap\nvs escaped fraction", fontsize=7)
        ax.set_xlabel("overlap that opens the cage", fontsize=6)
        ax.set_ylabel("trials separated by t_max", fontsize=6)
        ax = axes[k, 4]
        rrt = res["rrt"]["per_config"]
        if rrt:
            g = np.array([p["grid_q_cl"] for p in rrt])
            r_ = np.array([p["rrt_q_cl"] for p in rrt])
            ax.scatter(g, r_, s=10, color="#9467bd")
            top = max(float(g.max()), float(r_.max()), 0.1)
            ax.plot([0, top], [0, top], color="k", lw=0.5)
        agree = res["rrt"].get("in_cage_agreement")
        ax.set_title("rrt vs grid Q_cl" + ("" if agree is None else
                                            f"\nC_cage agreement {agree:.0%}"), fontsize=7)
        ax.set_xlabel("grid Q_cl", fontsize=6)
        ax.set_ylabel("rrt Q_cl", fontsize=6)
        for a in axes[k]:
            a.tick_params(labelsize=5)
    return fig
