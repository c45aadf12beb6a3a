"""Search, then verify: partial cages for any object (docs/planning.md).

1. **Candidates**: PC-band configurations sampled around the query itself, formations with
   every tool just outside one of its ends or concavities (:mod:`.formations`), enclosures
   (four tools boxing it in at gaps of 1-3 units, room for a pose error) and (given known
   objects) the best cages of the closest known objects transferred onto it, as they are and
   rescaled to its size. Every candidate obeys the sampler's rules.
2. **Screen**: the grid labeller at a coarse grid (``screen="coarse"``) or the networks
   (``screen="networks"``, needs a pipeline) score every candidate.
3. **Verify**: the best-screened candidates (apart: formations, and the enclosures with the
   largest coarse margin) are labelled at the full resolution; only these
   labels are ever shown, as each proposal's certificate. While none is in C_cage, more
   configurations are sampled, screened and verified (``extra_sample_rounds``).
4. **Refine**: the best verified cages are perturbed (one tool moved per child: random steps,
   and steps straight away from and towards the object; steps shrinking each round), screened
   and verified; the search stops when a round does not improve the best (by Q_cl, then by
   margin) or when the budget is spent. While no cage is verified, the near misses (verified,
   collision-free, the largest margin ``eps_col - Q_cl`` first) are refined the same way, with
   steps halved each round, until one becomes a cage (at most ``rescue_rounds``). If none does,
   the best near misses are verified again on finer grids (``finer_grids``: a thin part's
   features are small against the default grid step, and a finer grid's smaller error bound
   can prove a near miss caged); the first finer grid that holds a cage becomes the verifying
   grid and refinement goes on there.
5. **Robustness**: the best verified cages are re-labelled under seeded perturbations of the
   object pose. **Gate closing:** the most robust partial cages (by quality with
   ``rank_by="quality"``) have each of their gates (two tools next to each other about the
   object) narrowed by about twice their Q_cl (:func:`~cagelearn.planning.candidates.gate_moves`),
   screened, verified and measured, round after round (``gate_rounds``): a complete cage holds
   when shaken, a partial one seldom does, and the complete cages found first are often too
   tight to survive the pose error.

Proposals are the verified cages only, best first: by default (``rank_by="robust"``) the
largest fraction of perturbed poses in C_cage (a pose in collision counts as a failure), then
the lowest worst Q_cl over them, then quality; with ``rank_by="quality"``: in C_cage, lowest
Q_cl, largest margin ``eps_col - Q_cl``. A cage whose every tool lies within ``max_shift`` of a
better one's (a near-copy from refinement) is left out.
The budget is counted in candidates and labeller calls, so the same seed gives the same
proposals on any machine; ``time_limit_s`` may stop the search earlier (it is checked between
batches of labels), and the result then says so.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.acquisition.known import KnownSet
from cagelearn.caging.grid import DEFAULT_CELLS_PER_RADIUS
from cagelearn.caging.labels import CageLabel
from cagelearn.geometry import WORKSPACE_HALF, Disks, as_disks, bounding_radius
from cagelearn.moves import perturbed, valid_configurations
from cagelearn.planning.candidates import CandidatePool, TransferSource, gate_moves, radial_moves
from cagelearn.planning.formations import enclosures, formations, object_centre
from cagelearn.planning.holding import (
    DEFAULT_HOLD_BUDGET,
    DEFAULT_HOLD_TOP,
    is_weak,
    weak_reason,
    with_hold_rates,
)
from cagelearn.planning.labelling import SCREEN_CELLS_PER_RADIUS, ThreadedLabeller, passes_screen
from cagelearn.planning.result import (
    Certificate,
    NetworkScore,
    PlanResult,
    PlanStats,
    Proposal,
    Provenance,
    Robustness,
    UnverifiedCandidate,
    quality_key,
    robust_key_of,
)
from cagelearn.planning.robustness import (
    DEFAULT_POSES,
    DEFAULT_SHIFT,
    DEFAULT_TURN_DEG,
    planner_poses,
    robustness_of_many,
    tools_seen_from,
)
from cagelearn.sampling import MAX_TOOLS, Configurations, band_limits, sample_configurations
from cagelearn.simulation.hold import check_trials
from cagelearn.tools import ToolKind, default_tool_kinds

if TYPE_CHECKING:  # the networks (torch, Lightning) load only where screen='networks' uses them
    from cagelearn.pipeline import CagePipeline

SCREENS = ("coarse", "networks")
RANKINGS = ("quality", "robust")
N_UNVERIFIED_SHOWN = 5
"""Best screened candidates listed (as unverified) when no cage was verified."""

COMPLETE_SLOTS: int = 3
"""With robust ranking, the proposals keep up to this many complete cages (the most robust);
gate closing by quality stops once this many are verified."""
GATE_MEASURED_PARTIAL: int = 2
"""Robust gate closing measures every complete cage it verifies, and this many of the best
partial ones per round (the next round's parents)."""
GATE_SHRINKS: tuple[tuple[float, float], ...] = ((2.0, 0.3), (3.0, 0.6))
"""Gate closing's gap shrinks, ``a * Q_cl + b`` units for each ``(a, b)``: inflating the tools by
Q_cl closes the gate (2 Q_cl), with some to spare for the grid's error and the object's turn."""
STAGES = ("candidates", "screen", "verify", "refine", "robustness", "hold")
"""The stages ``plan_cages(on_stage=...)`` reports as each starts, in order (some may be
skipped: ``hold`` without ``hold_trials``, the rest when a time limit or cap stops the search)."""


@dataclass(frozen=True)
class PlanBudget:
    """How much the planner may do, in counts (so that a seed fixes the result).

    Attributes:
        n_samples: PC-band configurations sampled around the query.
        n_formations: formations drawn with every tool at a feature point of the query (its
            ends and concavities, :mod:`cagelearn.planning.formations`); the invalid dropped.
        transfer_objects: closest known objects whose cages are transferred (needs ``known``).
        transfer_cages: best cages taken from each of them.
        n_verify: best-screened candidates (not formations) verified at full resolution.
        n_verify_formed: best-screened formations verified at full resolution (apart, so that
            tight formations, which screen well, do not crowd the samples out).
        n_verify_enclosed: enclosures (four tools boxing the query in,
            :func:`~cagelearn.planning.formations.enclosures`) verified at full resolution,
            those with the largest coarse margin ``eps_col - q_cl`` first (the best-screened
            with the networks' screen); with robust ranking every verified enclosure cage is
            measured under the poses. 0: no enclosures are made.
        refine_rounds: most refinement rounds.
        refine_parents: best verified cages perturbed each round.
        refine_children: perturbations per parent and round.
        refine_verify: best-screened children verified each round.
        extra_sample_rounds: while no cage is verified, sample ``n_samples`` more around the
            query (a fresh seeded stream), screen and verify them, at most this many times.
        rescue_rounds: while no cage is verified after sampling, refinement rounds around the
            near misses (verified, collision-free, the largest margin ``eps_col - q_cl``
            first: the closest to C_cage), steps halved each round, at most this many; they
            do not count towards ``refine_rounds``.
        finer_grids: while no cage is verified after the rescue rounds, the ``n_verify`` best
            near misses are verified again on finer grids, each factor multiplying the grid
            before it (the default (1.5, 2.0): 1.5x, then 3x ``cells_per_radius``); the first
            that proves a cage becomes the verifying grid
            (every proposal's certificate, its robustness and the result's ``resolution``).
        gate_rounds: rounds of gate closing (module docstring, stage 5): the ``gate_parents``
            most robust measured partial cages not yet tried (by quality with
            ``rank_by="quality"``) get their gates narrowed (:data:`GATE_SHRINKS`), the children
            are screened, the ``gate_verify`` best verified and (robust ranking) the complete
            cages among them and the :data:`GATE_MEASURED_PARTIAL` best partial ones
            measured; it stops early once a measured cage is complete under every pose
            (by quality: once :data:`COMPLETE_SLOTS` complete cages are verified) or no partial
            cage is left to try.
        gate_parents: partial cages whose gates are narrowed each round.
        gate_verify: best-screened gate-closing children verified each round.
        refine_shift: first round's step per axis of a moved tool (units), halved every round.
        refine_turn_deg: first round's turn of a moved tool (degrees), halved every round.
        robust_candidates: with ``rank_by="robust"``, how many of the best distinct verified
            cages (by quality; at least ``n_proposals``) are re-labelled under the perturbed
            poses and ranked by their worst case.
        robust_screen: with ``rank_by="robust"`` and no measured cage holding under every
            pose, how many more of the best-screened candidates are coarse-labelled under the
            perturbed poses (those that pass the screen under the most poses are verified
            first).
        robust_verify: how many of those are verified (and, if cages, measured).
        robust_rounds: with ``rank_by="robust"``, while no measured cage is a complete cage
            under every pose, refinement rounds around the ``refine_parents`` most robust
            cages that fail under some pose or leave a gap (worst Q_cl > 0; a tighter cage
            holds better when shaken): their children are screened, the ``refine_verify``
            best verified, the cages among them measured under the poses; it stops when a
            round does not improve the most robust (fraction, then worst Q_cl).
        max_label_calls: a hard cap on all labeller calls (screen, verify, robustness); None:
            no cap beyond the counts above.
    """

    n_samples: int = 2000
    n_formations: int = 500
    transfer_objects: int = 5
    transfer_cages: int = 10
    n_verify: int = 24
    n_verify_formed: int = 8
    n_verify_enclosed: int = 8
    refine_rounds: int = 3
    refine_parents: int = 4
    refine_children: int = 16
    refine_verify: int = 8
    extra_sample_rounds: int = 2
    rescue_rounds: int = 3
    finer_grids: tuple[float, ...] = (1.5, 2.0)
    gate_rounds: int = 4
    gate_parents: int = 4
    gate_verify: int = 12
    refine_shift: float = 1.0
    refine_turn_deg: float = 10.0
    robust_candidates: int = 16
    robust_screen: int = 96
    robust_verify: int = 16
    robust_rounds: int = 2
    max_label_calls: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "finer_grids", tuple(self.finer_grids))
        for factor in self.finer_grids:
            if not (isinstance(factor, int | float) and math.isfinite(factor) and factor > 1):
                raise ValueError(f"budget finer_grids must hold factors > 1, got {factor!r}")
        for name in ("n_samples", "n_formations", "transfer_objects", "transfer_cages",
                     "refine_rounds", "extra_sample_rounds", "rescue_rounds",
                     "robust_screen", "robust_rounds", "n_verify_formed", "n_verify_enclosed",
                     "gate_rounds"):
            _check_count(name, getattr(self, name), minimum=0)
        for name in ("n_verify", "refine_parents", "refine_children", "refine_verify",
                     "robust_candidates", "robust_verify", "gate_parents", "gate_verify"):
            _check_count(name, getattr(self, name), minimum=1)
        for name in ("refine_shift", "refine_turn_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise ValueError(f"budget {name} must be a number > 0, got {value!r}")
        if self.max_label_calls is not None:
            _check_count("max_label_calls", self.max_label_calls, minimum=1)


def _check_count(name: str, value: Any, minimum: int, what: str = "budget ") -> None:
    """``ValueError`` unless ``value`` is an integer ``>= minimum``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{what}{name} must be an integer >= {minimum}, got {value!r}")


class _Stop(Exception):
    """The label cap or the time limit ends the search (``reason`` says which)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class _Search:
    """The state of one planning run (the stages of the module docstring)."""

    def __init__(self, obj: Disks, kinds: Sequence[ToolKind], budget: PlanBudget,
                 options: Mapping[str, Any], screen: str, pipeline: CagePipeline | None,
                 n_threads: int | None, time_limit_s: float | None,
                 on_stage: Callable[[str], None] | None = None) -> None:
        self.obj, self.kinds, self.budget = obj, tuple(kinds), budget
        self.on_stage = on_stage
        self.screen, self.pipeline = screen, pipeline
        self.pool = CandidatePool.empty()
        self.start = time.perf_counter()
        self.time_limit_s = time_limit_s
        self.stats = PlanStats()
        cells = float(options.get("cells_per_radius", DEFAULT_CELLS_PER_RADIUS))
        self.n_threads, self.n_theta = n_threads, options.get("n_theta")
        self.full = ThreadedLabeller(obj, cells, self.n_theta, n_threads)
        self.coarse = (ThreadedLabeller(obj, min(SCREEN_CELLS_PER_RADIUS, cells), None, n_threads)
                       if screen == "coarse" else None)
        # index -> sort key, low first: coarse Q_cl, then the larger margin; networks: the
        # predicted cages by predicted Q_cl, then the rest by p_cage
        self.screen_score: dict[int, tuple[float, float]] = {}
        self.screen_info: dict[int, dict[str, float | str]] = {}
        self.network: dict[int, NetworkScore] = {}
        self.certificates: dict[int, Certificate] = {}
        self.figures: dict[int, Robustness] = {}  # index -> robustness under the poses
        self.gated: set[int] = set()  # cages whose gates were narrowed

    def close(self) -> None:
        self.full.close()
        if self.coarse is not None:
            self.coarse.close()

    # --- accounting -------------------------------------------------------------------------
    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def stage(self, name: str) -> None:
        """Tell ``on_stage`` that stage ``name`` starts (see :data:`STAGES`)."""
        if self.on_stage is not None:
            self.on_stage(name)

    def check_time(self) -> None:
        if self.time_limit_s is not None and self.elapsed() > self.time_limit_s:
            raise _Stop("time_limit")

    def label_allowance(self, wanted: int, reserve: int = 0) -> int:
        """How many of ``wanted`` search labels the cap still allows, keeping ``reserve`` for
        later stages (``_Stop`` when none is left)."""
        cap = self.budget.max_label_calls
        if cap is None:
            return wanted
        left = cap - reserve - self.stats.n_label_calls
        if left <= 0:
            raise _Stop("label_cap")
        return min(wanted, left)

    def labels(self, labeller: ThreadedLabeller, indices: Sequence[int], batch: int,
               keep: Callable[[int, CageLabel], None]) -> None:
        """Label candidates ``indices`` in batches, handing each label to ``keep`` as it comes
        and checking the time limit between batches; counts every call."""
        for start in range(0, len(indices), batch):
            self.check_time()
            part = indices[start : start + batch]
            found = labeller.labels([self.pool.tool_disks(i, self.kinds) for i in part])
            self.stats.n_label_calls += len(part)
            for i, lab in zip(part, found, strict=True):
                keep(int(i), lab)

    # --- stages -----------------------------------------------------------------------------
    def add(self, configs: Configurations, provenance: Sequence[Provenance]
            ) -> NDArray[np.int64]:
        """Pool the valid ones of ``configs``; returns their indices."""
        keep = valid_configurations(self.obj, self.kinds, configs)
        provenance = [p for p, k in zip(provenance, keep, strict=True) if k]
        return self.pool.add(configs.subset(np.flatnonzero(keep)), provenance)

    def score(self, indices: NDArray[np.int64], reserve: int) -> None:
        """Screen ``indices`` (coarse labels or network predictions), keeping ``reserve``
        labeller calls of the cap for verification."""
        if len(indices) == 0:
            return
        if self.screen == "networks":
            self.predict([int(i) for i in indices])
            self.stats.n_screened += len(indices)
            for i in indices:
                p, q = self.network[int(i)].p_cage, self.network[int(i)].q_cl
                caged = p >= self.pipeline.threshold
                self.screen_score[int(i)] = (q if caged else np.inf, -p)
                self.screen_info[int(i)] = {"by": "networks", "p_cage": p, "q_cl": q}
            return

        def keep(i: int, lab: CageLabel) -> None:
            passed = passes_screen(lab)
            self.stats.n_screened += 1
            self.screen_info[i] = {"by": "coarse", "q_cl": lab.q_cl, "eps_col": lab.eps_col,
                                   "passed": float(passed)}
            if passed:
                self.screen_score[i] = (lab.q_cl, -(lab.eps_col - lab.q_cl))

        allowed = self.label_allowance(len(indices), reserve)
        self.labels(self.coarse, [int(i) for i in indices[:allowed]], 64, keep)
        if allowed < len(indices):
            self.stats.stopped_by = "label_cap"  # verification still gets its reserve

    def sample(self, stream: Sequence[int], n_tools: Sequence[int], a_e: float
               ) -> NDArray[np.int64]:
        """Pool ``budget.n_samples`` PC-band configurations drawn from the seeded ``stream``;
        returns their indices."""
        configs = sample_configurations(self.obj, self.budget.n_samples, mode="band",
                                        kinds=self.kinds, rng=np.random.default_rng(stream),
                                        a_e=a_e, n_tools=n_tools)
        added = self.add(configs, [Provenance("sampled")] * len(configs))
        self.stats.n_sampled += len(added)
        return added

    def form(self, stream: Sequence[int], n_tools: Sequence[int]) -> NDArray[np.int64]:
        """Pool ``budget.n_formations`` feature formations (the valid ones) drawn from the
        seeded ``stream``; returns their indices."""
        configs = formations(self.obj, self.kinds, self.budget.n_formations,
                             np.random.default_rng(stream), n_tools)
        added = self.add(configs, [Provenance("formed")] * len(configs))
        self.stats.n_formed += len(added)
        return added

    def enclose(self, n_tools: Sequence[int]) -> NDArray[np.int64]:
        """Pool the valid enclosures of the query; returns their indices."""
        configs = enclosures(self.obj, self.kinds, n_tools)
        added = self.add(configs, [Provenance("enclosed")] * len(configs))
        self.stats.n_enclosed += len(added)
        return added

    def widest(self, indices: NDArray[np.int64], n: int) -> list[int]:
        """Up to ``n`` of ``indices`` that passed the screen, the largest coarse margin
        ``eps_col - q_cl`` first (the room a pose error has); best-screened first with the
        networks' screen, which gives no margin."""
        if self.coarse is None:
            return self.screened_best(indices, n)
        ranked = [int(i) for i in indices if int(i) in self.screen_score]
        ranked.sort(key=lambda i: (self.screen_score[i][1], i))
        return ranked[:n]

    def predict(self, indices: Sequence[int]) -> None:
        """The pipeline's predictions for those of ``indices`` it has not scored yet."""
        missing = [i for i in indices if i not in self.network]
        if not missing:
            return
        tools = [self.pool.tool_disks(i, self.kinds) for i in missing]
        p_cage, q_cl = self.pipeline.evaluate_batch(self.obj, tools)
        self.stats.n_network_scored += len(missing)
        for i, p, q in zip(missing, p_cage, q_cl, strict=True):
            self.network[i] = NetworkScore(float(p), float(q))

    def screened_best(self, indices: NDArray[np.int64], n: int) -> list[int]:
        """Up to ``n`` of ``indices`` that passed the screen, best-screened first."""
        ranked = [int(i) for i in indices if int(i) in self.screen_score]
        ranked.sort(key=lambda i: (*self.screen_score[i], i))
        return ranked[:n]

    def verify(self, indices: Sequence[int]) -> None:
        """Full-resolution certificates for those of ``indices`` not yet verified."""
        todo = [i for i in indices if i not in self.certificates]
        if not todo:
            return

        def keep(i: int, lab: CageLabel) -> None:
            self.certificates[i] = self.full.certificate(lab)
            self.stats.n_verified += 1
            if lab.in_cage and self.stats.seconds_to_first_cage is None:
                self.stats.seconds_to_first_cage = self.elapsed()

        allowed = self.label_allowance(len(todo))
        self.labels(self.full, todo[:allowed], 8, keep)
        if allowed < len(todo):
            self.stats.stopped_by = "label_cap"

    def verify_finer(self, factor: float) -> bool:
        """The ``budget.n_verify`` best near misses verified again on a grid ``factor`` times
        finer than the current verifying grid, which it replaces; whether a cage is among
        them."""
        misses = self.near_misses()[: self.budget.n_verify]
        if not misses:
            return False
        cells = self.full.cells_per_radius * factor
        n_theta = None if self.n_theta is None else round(self.n_theta * factor)
        self.full.close()
        self.full = ThreadedLabeller(self.obj, cells, n_theta, self.n_threads)
        for i in misses:
            del self.certificates[i]
        self.verify(misses)
        self.stats.finer_grids += 1
        return bool(self.caged())

    def caged(self) -> list[int]:
        """The verified candidates in C_cage, best first."""
        found = [i for i, c in self.certificates.items() if c.in_cage]
        return sorted(found, key=lambda i: (quality_key(self.certificates[i]), i))

    def distinct(self, ranked: Sequence[int], min_separation: float) -> list[int]:
        """``ranked`` without near-copies: a candidate whose tools are of the same kinds as a
        kept one's and whose every tool reference point lies within ``min_separation`` of it
        (slot by slot) is dropped."""
        kept: list[int] = []
        for i in ranked:
            ids, xy = self.pool.configs.kind_ids[i], self.pool.configs.poses[i, :, :2]
            if not any(np.array_equal(ids, self.pool.configs.kind_ids[j])
                       and np.max(np.hypot(*(xy - self.pool.configs.poses[j, :, :2]).T))
                       < min_separation for j in kept):
                kept.append(int(i))
        return kept

    def near_misses(self) -> list[int]:
        """The verified candidates outside C_cage and free of collision, the largest margin
        ``eps_col - q_cl`` (the closest to C_cage) first."""
        found = [i for i, c in self.certificates.items() if not c.in_cage and not c.collision]
        return sorted(found, key=lambda i: (-self.certificates[i].margin, i))

    def progress(self) -> tuple[int, float, float]:
        """How far the search is, lower is better: the best cage's Q_cl and margin, else the
        best near miss's margin (``(2, 0, 0)`` with neither)."""
        cages, misses = self.caged(), self.near_misses()
        if cages:
            cert = self.certificates[cages[0]]
            return (0, cert.q_cl, -cert.margin)
        if misses:
            return (1, -self.certificates[misses[0]].margin, 0.0)
        return (2, 0.0, 0.0)

    def children(self, parents: Sequence[int], step_round: int, rng: np.random.Generator
                 ) -> NDArray[np.int64]:
        """Pool the children of ``parents`` (one tool moved each: ``refine_children`` random
        steps, and one step straight away from and one towards the object per tool; steps
        halved each ``step_round`` after the first); returns their indices."""
        b, stats = self.budget, self.stats
        shrink = 0.5 ** (step_round - 1)
        round_no = self.round_no()
        made = []
        for parent in parents:
            one = self.pool.configs.subset([parent])
            configs = Configurations.concat([
                perturbed(one, b.refine_children, b.refine_shift * shrink,
                          np.radians(b.refine_turn_deg) * shrink, rng),
                radial_moves(one, self.obj, self.kinds, 0.5 * b.refine_shift * shrink)])
            source = self.pool.provenance[parent]
            prov = Provenance("refined", source_object=source.source_object, parent=parent,
                              round=round_no)
            made.append(self.add(configs, [prov] * len(configs)))
        new = np.concatenate(made)
        stats.n_refined += len(new)
        return new

    def round_no(self) -> int:
        """The number of the next refinement round of any kind (rescue, refine, gate, robust),
        counted from 1: the ``round`` of its children's provenance."""
        s = self.stats
        return s.rescue_rounds + s.refine_rounds + s.gate_rounds + s.robust_rounds + 1

    def close_gates(self, poses: NDArray[np.float64] | None = None, max_shift: float = 0.0,
                    max_turn: float = 0.0) -> None:
        """``budget.gate_rounds`` rounds of gate closing (see :class:`PlanBudget`). Without
        ``poses``, the parents are the best partial cages by quality and it stops once
        :data:`COMPLETE_SLOTS` complete cages are verified; with them (robust ranking), the most
        robust measured partial cages, the verified children's complete cages and best partial
        cages are measured under ``poses``, and it stops once a measured cage is complete under
        every pose."""
        b, stats = self.budget, self.stats
        centre = object_centre(self.obj)
        while stats.gate_rounds < b.gate_rounds:
            if poses is None:
                cages = self.caged()
                if sum(self.certificates[i].complete_cage for i in cages) >= COMPLETE_SLOTS:
                    return
            else:
                if self.complete_everywhere():
                    return
                cages = self.robust_order([i for i in self.caged() if i in self.figures])
            parents = [i for i in cages if not self.certificates[i].complete_cage
                       and i not in self.gated][: b.gate_parents]
            if not parents:
                return
            made = []
            for parent in parents:
                self.gated.add(parent)
                q = self.certificates[parent].q_cl
                configs = gate_moves(self.pool.configs.subset([parent]), centre, self.kinds,
                                     [a * q + c for a, c in GATE_SHRINKS])
                source = self.pool.provenance[parent]
                prov = Provenance("refined", source_object=source.source_object, parent=parent,
                                  round=self.round_no())
                made.append(self.add(configs, [prov] * len(configs)))
            new = np.concatenate(made)
            stats.n_refined += len(new)
            self.score(new, reserve=b.gate_verify)
            chosen = self.screened_best(new, b.gate_verify)
            self.verify(chosen)
            stats.gate_rounds += 1
            if poses is not None:  # the complete cages and the best partial ones (parents)
                cages = sorted((i for i in chosen if self.certificates[i].in_cage),
                               key=lambda i: (quality_key(self.certificates[i]), i))
                partial = [i for i in cages if not self.certificates[i].complete_cage]
                self.measure([i for i in cages if self.certificates[i].complete_cage]
                             + partial[:GATE_MEASURED_PARTIAL], poses, max_shift, max_turn)

    def measure(self, indices: Sequence[int], poses: NDArray[np.float64], max_shift: float,
                max_turn: float) -> None:
        """Robustness figures under ``poses`` for those of ``indices`` not yet measured, all
        in one batch (both threads busy)."""
        todo = [i for i in indices if i not in self.figures]
        if not todo or len(poses) == 0:
            return
        sets = [self.pool.tool_disks(i, self.kinds) for i in todo]
        found = robustness_of_many(self.full, sets, poses, max_shift, max_turn,
                                   object_centre(self.obj))
        self.figures.update(zip(todo, found, strict=True))
        self.stats.n_label_calls += len(poses) * len(todo)
        self.stats.n_robustness_labels += len(poses) * len(todo)

    def robust_order(self, indices: Sequence[int]) -> list[int]:
        """``indices`` by :func:`~cagelearn.planning.result.robust_key_of`, best first."""
        return sorted(indices, key=lambda i: (robust_key_of(self.figures.get(i),
                                                            self.certificates[i]), i))

    def holds_everywhere(self) -> bool:
        """Some measured cage stays in C_cage under every perturbed pose."""
        return any(f.fraction_in_cage == 1.0 for f in self.figures.values())

    def complete_everywhere(self) -> bool:
        """Some measured cage is a complete cage (Q_cl 0) under every perturbed pose: nothing
        is left to tighten."""
        return any(_complete_everywhere(f) for f in self.figures.values())

    def robust_screen(self, indices: Sequence[int], n_verify: int, poses: NDArray[np.float64],
                      max_shift: float, max_turn: float) -> None:
        """Of ``indices``, those that passed the screen are coarse-labelled under ``poses``;
        the ``n_verify`` that pass the screen under the most poses (then by screen score) are
        verified and the cages among them measured under the poses. Without the coarse
        screen (networks), the best-screened are verified."""
        passed = self.screened_best(np.asarray(indices, dtype=np.int64), len(indices))
        if self.coarse is not None and passed:
            centre = object_centre(self.obj)
            seen = [tools_seen_from(self.pool.tool_disks(i, self.kinds), p, centre)
                    for i in passed for p in poses]
            self.label_allowance(len(seen), reserve=n_verify)
            self.check_time()
            labels = self.coarse.labels(seen)
            self.stats.n_label_calls += len(seen)
            self.stats.n_robustness_labels += len(seen)
            self.stats.n_robust_screened += len(passed)
            n = len(poses)
            holds = {i: sum(passes_screen(lab) for lab in labels[k * n:(k + 1) * n])
                     for k, i in enumerate(passed)}
            passed.sort(key=lambda i: (-holds[i], *self.screen_score[i], i))
        chosen = passed[:n_verify]
        self.verify(chosen)
        self.measure([i for i in chosen if self.certificates[i].in_cage], poses, max_shift,
                     max_turn)

    def robust_refine(self, poses: NDArray[np.float64], max_shift: float, max_turn: float,
                      rng: np.random.Generator) -> None:
        """``budget.robust_rounds`` refinement rounds for robustness (see :class:`PlanBudget`)."""
        b, stats = self.budget, self.stats
        while stats.robust_rounds < b.robust_rounds and not self.complete_everywhere():
            ranked = self.robust_order(list(self.figures))
            if not ranked:
                return
            best_before = robust_key_of(self.figures[ranked[0]], self.certificates[ranked[0]])
            parents = [i for i in ranked if not _complete_everywhere(self.figures[i])]
            if not parents:
                return
            new = self.children(parents[: b.refine_parents], stats.robust_rounds + 1, rng)
            self.score(new, reserve=b.refine_verify)
            self.robust_screen([int(i) for i in new], b.refine_verify, poses, max_shift,
                               max_turn)
            stats.robust_rounds += 1
            best = self.robust_order(list(self.figures))[0]
            if not robust_key_of(self.figures[best], self.certificates[best]) < best_before:
                return

    def refine(self, rng: np.random.Generator) -> None:
        """Refinement rounds (module docstring, stage 4): a coordinate search, one tool moved
        per child (randomly, or radially away from or towards the object), around the best
        verified cages or, while there is none, around the near misses (``rescue_rounds``)."""
        b, stats = self.budget, self.stats
        while stats.refine_rounds < b.refine_rounds:
            parents = self.caged()[: b.refine_parents]
            rescue = not parents
            if rescue:
                parents = self.near_misses()[: b.refine_parents]
                if not parents or stats.rescue_rounds >= b.rescue_rounds:
                    return
            step_round = (stats.rescue_rounds if rescue else stats.refine_rounds) + 1
            best_before = self.progress()
            new = self.children(parents, step_round, rng)
            self.score(new, reserve=b.refine_verify)
            self.verify(self.screened_best(new, b.refine_verify))
            if rescue:  # a rescue goes on, with shorter steps, until it finds a cage
                stats.rescue_rounds += 1
                continue
            stats.refine_rounds += 1
            if not self.progress() < best_before:
                stats.converged = True
                return


def _complete_everywhere(figure: Robustness) -> bool:
    """A complete cage (Q_cl 0) under every perturbed pose of ``figure``."""
    return figure.fraction_in_cage == 1.0 and figure.worst_q_cl == 0.0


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
    rank_by: str = "robust",
    robustness_poses: int = DEFAULT_POSES,
    robust_top: int | None = None,
    max_shift: float = DEFAULT_SHIFT,
    max_turn_deg: float = DEFAULT_TURN_DEG,
    n_threads: int | None = None,
    time_limit_s: float | None = None,
    hold_trials: int = 0,
    hold_top: int = DEFAULT_HOLD_TOP,
    hold_budget: int | None = DEFAULT_HOLD_BUDGET,
    on_stage: Callable[[str], None] | None = None,
) -> PlanResult:
    """Verified partial cages for the object ``object_disks`` (``(N, 3)``, workspace units, at
    its identity pose); see the module docstring.

    Args:
        tool_kinds: the kinds tools may be (default: the paper's disk, short and long bar).
        n_tools: the numbers of tools a cage may have.
        n_proposals: most proposals returned.
        budget: the search's counts (default :class:`PlanBudget`); ``max_label_calls`` caps the
            search's labels (screen and verification), not the robustness figures.
        seed: every random draw derives from it.
        pipeline: the networks; with ``screen="networks"`` they choose what is verified, and
            each proposal carries their prediction.
        known: known objects (or a prepared :class:`TransferSource`) whose cages seed the search.
        a_e: the object's approximation error (widens the grasping band, paper Def. 4).
        labeller_options: the verifying grid (``cells_per_radius``, ``n_theta``), e.g. a
            dataset's ``labeller_options``.
        screen: ``"coarse"`` or ``"networks"``.
        rank_by: ``"robust"`` (the default: the worst case over the perturbed poses first,
            :func:`~cagelearn.planning.result.robust_key`) or ``"quality"`` (in C_cage, lowest
            Q_cl, largest margin at the nominal pose).
        robustness_poses: perturbed object poses per proposal (0: no robustness figure, and
            the robust order falls back to quality).
        robust_top: by quality, how many of the best proposals get the figure (None: all); by
            robustness every ranked candidate gets it (``budget.robust_candidates``).
        max_shift, max_turn_deg: the perturbation's bounds (units per axis, degrees, about the
            object's centre); ``max_shift`` also separates proposals (module docstring).
        n_threads: labeller threads (default: the usable cores; results do not depend on it).
        time_limit_s: optional wall-clock cap (seconds); ``stats.stopped_by`` says if it hit.
        hold_trials: shake each of the best ``hold_top`` proposals up to this many times, at
            most ``hold_budget`` trials in all (None: no cap), in a race
            (:func:`~cagelearn.planning.holding.with_hold_rates`): each shaken one carries
            its hold rate, they are re-ranked by robust hold (robust fraction x hold rate),
            and a weak best cage is said in ``reason``; 0: no shaking.
        on_stage: called with each stage's name (:data:`STAGES`) as it starts, from the
            calling thread (a progress display; it must not raise).

    Raises ``ValueError`` naming a bad argument (unknown screen or ranking, bad counts, tools
    that cannot fit, an object too large for the workspace).
    """
    obj = as_disks(object_disks, "object_disks")
    kinds = tuple(default_tool_kinds() if tool_kinds is None else tool_kinds)
    budget = PlanBudget() if budget is None else budget
    if not isinstance(budget, PlanBudget):
        raise ValueError(f"budget must be a PlanBudget, got {type(budget).__name__}")
    _check_arguments(obj, kinds, n_tools, n_proposals, screen, rank_by, pipeline,
                     robustness_poses, robust_top, seed, a_e, max_shift, max_turn_deg,
                     time_limit_s)
    if hold_trials:
        check_trials(hold_trials)
    _check_count("hold_top", hold_top, 1, what="")
    if hold_budget is not None:
        _check_count("hold_budget", hold_budget, 1, what="")
    options = dict(labeller_options or {})
    unknown = sorted(set(options) - {"cells_per_radius", "n_theta"})
    if unknown:
        raise ValueError(f"labeller_options takes cells_per_radius and n_theta, got {unknown}")
    source = TransferSource(known) if isinstance(known, KnownSet) else known
    search = _Search(obj, kinds, budget, options, screen, pipeline, n_threads, time_limit_s,
                     on_stage)
    try:
        _search(search, source, n_tools, seed, a_e)
        search.stats.n_candidates = len(search.pool)
        mark = search.elapsed()
        search.stage("robustness")
        proposals = _proposals(search, n_proposals, seed, rank_by, robustness_poses,
                               robust_top, max_shift, np.radians(max_turn_deg))
        search.stats.seconds["robustness"] = search.elapsed() - mark
    finally:
        search.close()
    stats = search.stats
    if hold_trials and proposals:
        mark = search.elapsed()
        search.stage("hold")
        proposals = with_hold_rates(obj, proposals, kinds, hold_trials, seed, hold_top,
                                    max_trials=hold_budget)
        stats.seconds["hold"] = search.elapsed() - mark
    stats.seconds["total"] = search.elapsed()
    reason, unverified = (None, []) if proposals else (_no_cage_reason(search),
                                                       _unverified(search))
    if proposals and is_weak(proposals[0]):
        reason = weak_reason(proposals[0])
    res = search.full.grid.resolution
    resolution = {
        "cells_per_radius": search.full.cells_per_radius, "step": res.step,
        "n_theta": res.n_theta, "tolerance": res.tolerance,
        "screen_cells_per_radius": (search.coarse.cells_per_radius if search.coarse is not None
                                    else None),
    }
    return PlanResult(proposals, unverified, reason, rank_by, screen, resolution, seed, stats)


def _search(search: _Search, source: TransferSource | None, n_tools: Sequence[int], seed: int,
            a_e: float) -> None:
    """Stages 1-4 of the module docstring; a ``_Stop`` ends them early, recorded in the stats."""
    b, stats, seconds = search.budget, search.stats, search.stats.seconds
    try:
        mark = search.elapsed()
        search.stage("candidates")
        if b.n_samples:
            search.sample([seed, 0], n_tools, a_e)
        if b.n_formations:
            search.form([seed, 3], n_tools)
        enclosed = search.enclose(n_tools) if b.n_verify_enclosed else np.empty(0, np.int64)
        if source is not None and b.transfer_objects and b.transfer_cages:
            configs, prov = source.candidates(search.obj, search.kinds, b.transfer_objects,
                                              b.transfer_cages, object_centre(search.obj))
            allowed = np.isin(configs.n_tools, np.asarray(n_tools))
            configs = configs.subset(np.flatnonzero(allowed))
            prov = [p for p, k in zip(prov, allowed, strict=True) if k]
            stats.n_transferred = len(search.add(configs, prov))
        seconds["candidates"] = search.elapsed() - mark
        mark = search.elapsed()
        search.stage("screen")
        everything = np.arange(len(search.pool), dtype=np.int64)
        search.score(everything, reserve=b.n_verify + b.n_verify_formed + b.n_verify_enclosed)
        seconds["screen"] = search.elapsed() - mark
        mark = search.elapsed()
        search.stage("verify")
        kind = np.array([p.kind for p in search.pool.provenance])
        search.verify(search.screened_best(everything[(kind != "formed") & (kind != "enclosed")],
                                           b.n_verify)
                      + search.screened_best(everything[kind == "formed"], b.n_verify_formed)
                      + search.widest(enclosed, b.n_verify_enclosed))
        for extra in range(1, b.extra_sample_rounds + 1):
            if search.caged() or not b.n_samples:
                break
            more = search.sample([seed, 0, extra], n_tools, a_e)
            stats.extra_sample_rounds = extra
            search.score(more, reserve=b.n_verify)
            search.verify(search.screened_best(more, b.n_verify))
        seconds["verify"] = search.elapsed() - mark
        mark = search.elapsed()
        search.stage("refine")
        search.refine(np.random.default_rng([seed, 1]))
        for k, factor in enumerate(b.finer_grids):
            if search.caged():
                break
            if search.verify_finer(factor):
                search.refine(np.random.default_rng([seed, 1, k + 1]))
        seconds["refine"] = search.elapsed() - mark
        if stats.converged and stats.stopped_by == "budget":
            stats.stopped_by = "converged"
    except _Stop as stop:
        stats.stopped_by = stop.reason


def _tools_of(search: _Search, index: int) -> dict[str, Any]:
    """Candidate ``index``'s tool kinds (names), poses ``(T, 3)`` and disks ``(M, 3)``."""
    ids = search.pool.configs.kind_ids[index]
    present = ids >= 0
    return {"tool_kinds": [search.kinds[k].name for k in ids[present]],
            "tool_poses": search.pool.configs.poses[index][present].astype(np.float64),
            "tool_disks": search.pool.tool_disks(index, search.kinds)}


def _proposals(search: _Search, n_proposals: int, seed: int, rank_by: str,
               robustness_poses: int, robust_top: int | None, max_shift: float,
               max_turn: float) -> list[Proposal]:
    """The verified cages, best first, with robustness and network predictions. By quality:
    the first ``n_proposals`` distinct cages, the first ``robust_top`` measured; by robustness:
    the first ``budget.robust_candidates`` (at least ``n_proposals``) measured, refined for
    robustness (``budget.robust_rounds``), ranked by their worst case, the first
    ``n_proposals`` distinct ones kept."""
    poses = planner_poses(seed, robustness_poses, max_shift, max_turn)
    robust = rank_by == "robust" and robustness_poses > 0
    if robust:
        b = search.budget
        cages = search.caged()
        ranked = search.distinct(cages, max_shift)
        enclosed = [i for i in cages if search.pool.provenance[i].kind == "enclosed"]
        search.measure(list(dict.fromkeys(ranked[: max(n_proposals, b.robust_candidates)]
                                          + enclosed)), poses, max_shift, max_turn)
        try:
            if not search.holds_everywhere():
                unmeasured = [i for i in search.screened_best(np.arange(len(search.pool)),
                                                              len(search.pool))
                              if i not in search.figures]
                search.robust_screen(unmeasured[: b.robust_screen], b.robust_verify, poses,
                                     max_shift, max_turn)
            search.close_gates(poses, max_shift, max_turn)
            search.robust_refine(poses, max_shift, max_turn, np.random.default_rng([seed, 4]))
        except _Stop as stop:
            search.stats.stopped_by = stop.reason
        measured = [i for i in search.caged() if i in search.figures]
        chosen = _with_complete_cages(search, search.distinct(search.robust_order(measured),
                                                              max_shift), n_proposals)
    else:
        try:
            search.close_gates()
        except _Stop as stop:
            search.stats.stopped_by = stop.reason
        ranked = search.distinct(search.caged(), max_shift)
        chosen = ranked[:n_proposals]
        n_robust = len(chosen) if robust_top is None else min(len(chosen), robust_top)
        search.measure(chosen[:1], poses, max_shift, max_turn)  # the top 1's time counts
        if chosen:
            search.stats.seconds_to_top1 = search.elapsed()
        search.measure(chosen[1:n_robust], poses, max_shift, max_turn)
    if search.pipeline is not None:
        search.predict(chosen)
    proposals = [
        Proposal(rank=rank, candidate=index, **_tools_of(search, index),
                 certificate=search.certificates[index], robustness=search.figures.get(index),
                 network=search.network.get(index), provenance=search.pool.provenance[index])
        for rank, index in enumerate(chosen, start=1)]
    if proposals and search.stats.seconds_to_top1 is None:
        search.stats.seconds_to_top1 = search.elapsed()
    return proposals


def _with_complete_cages(search: _Search, ranked: Sequence[int], n: int) -> list[int]:
    """The first ``n`` of ``ranked``, with its :data:`COMPLETE_SLOTS` best complete cages (by
    the order of ``ranked``) kept among them in place of the last, in ``ranked``'s order: a
    complete cage holds when shaken, so the hold race can reach it."""
    complete = [i for i in ranked if search.certificates[i].complete_cage][:COMPLETE_SLOTS]
    chosen = list(ranked[:n])
    for i in (i for i in complete if i not in chosen):
        others = [j for j in chosen if not search.certificates[j].complete_cage]
        if not others:
            break
        chosen.remove(others[-1])
        chosen.append(i)
    order = {i: k for k, i in enumerate(ranked)}
    return sorted(chosen, key=order.__getitem__)


def _no_cage_reason(search: _Search) -> str:
    """Why no proposal was found."""
    stats = search.stats
    if len(search.pool) == 0:
        return "no candidate could be made (no valid sampled or transferred configuration)"
    if not search.screen_score:
        return (f"none of the {stats.n_screened} screened candidates may be a cage "
                f"(screen: {search.screen}, stopped by {stats.stopped_by})")
    return (f"none of the {stats.n_verified} verified candidates is in C_cage "
            f"(stopped by {stats.stopped_by})")


def _unverified(search: _Search) -> list[UnverifiedCandidate]:
    """The best-screened candidates, for a result without proposals."""
    ranked = sorted(search.screen_score, key=lambda i: (*search.screen_score[i], i))
    return [UnverifiedCandidate(candidate=i, **_tools_of(search, i),
                                screen=search.screen_info[i],
                                certificate=search.certificates.get(i),
                                provenance=search.pool.provenance[i])
            for i in ranked[:N_UNVERIFIED_SHOWN]]


def _check_arguments(obj: Disks, kinds: Sequence[ToolKind], n_tools: Sequence[int],
                     n_proposals: int, screen: str, rank_by: str,
                     pipeline: CagePipeline | None, robustness_poses: int,
                     robust_top: int | None, seed: int, a_e: float, max_shift: float,
                     max_turn_deg: float, time_limit_s: float | None) -> None:
    """``ValueError`` naming the first bad argument of :func:`plan_cages`."""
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
        _check_count(name, value, minimum, what="")
    if robust_top is not None:
        _check_count("robust_top", robust_top, 0, what="")
    for name, value in (("max_shift", max_shift), ("max_turn_deg", max_turn_deg),
                        ("time_limit_s", 0.0 if time_limit_s is None else time_limit_s)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
            raise ValueError(f"{name} must be a number >= 0, got {value!r}")
    dis_min, _ = band_limits(a_e, max(k.diameter for k in kinds))
    reach = np.concatenate([obj[:, 0] + obj[:, 2], obj[:, 1] + obj[:, 2],
                            obj[:, 2] - obj[:, 0], obj[:, 2] - obj[:, 1]]).reshape(4, -1)
    room = WORKSPACE_HALF - reach.max(axis=1)  # free space beyond the object on each side
    if room.min() < 0 or room.max() < dis_min + max(k.diameter for k in kinds):
        raise ValueError(
            f"the object (circumradius {bounding_radius(obj):.2f} units about the origin) does "
            f"not leave room for tools in the workspace [-{WORKSPACE_HALF:g}, "
            f"{WORKSPACE_HALF:g}]^2: scale it down or centre it")
