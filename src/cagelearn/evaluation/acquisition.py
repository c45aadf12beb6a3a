"""``python eval.py task=acquisition``: cage acquisition for novel objects (Table 2, Fig. 18),
with network re-ranking, or for a photo (``query=PATH``, Fig. 21). See docs/acquisition.md."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from cagelearn.acquisition.bootstrap import (
    BOOTSTRAP_STREAM,
    CONFIDENCE,
    DEFAULT_RESAMPLES,
    paired_table,
    resample_indices,
    table_intervals,
)
from cagelearn.acquisition.known import Cages, KnownSet, known_set
from cagelearn.acquisition.queries import QueryObject, novel_queries
from cagelearn.acquisition.rerank import ORDERS, rerank
from cagelearn.acquisition.retrieval import (
    METRICS,
    Metric,
    Retrieval,
    closest,
    make_metric,
    random_retrieval,
)
from cagelearn.acquisition.scoring import (
    RATIO_COLUMNS,
    QueryScores,
    acquired_cages,
    per_query,
    score_ranked,
    score_retrieval,
    summarize,
)
from cagelearn.acquisition.tables import (
    column_digits,
    write_paired,
    write_per_query,
    write_table2,
)
from cagelearn.acquisition.transfer import CageOutcome, collision_free, judge, tool_disk_list
from cagelearn.acquisition.views import DEFAULT_ROTATIONS, QueryViews, query_views
from cagelearn.data.store import DatasetStore
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.proposals import (
    proposals_figure,
    query_header,
    write_json_atomically,
    write_plan,
)
from cagelearn.planning import PlanBudget, PlanResult, TransferSource, plan_cages
from cagelearn.planning.holding import (
    DEFAULT_HOLD_BUDGET,
    DEFAULT_HOLD_TOP,
    DEFAULT_HOLD_TRIALS,
    HOLD_PARAMS,
)
from cagelearn.planning.inputs import ObjectQuery, read_query
from cagelearn.plotting.raster import write_png
from cagelearn.sampling import MAX_TOOLS
from cagelearn.tools import ToolKind

if TYPE_CHECKING:  # torch, Lightning and matplotlib load only where the networks or figures are
    from cagelearn.acquisition.figures import Fig18Row
    from cagelearn.pipeline import CagePipeline

log = logging.getLogger(__name__)

RERANK_ROW = "rerank_{}"
"""Table 2's rows of the network re-ranking, one per candidate order."""

PLANNER_ROW = "planner"
"""Table 2's row of the cage planner (search around the query, then verify)."""

PROPOSERS = ("planner", "retrieval")
"""What proposes cages for a ``query`` file: the planner, or the paper's retrieval alone."""

def load_metrics(names: Sequence[str], known: KnownSet, vae: str | Path, device: str
                 ) -> dict[str, Metric | None]:
    """The metrics called ``names`` over ``known`` (``"random"`` maps to None); the VAE's
    encoder is loaded from the model reference ``vae`` (``"pretrained"``, a checkpoint or a run
    dir) only if ``"vae"`` is asked for."""
    unknown = [n for n in names if n not in METRICS]
    if unknown or not names:
        raise ValueError(f"metrics must be a non-empty list of {METRICS}, got {list(names)}")
    encoder = None
    if "vae" in names:
        from cagelearn.checkpoints import load_encoder

        encoder = load_encoder(vae, device=device)
    return {n: None if n == "random" else make_metric(n, known, encoder) for n in names}


def labeller_options(store: DatasetStore) -> dict[str, Any]:
    """The grid labeller's options the dataset was labelled with (the query's ground truth
    uses the same resolution)."""
    params = store.manifest.params
    return dict(params.get("labeller_options", {})) if params.get("method") == "grid" else {}


def retrieve(metric: Metric | None, views: QueryViews, n_known: int, k: int,
             rng: np.random.Generator) -> Retrieval:
    """The ``k`` closest known objects by ``metric`` (None: the random baseline)."""
    if metric is None:
        return random_retrieval(n_known, views.angles, k, rng)
    return closest(metric.distances(views), views.angles, k)


def pick_figure_queries(queries: Sequence[QueryObject], families: Sequence[str], n: int = 3
                        ) -> list[int]:
    """Positions of up to ``n`` queries: the first of each family in ``families``, then the
    first queries not yet picked."""
    picked: list[int] = []
    for family in families:
        hit = next((i for i, q in enumerate(queries) if q.family == family and i not in picked),
                   None)
        if hit is not None and len(picked) < n:
            picked.append(hit)
    picked += [i for i in range(len(queries)) if i not in picked][: n - len(picked)]
    return picked


class AcquisitionTask:
    """Table 2 (retrieval by each metric, and re-ranking) over novel objects, or proposals for
    a photo.

    Args:
        n_queries: novel objects (default: the dataset's ``query_split``; more are topped up
            with fresh library shapes, ``500`` for the paper's setting).
        metrics: rows of Table 2 among ``vae``, ``hausdorff``, ``hamming``, ``random``.
        vae: the VAE checkpoint or ``train.py`` run dir (needed for ``vae``).
        rerank: the network re-ranking's candidate orders (``clearance``, ``retrieval``; see
            :mod:`cagelearn.acquisition.rerank`), one row each (needs ``models.mask`` and
            ``models.clearance``); empty: none. The first also orders a photo's proposals.
        rerank_metric: the retrieval whose objects the re-ranking candidates (and the
            planner's transferred cages) come from.
        rerank_objects, rerank_cages: candidates = the best ``rerank_cages`` partial cages of
            each of the ``rerank_objects`` closest objects.
        threshold: the mask network's C_cage threshold in the re-ranking (None: the calibrated
            network's, chosen on val).
        top_objects, top_cages: Table 2's top 5 objects and 5 cages per object.
        n_rotations: rotations each query is compared in.
        known_split, query_split: the dataset splits of the known and the novel objects.
        figure_families: Fig. 18 shows the first query of each of these families.
        query: a photo or mask (PNG/JPG), a mesh (STL/OBJ/PLY), a polygon or disks (JSON/NPY)
            (:func:`~cagelearn.planning.inputs.read_query`): propose cages for it instead of
            Table 2.
        photo_metric: the retrieval used for a photo.
        n_proposals: proposals written for a photo (best first).
        photo_cages: with ``proposer=retrieval``, a query's candidates: the best
            ``photo_cages`` partial cages of each of the ``rerank_objects`` closest objects.
        proposer: what proposes cages for ``query``: ``planner`` (search and verify,
            :mod:`cagelearn.planning`) or ``retrieval`` (the paper's transfer, re-ranked by the
            networks when ``rerank`` is set).
        keep_units: take a mesh, polygon or disk ``query`` in workspace units as it is (default:
            normalise it like a photo).
        planner: Table 2 gains the planner's row (its top 25 from 25 proposals).
        budget: the planner's :class:`~cagelearn.planning.PlanBudget` fields.
        screen: the planner's screen, ``coarse`` (labeller) or ``networks``.
        rank_by: the planner's order, ``robust`` (default) or ``quality``.
        robustness_poses: perturbed object poses per planner proposal.
        tool_kinds: names of the tool kinds the planner may use (default: the dataset's).
        n_tools: the numbers of tools a planned cage may have.
        time_limit_s: the planner's optional wall-clock cap per object.
        n_resamples: bootstrap resamples of the novel queries for Table 2's intervals.
        confidence: the intervals' level (percentile bootstrap).
        compare: Table 2's columns whose paired differences between every two rows are
            bootstrapped (``acquisition_table2_paired``); empty: none.
    """

    def __init__(
        self,
        n_queries: int | None = None,
        metrics: Sequence[str] = METRICS,
        vae: str = "pretrained",
        rerank: Sequence[str] = ("retrieval", "clearance"),
        rerank_metric: str = "hamming",
        rerank_objects: int = 5,
        rerank_cages: int = 1,
        threshold: float | None = None,
        top_objects: int = 5,
        top_cages: int = 5,
        n_rotations: int = DEFAULT_ROTATIONS,
        known_split: str = "train",
        query_split: str = "test",
        figure_families: Sequence[str] = ("washer", "key", "hook"),
        query: str | None = None,
        photo_metric: str = "vae",
        n_proposals: int = 10,
        photo_cages: int = 20,
        proposer: str = "planner",
        keep_units: bool = False,
        planner: bool = True,
        budget: dict[str, Any] | None = None,
        screen: str = "coarse",
        rank_by: str = "robust",
        robustness_poses: int = 8,
        tool_kinds: Sequence[str] | None = None,
        n_tools: Sequence[int] = (3, 4),
        time_limit_s: float | None = None,
        hold_trials: int = DEFAULT_HOLD_TRIALS,
        hold_top: int = DEFAULT_HOLD_TOP,
        hold_budget: int | None = DEFAULT_HOLD_BUDGET,
        n_resamples: int = DEFAULT_RESAMPLES,
        confidence: float = CONFIDENCE,
        compare: Sequence[str] = ("cage_top1", "qcl_top1"),
    ) -> None:
        for name, value in (("rerank_metric", rerank_metric), ("photo_metric", photo_metric)):
            if value not in METRICS[:3]:
                raise ValueError(f"{name} must be one of {METRICS[:3]}, got {value!r}")
        for name, value in (("rerank_objects", rerank_objects), ("rerank_cages", rerank_cages),
                            ("top_objects", top_objects), ("top_cages", top_cages),
                            ("n_proposals", n_proposals), ("photo_cages", photo_cages)):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        self.n_queries = n_queries
        self.metrics = list(metrics)
        self.vae = vae
        bad = [o for o in rerank if o not in ORDERS]
        if bad:
            raise ValueError(f"rerank must list orders among {ORDERS}, got {list(rerank)}")
        self.rerank = list(rerank)
        self.rerank_metric = rerank_metric
        self.rerank_objects = rerank_objects
        self.rerank_cages = rerank_cages
        self.threshold = threshold
        self.top_objects = top_objects
        self.top_cages = top_cages
        self.n_rotations = n_rotations
        self.known_split = known_split
        self.query_split = query_split
        self.figure_families = list(figure_families)
        self.query = query
        self.photo_metric = photo_metric
        self.n_proposals = n_proposals
        self.photo_cages = photo_cages
        if proposer not in PROPOSERS:
            raise ValueError(f"proposer must be one of {PROPOSERS}, got {proposer!r}")
        self.proposer = proposer
        self.keep_units = bool(keep_units)
        self.planner = bool(planner)
        fields = set(PlanBudget.__dataclass_fields__)
        unknown = sorted(set(budget or {}) - fields)
        if unknown:
            raise ValueError(f"unknown budget field(s) {unknown}; PlanBudget has {sorted(fields)}")
        self.budget = PlanBudget(**dict(budget or {}))
        self.planner_options = {"screen": screen, "rank_by": rank_by,
                                "robustness_poses": robustness_poses, "n_tools": tuple(n_tools),
                                "time_limit_s": time_limit_s}
        self.tool_kinds = None if tool_kinds is None else list(tool_kinds)
        if not (isinstance(hold_trials, int) and hold_trials >= 0):
            raise ValueError(f"hold_trials must be an integer >= 0, got {hold_trials!r}")
        self.hold = {"hold_trials": hold_trials, "hold_top": hold_top,
                     "hold_budget": hold_budget}
        if not (isinstance(n_resamples, int) and n_resamples >= 1):
            raise ValueError(f"n_resamples must be an integer >= 1, got {n_resamples!r}")
        if not 0 < confidence < 1:
            raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
        bad = [c for c in compare if c not in RATIO_COLUMNS]
        if bad:
            raise ValueError(f"compare must list columns among {RATIO_COLUMNS}, got {bad}")
        self.n_resamples = n_resamples
        self.confidence = float(confidence)
        self.compare = list(compare)

    @property
    def uses_torch(self) -> bool:
        """False for a ``query`` planned with the coarse screen and a non-VAE transfer metric:
        no network runs, so ``eval.py`` never imports torch (the fast command line)."""
        return not (self.query is not None and self.proposer == "planner"
                    and self.planner_options["screen"] == "coarse"
                    and self.rerank_metric != "vae")

    def _kinds(self, known: KnownSet) -> tuple[ToolKind, ...]:
        """The planner's tool kinds: ``tool_kinds`` by name among the dataset's."""
        if self.tool_kinds is None:
            return known.tool_kinds
        by_name = {k.name: k for k in known.tool_kinds}
        unknown = [n for n in self.tool_kinds if n not in by_name]
        if unknown or not self.tool_kinds:
            raise ValueError(f"unknown tool kind(s) {unknown or self.tool_kinds}; the dataset "
                             f"has {sorted(by_name)}")
        return tuple(by_name[n] for n in self.tool_kinds)

    def _plan(self, disks: np.ndarray, a_e: float, n_proposals: int, seed: int,
              source: TransferSource, kinds: Sequence[ToolKind], options: dict[str, Any],
              pipeline: CagePipeline | None = None, robust_top: int | None = None,
              hold: dict[str, int | None] | None = None) -> PlanResult:
        """The planner's result for one object with this task's settings (``hold``: shake the
        proposals, ``hold_trials``, ``hold_top`` and ``hold_budget``)."""
        return plan_cages(disks, tool_kinds=kinds, n_proposals=n_proposals, budget=self.budget,
                          seed=seed, pipeline=pipeline, known=source, a_e=a_e,
                          labeller_options=options, robust_top=robust_top,
                          **self.planner_options, **(hold or {}))

    def run(self, context: EvalContext) -> dict[str, Any]:
        store = DatasetStore.open(context.data_root)
        known = known_set(store, self.known_split)
        if self.query is not None:
            return self._query(context, store, known)
        return self._table(context, store, known)

    def _table(self, context: EvalContext, store: DatasetStore, known: KnownSet
               ) -> dict[str, Any]:
        from cagelearn.acquisition.figures import Fig18Row, fig18  # matplotlib: Table 2 only
        from cagelearn.plotting.io import save_figure

        queries = novel_queries(store, self.n_queries, self.query_split)
        names = list(dict.fromkeys(self.metrics + ([self.rerank_metric] if self.rerank else [])))
        metrics = load_metrics(names, known, self.vae, context.device)
        pipeline = context.pipeline(self.threshold) if self.rerank else None
        options = labeller_options(store)
        k = min(len(known), max(self.top_objects, self.rerank_objects))
        rows = (self.metrics + [RERANK_ROW.format(order) for order in self.rerank]
                + ([PLANNER_ROW] if self.planner else []))
        source = TransferSource(known, metrics.get(self.rerank_metric) or "hamming",
                                self.n_rotations) if self.planner else None
        kinds = self._kinds(known)
        scores: dict[str, list[QueryScores]] = {row: [] for row in rows}
        plan_seconds: list[float] = []
        robust: list[float] = []  # the planner's top-1 fraction in C_cage under pose noise
        plan_pipeline = (context.pipeline(self.threshold) if self.planner
                         and self.planner_options["screen"] == "networks" else None)
        shown = set(pick_figure_queries(queries, self.figure_families))
        figure_rows: list[Fig18Row] = []
        for i, query in enumerate(tqdm(queries, desc="acquisition", unit="query")):
            views = query_views(query.disks, n_rotations=self.n_rotations)
            rng = np.random.default_rng([context.seed, i])
            found = {n: retrieve(m, views, len(known), k, rng) for n, m in metrics.items()}
            for name in self.metrics:
                scores[name].append(score_retrieval(query.disks, known, found[name], options,
                                                    self.top_objects, self.top_cages))
            for order in self.rerank:
                ranked = rerank(query.disks, known, found[self.rerank_metric], pipeline,
                                self.rerank_objects, self.rerank_cages, by=order)
                scores[RERANK_ROW.format(order)].append(score_ranked(
                    query.disks, known, ranked.cages, options, self.top_objects * self.top_cages))
            if self.planner:
                plan = self._plan(query.disks, query.a_e, self.top_objects * self.top_cages,
                                  context.seed, source, kinds, options, plan_pipeline,
                                  robust_top=1)
                plan_seconds.append(plan.stats.seconds["total"])
                scores[PLANNER_ROW].append(plan_scores(plan, known.tool_kinds,
                                                       self.top_objects * self.top_cages))
                robust.append(plan.best is not None and plan.best.robustness.fraction_in_cage)
                found[PLANNER_ROW] = NO_RETRIEVAL
            if i in shown:
                figure_rows += [Fig18Row(row, query.id, query.disks,
                                         found[row] if row in found else found[self.rerank_metric],
                                         scores[row][-1]) for row in rows]
        table = {row: summarize(scores[row]) for row in rows}
        result, files = self._bootstrap(table, scores, [q.id for q in queries], context)
        files.append(save_figure(fig18(figure_rows, known, self.top_objects),
                                 context.out_dir / "acquisition_fig18.png"))
        log.info("Table 2 (%d queries, %d known objects):\n%s", len(queries), len(known),
                 files[0].read_text())
        if result["table2_paired"]:  # files: Table 2's md, csv, then the paired md, csv
            log.info("Table 2, paired differences:\n%s", files[2].read_text())
        if self.planner:
            result["planner_vs"] = planner_vs(scores, PLANNER_ROW)
            result["planner_seconds_median"] = float(np.median(plan_seconds))
            result["planner_top1_robust_fraction_mean"] = float(np.mean(robust))
        return {
            **result,
            "table2": table,
            "n_queries": len(queries),
            "n_known": len(known),
            "queries": [q.id for q in queries],
            "files": [str(f.relative_to(context.out_dir)) for f in files],
        }

    def _bootstrap(self, table: dict[str, dict[str, float]],
                   scores: dict[str, list[QueryScores]], query_ids: list[str],
                   context: EvalContext) -> tuple[dict[str, Any], list[Path]]:
        """Table 2 with bootstrap intervals over the queries and the paired differences of
        ``compare`` (docs/acquisition.md), written beside it with the per-query sums they
        resample; their ``results.json`` entries and the files (Table 2's Markdown first)."""
        per = {row: per_query(row_scores) for row, row_scores in scores.items()}
        n = len(next(iter(scores.values())))
        seed = [context.seed, BOOTSTRAP_STREAM]
        indices = resample_indices(n, seed, self.n_resamples)
        intervals = table_intervals(per, indices, self.confidence)
        pairs = paired_table(per, self.compare, indices, self.confidence)
        level = f"{100 * self.confidence:g} %"
        note = (f"Cells: value [low, high], the {level} percentile bootstrap interval over the "
                f"{n} novel queries ({self.n_resamples} resamples, seed {seed}).")
        files = write_table2(table, context.out_dir / "acquisition_table2", intervals, note)
        if pairs:
            files += write_paired(pairs, context.out_dir / "acquisition_table2_paired", note=(
                f"Cells: a − b [low, high], the {level} paired percentile bootstrap interval "
                f"over the {n} novel queries (both rows on the same resamples); resolved: the "
                "interval excludes 0."))
        files.append(write_per_query(per, query_ids,
                                     context.out_dir / "acquisition_table2_per_query.csv"))
        result = {
            "bootstrap": {"unit": "novel query", "method": "percentile",
                          "n_resamples": self.n_resamples, "confidence": self.confidence,
                          "seed": seed, "n_queries": n},
            "table2_intervals": {row: {key: iv.as_dict() for key, iv in by_key.items()}
                                 for row, by_key in intervals.items()},
            "table2_paired": [p.as_dict(column_digits(p.column)) for p in pairs],
        }
        return result, files

    def _query(self, context: EvalContext, store: DatasetStore, known: KnownSet
               ) -> dict[str, Any]:
        """Proposals for the object in the ``query`` file (planner or retrieval)."""
        query = read_query(self.query, keep_units=self.keep_units)
        if self.proposer == "retrieval":
            return self._retrieval_proposals(context, store, known, query)
        metric = load_metrics([self.rerank_metric], known, self.vae, context.device)
        source = TransferSource(known, metric[self.rerank_metric], self.n_rotations)
        pipeline = (context.pipeline(self.threshold)
                    if self.planner_options["screen"] == "networks" else None)
        plan = self._plan(query.disks, query.a_e, self.n_proposals, context.seed, source,
                          self._kinds(known), labeller_options(store), pipeline,
                          hold=self.hold)
        settings = {**self.planner_options, **self.hold, "hold_strength": {
                        "step": HOLD_PARAMS.step, "t_max_s": HOLD_PARAMS.t_max,
                        "escape_test": HOLD_PARAMS.escape_test, "engine": HOLD_PARAMS.engine},
                    "budget": dict(self.budget.__dict__),
                    "transfer_metric": self.rerank_metric,
                    "n_tools": list(self.planner_options["n_tools"])}
        summary = write_plan(context.out_dir, query, plan, settings)
        log.info("%d verified proposals for %s (%s)", summary["n_proposals"], self.query,
                 plan.reason or f"best Q_cl {plan.best.certificate.q_cl:.3f}")
        return summary

    def _retrieval_proposals(self, context: EvalContext, store: DatasetStore, known: KnownSet,
                             query: ObjectQuery) -> dict[str, Any]:
        """The paper's proposals: retrieved cages, transferred (re-ranked by the networks when
        ``rerank`` is set), judged by the labeller but not searched for."""
        metric = load_metrics([self.photo_metric], known, self.vae, context.device)
        views = query_views(query.disks, n_rotations=self.n_rotations)
        found = retrieve(metric[self.photo_metric], views, len(known),
                         min(len(known), self.rerank_objects), np.random.default_rng(context.seed))
        if self.rerank:
            ranked = rerank(query.disks, known, found, context.pipeline(self.threshold),
                            self.rerank_objects, self.photo_cages, by=self.rerank[0])
            cages, ranks = ranked.cages, ranked.object_rank
            p_cage, q_pred = ranked.p_cage, ranked.q_cl
        else:
            cages, ranks = acquired_cages(known, found, self.rerank_objects, self.photo_cages)
            order = np.argsort(~collision_free(query.disks, known.tool_kinds, cages),
                               kind="stable")
            cages, ranks = cages.take(order), ranks[order]
            p_cage = q_pred = np.full(len(cages), np.nan)
        top = cages.take(slice(0, self.n_proposals))
        outcome = judge(query.disks, known.tool_kinds, top, **labeller_options(store))
        tools = tool_disk_list(known.tool_kinds, top)
        proposals = [
            _proposal(i, tools[i], top, outcome, known, found, int(ranks[i]), p_cage[i],
                      q_pred[i]) for i in range(len(top))
        ]
        result = {
            **query_header(query),
            "proposer": "retrieval",
            "metric": self.photo_metric,
            "order": self.rerank[0] if self.rerank else "retrieval, collision-free first",
            "retrieved": [{"id": known.ids[o], "distance": float(d),
                           "rotation_deg": float(np.degrees(a))}
                          for o, d, a in zip(found.objects, found.distances, found.angles,
                                             strict=True)],
            "proposals": proposals,
        }
        path = write_json_atomically(context.out_dir / "proposals.json", result)
        captions = [f"#{i + 1}: {outcome.verdict(i)}" for i in range(min(3, len(top)))]
        figure = write_png(proposals_figure(query, tools[:3], captions),
                           context.out_dir / "proposals.png")
        log.info("%d proposals for %s: %s, %s", len(proposals), self.query, path, figure)
        return {
            "query": str(self.query),
            "proposer": "retrieval",
            "n_proposals": len(proposals),
            "best": proposals[0] if proposals else None,
            "files": [path.name, figure.name],
        }


NO_RETRIEVAL = Retrieval(np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
"""The planner's row of Fig. 18 shows no retrieved objects."""


def plan_scores(plan: PlanResult, kinds: Sequence[ToolKind], n_top: int) -> QueryScores:
    """Table 2's measurements of the planner on one query: its proposals' certificates (the
    labeller at the dataset's resolution), padded to ``n_top`` with "no cage" (not in C_cage, no
    Q_cl) where it verified fewer cages, so its top-25 columns share the other rows' 25. The
    collision-free columns do not apply (every candidate is collision-free): NaN. The cages'
    kind ids index ``kinds`` (the known objects' kinds, which Fig. 18 draws them with)."""
    certs = [p.certificate for p in plan.proposals][:n_top]
    pad = n_top - len(certs)
    top = CageOutcome(
        np.array([c.in_cage for c in certs] + [False] * pad, dtype=bool),
        np.array([c.collision for c in certs] + [False] * pad, dtype=bool),
        np.array([c.q_cl for c in certs] + [np.nan] * pad, dtype=np.float64),
        np.array([c.eps_col for c in certs] + [np.nan] * pad, dtype=np.float64))
    kind_ids = np.full((len(certs), MAX_TOOLS), -1, dtype=np.int64)
    poses = np.zeros((len(certs), MAX_TOOLS, 3))
    index = {k.name: j for j, k in enumerate(kinds)}
    for row, p in enumerate(plan.proposals[:n_top]):
        kind_ids[row, : len(p.tool_kinds)] = [index[name] for name in p.tool_kinds]
        poses[row, : len(p.tool_kinds)] = p.tool_poses
    cages = Cages(kind_ids, poses, top.q_cl[: len(certs)], top.eps_col[: len(certs)])
    return QueryScores(cf_top1=float("nan"), cf_top5=float("nan"),
                       top1=top.take(slice(0, 1)), top25=top, cages=cages)


def planner_vs(scores: dict[str, list[QueryScores]], planner_row: str) -> dict[str, Any]:
    """For each other row: on the queries where its top-1 cage is in C_cage, how many there
    are, its median top-1 Q_cl and the planner's median top-1 Q_cl on the same queries (the
    planner's top 1 is a verified cage or, where it found none, missing: counted apart)."""
    planner = scores[planner_row]
    out: dict[str, Any] = {}
    for row, row_scores in scores.items():
        if row == planner_row:
            continue
        hits = [i for i, s in enumerate(row_scores) if bool(s.top1.in_cage[0])]
        theirs = [float(row_scores[i].top1.q_cl[0]) for i in hits]
        ours = [float(planner[i].top1.q_cl[0]) for i in hits if bool(planner[i].top1.in_cage[0])]
        out[row] = {
            "n_objects": len(hits),
            "row_median_q_cl": float(np.median(theirs)) if theirs else None,
            "planner_median_q_cl": float(np.median(ours)) if ours else None,
            "planner_missing": len(hits) - len(ours),
        }
    return out


def _proposal(i: int, tools: np.ndarray, cages: Cages, outcome, known: KnownSet,
              found: Retrieval, rank: int, p_cage: float, q_pred: float) -> dict[str, Any]:
    """One entry of ``proposals.json``."""

    def number(x: float) -> float | None:
        return None if np.isnan(x) else float(x)

    return {
        "rank": i + 1,
        "tool_disks": tools.tolist(),
        "tool_kinds": [known.tool_kinds[k].name for k in cages.kind_ids[i] if k >= 0],
        "tool_poses": cages.poses[i][cages.kind_ids[i] >= 0].tolist(),
        "source_object": known.ids[found.objects[rank]],
        "rotation_deg": float(np.degrees(found.angles[rank])),
        "source_q_cl": float(cages.q_cl[i]),
        "network": {"p_cage": number(p_cage), "q_cl": number(q_pred)},
        "labeller": {"in_cage": bool(outcome.in_cage[i]), "collision": bool(outcome.collision[i]),
                     "q_cl": float(outcome.q_cl[i]), "eps_col": float(outcome.eps_col[i])},
    }
