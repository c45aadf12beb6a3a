"""Search, then verify: partial cages for any object (docs/planning.md).

1. **Candidates**: PC-band configurations sampled around the query itself, and (given known
   objects) the best cages of the closest known objects transferred onto it, as they are and
   rescaled to its size. Every candidate obeys the sampler's rules.
2. **Screen**: the grid labeller at a coarse grid (``screen="coarse"``) or the networks
   (``screen="networks"``, needs a pipeline) score every candidate.
3. **Verify**: the best-screened candidates are labelled at the full resolution; only these
   labels are ever shown, as each proposal's certificate.
4. **Refine**: the best verified cages are perturbed (one tool moved per child, steps shrinking
   each round), screened and verified; the search stops when a round does not improve the best,
   when the best is a complete cage (Q_cl = 0 cannot be lowered), or when the budget is spent.
5. **Robustness**: each proposal is re-labelled under seeded perturbations of the object pose.

Proposals are the verified cages only, best first: in C_cage, lowest Q_cl, largest margin
``eps_col - Q_cl`` (or, with ``rank_by="robust"``, the most robust first), the best of each
lineage (a seed and its refinements) before the runners-up of any lineage. The budget is counted
in candidates and labeller calls, so the same seed gives the same proposals on any machine;
``time_limit_s`` may stop the search earlier, and the result then says so.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.acquisition.known import KnownSet
from cagelearn.caging.grid import DEFAULT_CELLS_PER_RADIUS
from cagelearn.caging.labels import CageLabel
from cagelearn.geometry import WORKSPACE_HALF, Disks, as_disks, bounding_radius
from cagelearn.pipeline import CagePipeline
from cagelearn.planning.candidates import (
    CandidatePool,
    TransferSource,
    perturbed,
    valid_configurations,
)
from cagelearn.planning.labelling import SCREEN_CELLS_PER_RADIUS, ThreadedLabeller, passes_screen
from cagelearn.planning.result import (
    Certificate,
    NetworkScore,
    PlanResult,
    PlanStats,
    Proposal,
    Provenance,
    UnverifiedCandidate,
    quality_key,
    robust_key,
)
from cagelearn.planning.robustness import (
    DEFAULT_POSES,
    DEFAULT_SHIFT,
    DEFAULT_TURN_DEG,
    object_poses,
    robustness,
)
from cagelearn.sampling import MAX_TOOLS, band_limits, sample_configurations
from cagelearn.tools import ToolKind, default_tool_kinds

SCREENS = ("coarse", "networks")
RANKINGS = ("quality", "robust")
N_UNVERIFIED_SHOWN = 5
"""Best screened candidates listed (as unverified) when no cage was verified."""


@dataclass(frozen=True)
class PlanBudget:
    """How much the planner may do, in counts (so that a seed fixes the result).

    Attributes:
        n_samples: PC-band configurations sampled around the query.
        transfer_objects: closest known objects whose cages are transferred (needs ``known``).
        transfer_cages: best cages taken from each of them.
        n_verify: best-screened candidates verified at full resolution.
        refine_rounds: most refinement rounds.
        refine_parents: best verified cages perturbed each round.
        refine_children: perturbations per parent and round.
        refine_verify: best-screened children verified each round.
        refine_shift: first round's step per axis of a moved tool (units), halved every round.
        refine_turn_deg: first round's turn of a moved tool (degrees), halved every round.
        max_label_calls: a hard cap on all labeller calls (screen, verify, robustness); None:
            no cap beyond the counts above.
    """

    n_samples: int = 2000
    transfer_objects: int = 5
    transfer_cages: int = 10
    n_verify: int = 24
    refine_rounds: int = 3
    refine_parents: int = 4
    refine_children: int = 16
    refine_verify: int = 8
    refine_shift: float = 1.0
    refine_turn_deg: float = 10.0
    max_label_calls: int | None = None

    def __post_init__(self) -> None:
        for name in ("n_samples", "transfer_objects", "transfer_cages", "refine_rounds"):
            _check_count(name, getattr(self, name), minimum=0)
        for name in ("n_verify", "refine_parents", "refine_children", "refine_verify"):
            _check_count(name, getattr(self, name), minimum=1)
        for name in ("refine_shift", "refine_turn_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise ValueError(f"budget {name} must be a number > 0, got {value!r}")
        if self.max_label_calls is not None:
            _check_count("max_label_calls", self.max_label_calls, minimum=1)


def _check_count(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"budget {name} must be an integer >= {minimum}, got {value!r}")


class _Stop(Exception):
    """The label cap or the time limit ends the search (``reason`` says which)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class _Search:
    """The state of one planning run (the stages of the module docstring)."""

    def __init__(self, obj: Disks, kinds: Sequence[ToolKind], budget: PlanBudget,
                 options: Mapping[str, Any], screen: str, pipeline: CagePipeline | None,
                 n_threads: int | None, time_limit_s: float | None) -> None:
        self.obj, self.kinds, self.budget = obj, tuple(kinds), budget
        self.screen, self.pipeline = screen, pipeline
        self.pool = CandidatePool.empty()
        self.start = time.perf_counter()
        self.time_limit_s = time_limit_s
        self.stats = PlanStats()
        cells = float(options.get("cells_per_radius", DEFAULT_CELLS_PER_RADIUS))
        self.full = ThreadedLabeller(obj, cells, options.get("n_theta"), n_threads)
        self.coarse = (ThreadedLabeller(obj, min(SCREEN_CELLS_PER_RADIUS, cells), None, n_threads)
                       if screen == "coarse" else None)
        self.screen_score: dict[int, tuple[float, float]] = {}  # index -> sort key (low first)
        self.screen_info: dict[int, dict[str, float | str]] = {}
        self.network: dict[int, NetworkScore] = {}
        self.certificates: dict[int, Certificate] = {}

    def close(self) -> None:
        self.full.close()
        if self.coarse is not None:
            self.coarse.close()

    # --- accounting -------------------------------------------------------------------------
    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def check_time(self) -> None:
        if self.time_limit_s is not None and self.elapsed() > self.time_limit_s:
            raise _Stop("time_limit")

    def label_allowance(self, wanted: int) -> int:
        """How many of ``wanted`` labeller calls the cap still allows (``_Stop`` at none)."""
        cap = self.budget.max_label_calls
        if cap is None:
            return wanted
        left = cap - self.stats.n_label_calls
        if left <= 0:
            raise _Stop("label_cap")
        return min(wanted, left)

    def labels(self, labeller: ThreadedLabeller, tools: Sequence[Disks]) -> list[CageLabel]:
        """Labels in batches, checking the time limit between them; counts every call."""
        out: list[CageLabel] = []
        batch = 64
        for start in range(0, len(tools), batch):
            self.check_time()
            out += labeller.labels(tools[start : start + batch])
            self.stats.n_label_calls += len(tools[start : start + batch])
        return out

    # --- stages -----------------------------------------------------------------------------
    def add(self, configs, provenance) -> NDArray[np.int64]:
        keep = valid_configurations(self.obj, self.kinds, configs)
        provenance = [p for p, k in zip(provenance, keep, strict=True) if k]
        return self.pool.add(configs.subset(np.flatnonzero(keep)), provenance)

    def score(self, indices: NDArray[np.int64]) -> None:
        """Screen ``indices``: coarse labels or network predictions."""
        if len(indices) == 0:
            return
        tools = [self.pool.tool_disks(i, self.kinds) for i in indices]
        if self.screen == "networks":
            p_cage, q_cl = self.pipeline.evaluate_batch(self.obj, tools)
            self.stats.n_network_scored += len(indices)
            for i, p, q in zip(indices, p_cage, q_cl, strict=True):
                self.network[int(i)] = NetworkScore(float(p), float(q))
                caged = p >= self.pipeline.threshold
                self.screen_score[int(i)] = (float(q) if caged else np.inf, -float(p))
                self.screen_info[int(i)] = {"by": "networks", "p_cage": float(p),
                                            "q_cl": float(q)}
        else:
            n = self.label_allowance(len(indices))
            indices = indices[:n]
            for i, lab in zip(indices, self.labels(self.coarse, tools[:n]), strict=True):
                passed = passes_screen(lab)
                self.screen_info[int(i)] = {"by": "coarse", "q_cl": lab.q_cl,
                                            "eps_col": lab.eps_col, "passed": float(passed)}
                if passed:
                    self.screen_score[int(i)] = (lab.q_cl, -(lab.eps_col - lab.q_cl))
        self.stats.n_screened += len(indices)

    def screened_best(self, indices: NDArray[np.int64], n: int) -> list[int]:
        """Up to ``n`` of ``indices`` that passed the screen, best-screened first."""
        ranked = [int(i) for i in indices if int(i) in self.screen_score]
        ranked.sort(key=lambda i: (*self.screen_score[i], i))
        return ranked[:n]

    def verify(self, indices: Sequence[int]) -> None:
        """Full-resolution certificates for ``indices`` (not yet verified)."""
        todo = [i for i in indices if i not in self.certificates]
        if not todo:
            return
        todo = todo[: self.label_allowance(len(todo))]
        tools = [self.pool.tool_disks(i, self.kinds) for i in todo]
        for start in range(0, len(todo), 8):
            part = todo[start : start + 8]
            labels = self.labels(self.full, tools[start : start + 8])
            for i, lab in zip(part, labels, strict=True):
                self.certificates[i] = self.full.certificate(lab)
                if lab.in_cage and self.stats.seconds_to_first_cage is None:
                    self.stats.seconds_to_first_cage = self.elapsed()
            self.stats.n_verified += len(part)

    def caged(self) -> list[int]:
        """The verified candidates in C_cage, best first."""
        found = [i for i, c in self.certificates.items() if c.in_cage]
        return sorted(found, key=lambda i: (quality_key(self.certificates[i]), i))

    def root(self, index: int) -> int:
        """The sampled or transferred candidate that ``index`` was refined from (or itself)."""
        while self.pool.provenance[index].parent is not None:
            index = self.pool.provenance[index].parent
        return index

    def diverse(self, ranked: list[int]) -> list[int]:
        """``ranked`` with the best of each lineage (refinements of one seed) first, the rest
        after them, each part in the given order: the top 1 stays the best, and near-copies of
        one cage do not crowd out other cages."""
        seen: set[int] = set()
        heads = []
        for i in ranked:
            if self.root(i) not in seen:
                seen.add(self.root(i))
                heads.append(i)
        chosen = set(heads)
        return heads + [i for i in ranked if i not in chosen]

    def refine(self, rng: np.random.Generator) -> None:
        """Refinement rounds (module docstring, stage 4)."""
        b = self.budget
        for round_no in range(1, b.refine_rounds + 1):
            parents = self.caged()[: b.refine_parents]
            if not parents or self.certificates[parents[0]].complete_cage:
                self.stats.converged = bool(parents)  # nothing is better than a complete cage
                return
            best_before = quality_key(self.certificates[parents[0]])
            shrink = 0.5 ** (round_no - 1)
            children = []
            for parent in parents:
                configs = perturbed(self.pool.configs.subset([parent]), b.refine_children,
                                    b.refine_shift * shrink,
                                    np.radians(b.refine_turn_deg) * shrink, rng)
                source = self.pool.provenance[parent]
                prov = Provenance("refined", source_object=source.source_object,
                                  parent=parent, round=round_no)
                children.append(self.add(configs, [prov] * len(configs)))
            new = np.concatenate(children)
            self.stats.n_refined += len(new)
            self.score(new)
            self.verify(self.screened_best(new, b.refine_verify))
            self.stats.refine_rounds = round_no
            best = self.caged()[0]
            if not quality_key(self.certificates[best]) < best_before:
                self.stats.converged = True
                return


def plan_cages(
    object_disks: ArrayLike,
    *,
    tool_kinds: Sequence[ToolKind] | None = None,
    n_tools: Sequence[int] = (3, 4),
    n_proposals: int = 10,
    budget: PlanBudget | None = None,
    seed: int = 0,
    pipeline: CagePipeline | None = None,
    known: TransferSource | KnownSet | None = None,
    a_e: float = 0.0,
    labeller_options: Mapping[str, Any] | None = None,
    screen: str = "coarse",
    rank_by: str = "quality",
    robustness_poses: int = DEFAULT_POSES,
    max_shift: float = DEFAULT_SHIFT,
    max_turn_deg: float = DEFAULT_TURN_DEG,
    n_threads: int | None = None,
    time_limit_s: float | None = None,
) -> PlanResult:
    """Verified partial cages for the object ``object_disks`` (``(N, 3)``, workspace units, at
    its identity pose); see the module docstring.

    Args:
        tool_kinds: the kinds tools may be (default: the paper's disk, short and long bar).
        n_tools: the numbers of tools a cage may have.
        n_proposals: most proposals returned.
        budget: the search's counts (default :class:`PlanBudget`).
        seed: every random draw derives from it.
        pipeline: the networks; with ``screen="networks"`` they choose what is verified, and
            each proposal carries their prediction.
        known: known objects (or a prepared :class:`TransferSource`) whose cages seed the search.
        a_e: the object's approximation error (widens the grasping band, paper Def. 4).
        labeller_options: the verifying grid (``cells_per_radius``, ``n_theta``), e.g. a
            dataset's ``labeller_options``.
        screen: ``"coarse"`` or ``"networks"``.
        rank_by: ``"quality"`` or ``"robust"`` (fraction in C_cage under perturbation first).
        robustness_poses: perturbed object poses per proposal (0: no robustness figure).
        max_shift, max_turn_deg: the perturbation's bounds (units per axis, degrees).
        n_threads: labeller threads (default: the usable cores; results do not depend on it).
        time_limit_s: optional wall-clock cap; the result's ``stats.stopped_by`` says if it hit.

    Raises ``ValueError`` naming a bad argument (unknown screen or ranking, bad counts, tools
    that cannot fit, an object too large for the workspace).
    """
    obj = as_disks(object_disks, "object_disks")
    kinds = tuple(default_tool_kinds() if tool_kinds is None else tool_kinds)
    budget = PlanBudget() if budget is None else budget
    _check_arguments(obj, kinds, n_tools, n_proposals, screen, rank_by, pipeline,
                     robustness_poses, seed, a_e)
    options = dict(labeller_options or {})
    source = TransferSource(known) if isinstance(known, KnownSet) else known
    search = _Search(obj, kinds, budget, options, screen, pipeline, n_threads, time_limit_s)
    try:
        return _run(search, source, n_tools, n_proposals, seed, a_e, rank_by,
                    robustness_poses, max_shift, np.radians(max_turn_deg))
    finally:
        search.close()


def _run(search: _Search, source: TransferSource | None, n_tools: Sequence[int],
         n_proposals: int, seed: int, a_e: float, rank_by: str, robustness_poses: int,
         max_shift: float, max_turn: float) -> PlanResult:
    b, stats, seconds = search.budget, search.stats, search.stats.seconds
    try:
        mark = search.elapsed()
        if b.n_samples:
            configs = sample_configurations(search.obj, b.n_samples, mode="band",
                                            kinds=search.kinds, rng=np.random.default_rng(
                                                [seed, 0]), a_e=a_e, n_tools=n_tools)
            stats.n_sampled = len(search.add(configs, [Provenance("sampled")] * len(configs)))
        if source is not None and b.transfer_objects and b.transfer_cages:
            configs, prov = source.candidates(search.obj, search.kinds, b.transfer_objects,
                                              b.transfer_cages)
            allowed = np.isin(configs.n_tools, np.asarray(n_tools))
            configs = configs.subset(np.flatnonzero(allowed))
            prov = [p for p, k in zip(prov, allowed, strict=True) if k]
            stats.n_transferred = len(search.add(configs, prov))
        seconds["candidates"] = search.elapsed() - mark
        mark = search.elapsed()
        everything = np.arange(len(search.pool), dtype=np.int64)
        search.score(everything)
        seconds["screen"] = search.elapsed() - mark
        mark = search.elapsed()
        search.verify(search.screened_best(everything, b.n_verify))
        seconds["verify"] = search.elapsed() - mark
        mark = search.elapsed()
        search.refine(np.random.default_rng([seed, 1]))
        seconds["refine"] = search.elapsed() - mark
        if search.stats.converged:
            stats.stopped_by = "converged"
    except _Stop as stop:
        stats.stopped_by = stop.reason
    stats.n_candidates = len(search.pool)
    mark = search.elapsed()
    proposals = _proposals(search, n_proposals, seed, rank_by, robustness_poses, max_shift,
                           max_turn)
    seconds["robustness"] = search.elapsed() - mark
    seconds["total"] = search.elapsed()
    if rank_by == "robust" and proposals:
        stats.seconds_to_top1 = seconds["total"]
    stats.n_robustness_labels = sum(p.robustness.n_poses for p in proposals
                                    if p.robustness is not None)
    reason, unverified = None, []
    if not proposals:
        reason = _no_cage_reason(search)
        unverified = _unverified(search)
    resolution = {
        "cells_per_radius": search.full.cells_per_radius,
        "step": search.full.grid.resolution.step,
        "n_theta": float(search.full.grid.resolution.n_theta),
        "tolerance": search.full.grid.resolution.tolerance,
        "screen_cells_per_radius": (search.coarse.cells_per_radius if search.coarse is not None
                                    else float("nan")),
    }
    return PlanResult(proposals, unverified, reason, rank_by, search.screen, resolution, seed,
                      stats)


def _proposals(search: _Search, n_proposals: int, seed: int, rank_by: str,
               robustness_poses: int, max_shift: float, max_turn: float) -> list[Proposal]:
    """The verified cages, best first, with robustness and network predictions."""
    chosen = search.diverse(search.caged())[:n_proposals]
    if search.pipeline is not None:
        missing = [i for i in chosen if i not in search.network]
        if missing:
            tools = [search.pool.tool_disks(i, search.kinds) for i in missing]
            p_cage, q_cl = search.pipeline.evaluate_batch(search.obj, tools)
            search.stats.n_network_scored += len(missing)
            for i, p, q in zip(missing, p_cage, q_cl, strict=True):
                search.network[i] = NetworkScore(float(p), float(q))
    poses = object_poses(robustness_poses, max_shift, max_turn, np.random.default_rng([seed, 2]))
    proposals = []
    for index in chosen:
        tools = search.pool.tool_disks(index, search.kinds)
        figure = None
        cap = search.budget.max_label_calls
        if robustness_poses and (cap is None
                                 or search.stats.n_label_calls + robustness_poses <= cap):
            figure = robustness(search.full, tools, poses, max_shift, max_turn)
            search.stats.n_label_calls += robustness_poses
        elif robustness_poses:
            search.stats.stopped_by = "label_cap"
        if not proposals and rank_by == "quality":
            search.stats.seconds_to_top1 = search.elapsed()
        ids = search.pool.configs.kind_ids[index]
        present = ids >= 0
        proposals.append(Proposal(
            rank=len(proposals) + 1, candidate=index,
            tool_kinds=[search.kinds[k].name for k in ids[present]],
            tool_poses=search.pool.configs.poses[index][present].astype(np.float64),
            tool_disks=tools, certificate=search.certificates[index], robustness=figure,
            network=search.network.get(index), provenance=search.pool.provenance[index]))
    if rank_by == "robust":
        proposals.sort(key=lambda p: (robust_key(p), p.candidate))
        proposals = [Proposal(**{**p.__dict__, "rank": r + 1}) for r, p in enumerate(proposals)]
    return proposals


def _no_cage_reason(search: _Search) -> str:
    stats = search.stats
    if len(search.pool) == 0:
        return "no candidate could be made (no valid sampled or transferred configuration)"
    if not search.screen_score:
        return (f"none of the {stats.n_screened} screened candidates may be a cage "
                f"(screen: {search.screen})")
    return (f"none of the {stats.n_verified} verified candidates is in C_cage "
            f"(stopped by {stats.stopped_by})")


def _unverified(search: _Search) -> list[UnverifiedCandidate]:
    ranked = sorted(search.screen_score, key=lambda i: (*search.screen_score[i], i))
    out = []
    for i in ranked[:N_UNVERIFIED_SHOWN]:
        ids = search.pool.configs.kind_ids[i]
        out.append(UnverifiedCandidate(
            candidate=i, tool_kinds=[search.kinds[k].name for k in ids[ids >= 0]],
            tool_poses=search.pool.configs.poses[i][ids >= 0].astype(np.float64),
            tool_disks=search.pool.tool_disks(i, search.kinds), screen=search.screen_info[i],
            certificate=search.certificates.get(i), provenance=search.pool.provenance[i]))
    return out


def _check_arguments(obj: Disks, kinds: Sequence[ToolKind], n_tools: Sequence[int],
                     n_proposals: int, screen: str, rank_by: str,
                     pipeline: CagePipeline | None, robustness_poses: int, seed: int,
                     a_e: float) -> None:
    if screen not in SCREENS:
        raise ValueError(f"screen must be one of {SCREENS}, got {screen!r}")
    if screen == "networks" and pipeline is None:
        raise ValueError("screen='networks' needs a pipeline (the trained networks)")
    if rank_by not in RANKINGS:
        raise ValueError(f"rank_by must be one of {RANKINGS}, got {rank_by!r}")
    if not kinds or not all(isinstance(k, ToolKind) for k in kinds):
        raise ValueError(f"tool_kinds must be a non-empty sequence of ToolKind, got {kinds!r}")
    counts = list(n_tools)
    if not counts or any(isinstance(c, bool) or not isinstance(c, int | np.integer)
                         or not 1 <= c <= MAX_TOOLS for c in counts):
        raise ValueError(f"n_tools must list integers in 1..{MAX_TOOLS}, got {n_tools!r}")
    for name, value, minimum in (("n_proposals", n_proposals, 1),
                                 ("robustness_poses", robustness_poses, 0), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    dis_min, _ = band_limits(a_e, max(k.diameter for k in kinds))
    reach = np.concatenate([obj[:, 0] + obj[:, 2], obj[:, 1] + obj[:, 2],
                            obj[:, 2] - obj[:, 0], obj[:, 2] - obj[:, 1]]).reshape(4, -1)
    room = WORKSPACE_HALF - reach.max(axis=1)  # free space beyond the object on each side
    if room.min() < 0 or room.max() < dis_min + max(k.diameter for k in kinds):
        raise ValueError(
            f"the object (circumradius {bounding_radius(obj):.2f} units about the origin) does "
            f"not leave room for tools in the workspace [-{WORKSPACE_HALF:g}, "
            f"{WORKSPACE_HALF:g}]^2: scale it down or centre it")
