"""``task=escape`` (paper Sec. 8.3, Figs. 16-17): does Q_cl predict how long the object takes to
escape randomly shaken caging tools?

For each named object (the paper's disk, clench, cone, balloon animal and hook), PC-band
configurations are sampled and labelled by the grid labeller until ``n_configs`` C_cage
configurations are found whose object centre starts inside the convex hull of the tool disk
centres (otherwise the escape test fires at once). Each is shaken ``trials`` times (Box2D)
(:mod:`cagelearn.simulation`); a trial's escape time is normalised by ``t_max`` to [0, 1].

Per object: the mean and variance of the normalised escape time per configuration and the
Pearson correlation of the mean with the true Q_cl (paper: -0.46 to -0.67), with the Q_cl of
CageClearanceNN, and (a diagnostic: how far the tools stand) with the object-tool clearance.

Trials run in ``workers`` spawned processes; trial ``t`` of configuration ``c`` of object ``o``
draws its steps from ``default_rng([seed, o, c, t])``, so results do not depend on the number
of workers.
"""

from __future__ import annotations

import functools
import logging
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray
from scipy.stats import norm, pearsonr, spearmanr
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.resume import TrialStore, job_key
from cagelearn.evaluation.scenes import NamedObject, named_objects
from cagelearn.evaluation.timing import WORST_CASE_THRESHOLD
from cagelearn.geometry import Disks
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import draw_scene
from cagelearn.sampling import sample_configurations
from cagelearn.simulation import ESCAPE_TESTS, ShakeParams, shake_trial, starts_inside
from cagelearn.tools import default_tool_kinds, tool_disks_per_tool

log = logging.getLogger(__name__)

FIGURE_FILE = "escape.png"
PAPER_OBJECTS = ("disk", "clench", "cone", "balloon_animal", "hook")
MEAN_COLOUR, VAR_COLOUR, Q_COLOUR = "#1f77b4", "#9a9a9a", "#ff7f0e"  # as in the paper's Fig. 17


@dataclass(frozen=True, eq=False)
class CageSet:
    """C_cage configurations of one object: ``tools[c]`` holds one ``(n_k, 3)`` disk array per
    tool; ``q_cl`` and ``eps_col`` ``(C,)`` the grid labeller's Q_cl and object-tool clearance;
    ``sampled``: configurations drawn."""

    tools: list[list[Disks]]
    q_cl: NDArray[np.float64]
    eps_col: NDArray[np.float64]
    sampled: int


def find_cages(
    obj: NamedObject, n: int, rng: np.random.Generator, batch: int, max_samples: int,
    require_inside: bool = True,
) -> CageSet:
    """Up to ``n`` C_cage PC-band configurations of ``obj`` whose object centre starts inside the
    tools' hull (any C_cage configuration if not ``require_inside``), drawn ``batch`` at a time
    (at most ``max_samples``) and grid-labelled."""
    kinds = default_tool_kinds()
    tools: list[list[Disks]] = []
    q_cl: list[float] = []
    eps_col: list[float] = []
    sampled = 0
    while len(tools) < n and sampled < max_samples:
        configs = sample_configurations(obj.disks, batch, mode="band", kinds=kinds, rng=rng,
                                        a_e=obj.a_e)
        sampled += batch
        per_tool = [tool_disks_per_tool(kinds, configs.kind_ids[k],
                                        configs.poses[k].astype(np.float64))
                    for k in range(len(configs))]
        labels = label_batch(obj.disks, [np.concatenate(t) for t in per_tool])
        for t, lab in zip(per_tool, labels, strict=True):
            if lab.in_cage and len(tools) < n and (not require_inside
                                                   or starts_inside(obj.disks, t)):
                tools.append(t)
                q_cl.append(lab.q_cl)
                eps_col.append(lab.eps_col)
    return CageSet(tools, np.array(q_cl), np.array(eps_col), sampled)


def _trials(
    job: tuple[int, int], obj: Disks, tools: list[Disks], params: ShakeParams, seed: int,
    trials: int, tests: Sequence[str] = ("hull",),
) -> tuple[tuple[int, int], NDArray[np.float64]]:
    """Worker: ``(trials, len(tests) + 1)``: per trial of configuration ``job = (object,
    config)`` its escape time (s) under each escape test of ``tests``, then its deepest
    object-tool overlap relative to the smaller radius (trial ``t`` seeded by
    ``[seed, object, config, t]``)."""
    o, c = job
    records = [shake_trial(obj, tools, params, np.random.default_rng([seed, o, c, t]), tests)
               for t in range(trials)]
    return job, np.array([[r.escape_s[test] for test in tests] + [r.deepest_relative]
                          for r in records])


def pearson(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Pearson correlation (None for fewer than 3 values or a constant one)."""
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(pearsonr(a, b).statistic)


def pearson_interval(a: NDArray[np.float64], b: NDArray[np.float64],
                     confidence: float = 0.95) -> list[float] | None:
    """The Fisher-z ``confidence`` interval ``[low, high]`` of the Pearson correlation of ``a``
    and ``b`` (None where :func:`pearson` is None or for fewer than 4 values)."""
    if a.size < 4 or pearson(a, b) is None:
        return None
    interval = pearsonr(a, b).confidence_interval(confidence)
    return [float(interval.low), float(interval.high)]


def partial_pearson(a: NDArray[np.float64], b: NDArray[np.float64], z: NDArray[np.float64],
                    confidence: float = 0.95) -> dict[str, Any] | None:
    """The partial correlation of ``a`` and ``b`` given ``z`` (all ``(n,)``) with its Fisher-z
    ``confidence`` interval (``n - 4`` degrees of freedom); None where a correlation is
    undefined or ``n < 5``."""
    r_ab, r_az, r_bz = pearson(a, b), pearson(a, z), pearson(b, z)
    if a.size < 5 or None in (r_ab, r_az, r_bz) or max(abs(r_az), abs(r_bz)) >= 1:
        return None
    r = (r_ab - r_az * r_bz) / np.sqrt((1 - r_az ** 2) * (1 - r_bz ** 2))
    r = float(np.clip(r, -1 + 1e-12, 1 - 1e-12))
    half = norm.ppf(0.5 + confidence / 2) / np.sqrt(a.size - 4)
    return {"r": r, "ci95": [float(np.tanh(np.arctanh(r) - half)),
                             float(np.tanh(np.arctanh(r) + half))]}


def binned_pearson(a: NDArray[np.float64], b: NDArray[np.float64], z: NDArray[np.float64],
                   bins: int = 3) -> list[dict[str, Any]]:
    """Pearson r of ``a`` and ``b`` within each of ``bins`` quantile bins of ``z``: rows
    ``{"z_range", "n", "r", "ci95"}``."""
    edges = np.quantile(z, np.linspace(0, 1, bins + 1))
    which = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, bins - 1)
    return [{"z_range": [float(edges[k]), float(edges[k + 1])], "n": int(np.sum(which == k)),
             "r": pearson(a[which == k], b[which == k]),
             "ci95": pearson_interval(a[which == k], b[which == k])} for k in range(bins)]


def formation_radii(tools: Sequence[Sequence[Disks]]) -> NDArray[np.float64]:
    """Per configuration, the radius of the tools' bounding circle about their mean disk centre
    (units): the size of the formation, which the escape tests' travel depends on."""
    out = []
    for parts in tools:
        disks = np.concatenate(parts)
        centre = disks[:, :2].mean(axis=0)
        out.append(float(np.max(np.hypot(*(disks[:, :2] - centre).T) + disks[:, 2])))
    return np.array(out)


def overlap_stats(overlap: NDArray[np.float64], tolerance: float) -> dict[str, Any]:
    """The simulation's error over trials: ``overlap`` holds each trial's deepest object-tool
    overlap relative to the smaller radius; max, p99, median and the trials above
    ``tolerance`` (flagged, never hidden)."""
    flat = overlap.reshape(-1)
    return {"max": float(flat.max()), "p99": float(np.percentile(flat, 99)),
            "median": float(np.median(flat)), "tolerance": tolerance,
            "trials_over_tolerance": int(np.sum(flat > tolerance)), "trials": int(flat.size)}


class EscapeTask:
    """Random-shaking escape times against Q_cl (module docstring).

    Args:
        objects: named shapes (``cagelearn.shapes.named_shape``).
        n_configs: C_cage configurations per object.
        trials: shaking trials per configuration (the paper's 100).
        alpha, step, t_max, substeps, damping, friction, independent: the simulation
            (:class:`cagelearn.simulation.ShakeParams`; ``alpha`` the paper's 0.05 s).
        escape_tests: the escape tests watching every trial (:data:`ESCAPE_TESTS`: ``"hull"``,
            the paper's, and the stricter ``"separated"``); the first is the one the top-level
            results and the figure's middle rows use, each has its results in ``by_test``.
        require_inside: keep only configurations whose object centre starts inside the tools'
            hull (the hull test needs it: it would fire at once otherwise).
        workers: processes for the trials (spawned); 1 runs them in this process.
        sample_batch, max_samples: configurations drawn per round / at most, per object.
        use_pipeline: also correlate with the Q_cl of CageClearanceNN (needs the models).
        setting: a name for the run (``default`` or ``full``, see ``escape_full.yaml``).
        resume_dir: keep each configuration's trials there as they finish (a rerun with the
            same directory skips them: a long run survives a kill); None: keep nothing.
    """

    def __init__(
        self, objects: list[str] | None = None, n_configs: int = 8, trials: int = 100,
        alpha: float = 0.05, step: float = 2.0, t_max: float = 10.0, substeps: int | None = None,
        damping: float = 0.2, friction: float = 0.6, independent: bool = False,
        engine: str = "box2d", workers: int = 2, sample_batch: int = 500,
        max_samples: int = 20_000, use_pipeline: bool = True, setting: str = "default",
        escape_tests: Sequence[str] = ("hull",), require_inside: bool = True,
        resume_dir: str | None = None,
    ) -> None:
        self.objects = list(objects or PAPER_OBJECTS)
        for name, value in [("n_configs", n_configs), ("trials", trials), ("workers", workers),
                            ("sample_batch", sample_batch), ("max_samples", max_samples)]:
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        self.params = ShakeParams(alpha=alpha, step=step, t_max=t_max, substeps=substeps,
                                  damping=damping, friction=friction, independent=independent,
                                  engine=engine)
        self.tests = tuple(escape_tests)
        if not self.tests or set(self.tests) - set(ESCAPE_TESTS):
            raise ValueError(f"escape_tests must be a non-empty list of {ESCAPE_TESTS}, got "
                             f"{list(escape_tests)!r}")
        if "hull" in self.tests and not require_inside:
            raise ValueError("escape_tests includes 'hull', which needs require_inside: true "
                             "(a configuration starting outside the hull escapes at once)")
        self.require_inside = bool(require_inside)
        self.n_configs, self.trials, self.workers = n_configs, trials, workers
        self.sample_batch, self.max_samples = sample_batch, max_samples
        self.use_pipeline, self.setting = use_pipeline, setting
        self.resume_dir = resume_dir

    def _objects_and_cages(self, seed: int) -> tuple[list[NamedObject], list[CageSet]]:
        """The named objects and their C_cage configurations (object ``o`` drawn from
        ``default_rng([seed, o])``); ``ValueError`` for an object with fewer than 2."""
        objects = named_objects(self.objects, seed)
        cages = [find_cages(obj, self.n_configs, np.random.default_rng([seed, o]),
                            self.sample_batch, self.max_samples, self.require_inside)
                 for o, obj in enumerate(tqdm(objects, desc="finding cages", unit="object"))]
        for obj, cage in zip(objects, cages, strict=True):
            if len(cage.tools) < 2:
                raise ValueError(f"object {obj.name!r}: {len(cage.tools)} usable C_cage "
                                 f"configurations in {cage.sampled} samples; raise "
                                 "task.max_samples or choose another object")
        return objects, cages

    def run(self, context: EvalContext) -> dict[str, Any]:
        objects, cages = self._objects_and_cages(context.seed)
        worker = functools.partial(_trials, tests=self.tests)
        results = self._simulate(objects, cages, context.seed, worker=worker)  # (C, trials, T+1)
        q_net = self._predicted_q(context, objects, cages) if self.use_pipeline else None

        rows = {}
        for o, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
            times, overlap = results[o][:, :, :-1], results[o][:, :, -1]
            radius = formation_radii(cage.tools)
            by_test = {test: self._test_stats(times[:, :, k], cage, radius,
                                              None if q_net is None else q_net[o])
                       for k, test in enumerate(self.tests)}
            rows[obj.name] = {
                "configs": len(cage.tools),
                "sampled": cage.sampled,
                "q_cl_range": [float(cage.q_cl.min()), float(cage.q_cl.max())],
                "complete_cages": int(np.sum(cage.q_cl == 0)),
                "overlap": overlap_stats(overlap, self.params.overlap_tolerance),
                **by_test[self.tests[0]],
                **({"by_test": by_test} if len(self.tests) > 1 else {}),
            }
            log.info("%s over %d configurations (deepest overlap %.3f of the smaller radius): "
                     "%s", obj.name, len(cage.tools), rows[obj.name]["overlap"]["max"],
                     ", ".join(f"{test}: r(Q_cl) {row['pearson_q_cl']}"
                               for test, row in by_test.items()))
        save_figure(escape_figure(objects, cages, rows, self.tests),
                    context.out_dir / FIGURE_FILE)
        rs = [r["pearson_q_cl"] for r in rows.values() if r["pearson_q_cl"] is not None]
        return {
            "setting": self.setting,
            "trials": self.trials,
            "t_max_s": self.params.t_max,
            "alpha_s": self.params.alpha,
            "step": self.params.step,
            "engine": self.params.engine,
            "overlap_tolerance": self.params.overlap_tolerance,
            "escape_tests": list(self.tests),
            "require_inside": self.require_inside,
            "objects": rows,
            "mean_pearson_q_cl": float(np.mean(rs)) if rs else None,
            "figure": FIGURE_FILE,
        }

    def _test_stats(self, times: NDArray[np.float64], cage: CageSet,
                    radius: NDArray[np.float64], q_net: NDArray[np.float64] | None
                    ) -> dict[str, Any]:
        """The statistics of one escape test's times ``(configs, trials)`` (s): normalised mean
        and variance, escape fractions (all, complete cages), Pearson r of the mean escape time
        with Q_cl (its Fisher-z interval), with CageClearanceNN's Q_cl ``q_net`` ``(configs,)``
        and with the clearance; the hold rate (trials not escaped by ``t_max``) and its r with
        Q_cl; both controlled for the formation radius ``radius`` ``(configs,)`` (partial r,
        and r within its terciles); the per-configuration values."""
        normalised = times / self.params.t_max
        mean, var = normalised.mean(axis=1), normalised.var(axis=1)
        held = np.mean(times >= self.params.t_max, axis=1)
        complete = cage.q_cl == 0
        return {
            "mean_escape_normalised": float(mean.mean()),
            "mean_variance_normalised": float(var.mean()),
            "escaped_fraction": float(np.mean(times < self.params.t_max)),
            "complete_cages_escaped_fraction": (float(np.mean(times[complete]
                                                              < self.params.t_max))
                                                if complete.any() else None),
            "pearson_q_cl": pearson(mean, cage.q_cl),
            "pearson_q_cl_ci95": pearson_interval(mean, cage.q_cl),
            "partial_q_cl_given_radius": partial_pearson(mean, cage.q_cl, radius),
            "pearson_q_cl_by_radius": binned_pearson(mean, cage.q_cl, radius),
            "pearson_q_cl_predicted": None if q_net is None else pearson(mean, q_net),
            "pearson_eps_col": pearson(mean, cage.eps_col),
            "pearson_radius": pearson(mean, radius),
            "mean_hold_rate": float(held.mean()),
            "complete_cages_hold_rate": float(held[complete].mean()) if complete.any() else None,
            "hold_rate_pearson_q_cl": pearson(held, cage.q_cl),
            "hold_rate_pearson_q_cl_ci95": pearson_interval(held, cage.q_cl),
            "hold_rate_partial_q_cl_given_radius": partial_pearson(held, cage.q_cl, radius),
            "spearman_mean_variance": None if np.ptp(mean) == 0 or np.ptp(var) == 0
            else float(spearmanr(mean, var).statistic),
            "per_config": {"q_cl": cage.q_cl.tolist(), "mean": mean.tolist(),
                           "variance": var.tolist(), "hold_rate": held.tolist(),
                           "formation_radius": radius.tolist(),
                           **({} if q_net is None else {"q_cl_predicted": q_net.tolist()})},
        }

    def _simulate(
        self, objects: list[NamedObject], cages: list[CageSet], seed: int,
        worker: Callable[..., tuple[tuple[int, int], NDArray[np.float64]]] = _trials,
        params: ShakeParams | None = None,
    ) -> list[NDArray[np.float64]]:
        """Per object, one ``worker(job, object_disks, tools, params, seed, trials)`` result per
        configuration stacked, over ``workers`` processes: with the default :func:`_trials`,
        ``(configs, trials, tests + 1)`` escape times (s) and deepest overlaps. ``worker`` must
        be a module-level function (spawned processes import it); ``params`` default
        ``self.params``. With ``resume_dir``, each configuration's result is kept there as it
        finishes, and a rerun skips those already kept."""
        params = self.params if params is None else params
        store = None if self.resume_dir is None else TrialStore(Path(self.resume_dir))
        results: dict[tuple[int, int], NDArray[np.float64]] = {}
        keys: dict[tuple[int, int], str] = {}
        jobs = []
        for o, cage in enumerate(cages):
            for c, tools in enumerate(cage.tools):
                keys[o, c] = job_key(objects[o].disks, tools, params, seed, (o, c),
                                     self.trials, worker)
                kept = None if store is None else store.get(keys[o, c])
                if kept is None:
                    jobs.append(((o, c), objects[o].disks, tools))
                else:
                    results[o, c] = kept
        if store is not None and results:
            log.info("resuming: %d of %d configurations already shaken in %s", len(results),
                     len(keys), self.resume_dir)
        bar = tqdm(total=len(jobs), desc="shaking", unit="config")

        def keep(job: tuple[int, int], result: NDArray[np.float64]) -> None:
            results[job] = result
            if store is not None:
                store.put(keys[job], result)
            bar.update()

        if self.workers == 1:
            for j, d, t in jobs:
                keep(*worker(j, d, t, params, seed, self.trials))
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(self.workers, mp_context=context) as pool:
                futures = [pool.submit(worker, j, d, t, params, seed, self.trials)
                           for j, d, t in jobs]
                for future in as_completed(futures):
                    keep(*future.result())
        bar.close()
        return [np.stack([results[o, c] for c in range(len(cage.tools))]) if cage.tools
                else np.zeros((0, self.trials, len(self.tests) + 1))
                for o, cage in enumerate(cages)]

    def _predicted_q(
        self, context: EvalContext, objects: list[NamedObject], cages: list[CageSet]
    ) -> list[NDArray[np.float64]]:
        """CageClearanceNN's Q_cl of every configuration (the mask network not consulted)."""
        pipe = context.pipeline()
        worst = pipe.with_threshold(WORST_CASE_THRESHOLD)
        return [worst.evaluate_batch(obj.disks, [np.concatenate(t) for t in cage.tools])[1]
                for obj, cage in zip(objects, cages, strict=True)]


def escape_figure(
    objects: list[NamedObject], cages: list[CageSet], rows: dict[str, dict[str, Any]],
    tests: Sequence[str] = ("hull",),
) -> plt.Figure:
    """Like the paper's Fig. 17, one column per object: the object with its first configuration;
    configurations sorted by mean normalised escape time under the first test (mean blue,
    variance grey, Q_cl / its maximum orange); then per escape test, mean normalised escape time
    against Q_cl with Pearson r and its 95 % interval."""
    n = len(objects)
    fig, axes = plt.subplots(2 + len(tests), n, figsize=(2.1 * n, 2.0 * (2 + len(tests))),
                             squeeze=False)
    for k, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
        by_test = rows[obj.name].get("by_test", {tests[0]: rows[obj.name]})
        row = by_test[tests[0]]["per_config"]
        mean, var, q = (np.array(row[key]) for key in ("mean", "variance", "q_cl"))
        draw_scene(axes[0, k], obj.disks, np.concatenate(cage.tools[0]), polygon=obj.polygon,
                   title=obj.name, half=24.0)
        order = np.argsort(mean)
        x = np.arange(len(order))
        ax = axes[1, k]
        ax.bar(x, var[order], color=VAR_COLOUR, width=1.0, label="variance")
        ax.plot(x, mean[order], color=MEAN_COLOUR, lw=1, label="mean escape time")
        ax.plot(x, q[order] / max(q.max(), 1e-9), color=Q_COLOUR, lw=0.8, label="Q_cl / max")
        ax.set_ylim(0, 1.05)
        ax.set_xlabel(f"configurations by escape time ({tests[0]})", fontsize=6)
        for j, test in enumerate(tests):
            ax = axes[2 + j, k]
            stats = by_test[test]
            ax.scatter(q, stats["per_config"]["mean"], s=6, color=MEAN_COLOUR)
            r, ci = stats["pearson_q_cl"], stats["pearson_q_cl_ci95"]
            ax.set_title("n/a" if r is None else f"{test}: r = {r:.2f}" + (
                "" if ci is None else f" [{ci[0]:.2f}, {ci[1]:.2f}]"), fontsize=7)
            ax.set_xlabel("Q_cl (grid labeller)", fontsize=6)
            ax.set_ylim(0, 1.05)
            if k == 0:
                ax.set_ylabel(f"mean escape time / t_max\n({test} test)", fontsize=6)
        if k == 0:
            axes[1, k].legend(fontsize=5, loc="upper left")
        for a in axes[1:, k]:
            a.tick_params(labelsize=5)
    fig.tight_layout()
    return fig
