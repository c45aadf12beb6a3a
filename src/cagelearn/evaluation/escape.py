"""``task=escape`` (paper Sec. 8.3, Figs. 16-17): does Q_cl predict how long the object takes to
escape randomly shaken caging tools?

For each named object (the paper's disk, clench, cone, balloon animal and hook), PC-band
configurations are sampled and labelled by the grid labeller until ``n_configs`` C_cage
configurations are found whose object centre starts inside the convex hull of the tool disk
centres (otherwise the escape test fires at once). Each is shaken ``trials`` times in pymunk
(:mod:`cagelearn.simulation`); a trial's escape time is normalised by ``t_max`` to [0, 1].

Per object: the mean and variance of the normalised escape time per configuration and the
Pearson correlation of the mean with the true Q_cl (paper: -0.46 to -0.67), with the Q_cl of
CageClearanceNN, and (a diagnostic: how far the tools stand) with the object-tool clearance.

Trials run in ``workers`` spawned processes; trial ``t`` of configuration ``c`` of object ``o``
draws its steps from ``default_rng([seed, o, c, t])``, so results do not depend on the number
of workers.
"""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray
from scipy.stats import pearsonr, spearmanr
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.scenes import NamedObject, named_objects
from cagelearn.evaluation.timing import WORST_CASE_THRESHOLD
from cagelearn.geometry import Disks
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import draw_scene
from cagelearn.sampling import sample_configurations
from cagelearn.simulation import ShakeParams, escape_times, starts_inside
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
) -> CageSet:
    """Up to ``n`` C_cage PC-band configurations of ``obj`` whose object centre starts inside the
    tools' hull, drawn ``batch`` at a time (at most ``max_samples``) and grid-labelled."""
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
            if lab.in_cage and len(tools) < n and starts_inside(obj.disks, t):
                tools.append(t)
                q_cl.append(lab.q_cl)
                eps_col.append(lab.eps_col)
    return CageSet(tools, np.array(q_cl), np.array(eps_col), sampled)


def _trials(
    job: tuple[int, int], obj: Disks, tools: list[Disks], params: ShakeParams, seed: int,
    trials: int,
) -> tuple[tuple[int, int], NDArray[np.float64]]:
    """Worker: ``trials`` escape times of configuration ``job = (object, config)``."""
    o, c = job
    return job, escape_times(obj, tools, params, [[seed, o, c, t] for t in range(trials)])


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


class EscapeTask:
    """Random-shaking escape times against Q_cl (module docstring).

    Args:
        objects: named shapes (``cagelearn.shapes.named_shape``).
        n_configs: C_cage configurations per object.
        trials: shaking trials per configuration (the paper's 100).
        alpha, step, t_max, substeps, damping, friction, independent: the simulation
            (:class:`cagelearn.simulation.ShakeParams`; ``alpha`` the paper's 0.05 s).
        workers: processes for the trials (spawned); 1 runs them in this process.
        sample_batch, max_samples: configurations drawn per round / at most, per object.
        use_pipeline: also correlate with the Q_cl of CageClearanceNN (needs the models).
        setting: a name for the run (``default`` or ``full``, see ``escape_full.yaml``).
    """

    def __init__(
        self, objects: list[str] | None = None, n_configs: int = 8, trials: int = 100,
        alpha: float = 0.05, step: float = 2.0, t_max: float = 10.0, substeps: int = 5,
        damping: float = 0.2, friction: float = 0.6, independent: bool = False,
        workers: int = 2, sample_batch: int = 500,
        max_samples: int = 20_000, use_pipeline: bool = True, setting: str = "default",
    ) -> None:
        self.objects = list(objects or PAPER_OBJECTS)
        for name, value in [("n_configs", n_configs), ("trials", trials), ("workers", workers),
                            ("sample_batch", sample_batch), ("max_samples", max_samples)]:
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        self.params = ShakeParams(alpha=alpha, step=step, t_max=t_max, substeps=substeps,
                                  damping=damping, friction=friction, independent=independent)
        self.n_configs, self.trials, self.workers = n_configs, trials, workers
        self.sample_batch, self.max_samples = sample_batch, max_samples
        self.use_pipeline, self.setting = use_pipeline, setting

    def run(self, context: EvalContext) -> dict[str, Any]:
        objects = named_objects(self.objects, context.seed)
        cages = [find_cages(obj, self.n_configs, np.random.default_rng([context.seed, o]),
                            self.sample_batch, self.max_samples)
                 for o, obj in enumerate(tqdm(objects, desc="finding cages", unit="object"))]
        for obj, cage in zip(objects, cages, strict=True):
            if len(cage.tools) < 2:
                raise ValueError(f"object {obj.name!r}: {len(cage.tools)} usable C_cage "
                                 f"configurations in {cage.sampled} samples; raise "
                                 "task.max_samples or choose another object")
        times = self._simulate(objects, cages, context.seed)
        q_net = self._predicted_q(context, objects, cages) if self.use_pipeline else None

        rows = {}
        for o, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
            norm = times[o] / self.params.t_max  # (configs, trials)
            mean, var = norm.mean(axis=1), norm.var(axis=1)
            r_mean = {key: pearson(mean, v) for key, v in [("q", cage.q_cl), ("eps", cage.eps_col)]}
            rows[obj.name] = {
                "configs": len(cage.tools),
                "sampled": cage.sampled,
                "q_cl_range": [float(cage.q_cl.min()), float(cage.q_cl.max())],
                "mean_escape_normalised": float(mean.mean()),
                "mean_variance_normalised": float(var.mean()),
                "escaped_fraction": float(np.mean(times[o] < self.params.t_max)),
                "pearson_q_cl": r_mean["q"],
                "pearson_q_cl_ci95": pearson_interval(mean, cage.q_cl),
                "pearson_q_cl_predicted": None if q_net is None else pearson(mean, q_net[o]),
                "pearson_eps_col": r_mean["eps"],
                "spearman_mean_variance": None if np.ptp(mean) == 0 or np.ptp(var) == 0
                else float(spearmanr(mean, var).statistic),
                "per_config": {"q_cl": cage.q_cl.tolist(), "mean": mean.tolist(),
                               "variance": var.tolist(),
                               **({} if q_net is None else {"q_cl_predicted": q_net[o].tolist()})},
            }
            log.info("%s: r(Q_cl) %s, r(predicted Q_cl) %s over %d configurations", obj.name,
                     rows[obj.name]["pearson_q_cl"], rows[obj.name]["pearson_q_cl_predicted"],
                     len(cage.tools))
        save_figure(escape_figure(objects, cages, rows), context.out_dir / FIGURE_FILE)
        rs = [r["pearson_q_cl"] for r in rows.values() if r["pearson_q_cl"] is not None]
        return {
            "setting": self.setting,
            "trials": self.trials,
            "t_max_s": self.params.t_max,
            "alpha_s": self.params.alpha,
            "objects": rows,
            "mean_pearson_q_cl": float(np.mean(rs)) if rs else None,
            "figure": FIGURE_FILE,
        }

    def _simulate(
        self, objects: list[NamedObject], cages: list[CageSet], seed: int
    ) -> list[NDArray[np.float64]]:
        """Escape times ``(configs, trials)`` per object, over ``workers`` processes."""
        times = [np.zeros((len(c.tools), self.trials)) for c in cages]
        jobs = [((o, c), objects[o].disks, tools)
                for o, cage in enumerate(cages) for c, tools in enumerate(cage.tools)]
        bar = tqdm(total=len(jobs), desc="shaking", unit="config")
        if self.workers == 1:
            done = (_trials(j, d, t, self.params, seed, self.trials) for j, d, t in jobs)
            for (o, c), result in done:
                times[o][c] = result
                bar.update()
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(self.workers, mp_context=context) as pool:
                futures = [pool.submit(_trials, j, d, t, self.params, seed, self.trials)
                           for j, d, t in jobs]
                for future in as_completed(futures):
                    (o, c), result = future.result()
                    times[o][c] = result
                    bar.update()
        bar.close()
        return times

    def _predicted_q(
        self, context: EvalContext, objects: list[NamedObject], cages: list[CageSet]
    ) -> list[NDArray[np.float64]]:
        """CageClearanceNN's Q_cl of every configuration (the mask network not consulted)."""
        pipe = context.pipeline()
        worst = pipe.with_threshold(WORST_CASE_THRESHOLD)
        return [worst.evaluate_batch(obj.disks, [np.concatenate(t) for t in cage.tools])[1]
                for obj, cage in zip(objects, cages, strict=True)]


def escape_figure(
    objects: list[NamedObject], cages: list[CageSet], rows: dict[str, dict[str, Any]]
) -> plt.Figure:
    """Like the paper's Fig. 17, one column per object: the object with its first configuration;
    configurations sorted by mean normalised escape time (mean blue, variance grey, Q_cl / its
    maximum orange); mean normalised escape time against Q_cl with Pearson r."""
    n = len(objects)
    fig, axes = plt.subplots(3, n, figsize=(2.1 * n, 6.0), squeeze=False)
    for k, (obj, cage) in enumerate(zip(objects, cages, strict=True)):
        row = rows[obj.name]["per_config"]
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
        ax.set_xlabel("configurations by escape time", fontsize=6)
        ax = axes[2, k]
        ax.scatter(q, mean, s=6, color=MEAN_COLOUR)
        r = rows[obj.name]["pearson_q_cl"]
        ax.set_title("n/a" if r is None else f"Pearson r = {r:.2f}", fontsize=7)
        ax.set_xlabel("Q_cl (grid labeller)", fontsize=6)
        ax.set_ylim(0, 1.05)
        if k == 0:
            axes[1, k].legend(fontsize=5, loc="upper left")
            axes[2, k].set_ylabel("mean escape time / t_max", fontsize=6)
        for a in axes[1:, k]:
            a.tick_params(labelsize=5)
    return fig
