"""What the cage planner returns: verified proposals with their certificates, and its accounts.

Every length is in the query's workspace units, every angle in radians unless a name ends in
``_deg``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.caging.labels import CageLabel
from cagelearn.simulation.hold import HoldRate

WEAK_HOLD_RATE: float = 0.5
"""A shaken proposal holding in fewer than this fraction of its trials is flagged weak."""

PROVENANCE_KINDS = ("sampled", "transferred", "refined", "formed", "enclosed", "edited")
"""Where a candidate came from: PC-band sampling around the query, a known object's cage
transferred to it, a perturbation of an earlier candidate, a formation placed at the query's
ends and concavities (:mod:`cagelearn.planning.formations`), an enclosure boxing the query in
(:func:`cagelearn.planning.formations.enclosures`), or tools placed by hand in the cage
studio (:mod:`cagelearn.studio`; never made by the planner)."""


@dataclass(frozen=True)
class Provenance:
    """Where one candidate came from.

    Attributes:
        kind: one of :data:`PROVENANCE_KINDS`.
        source_object: the known object a transferred cage (or its ancestor) was made for.
        rotation_deg: the turn that aligned that object with the query (degrees).
        scale: the factor its tool positions were scaled by (query / known circumradius).
        parent: the candidate (index in the pool) a refined candidate perturbs.
        round: the refinement round that made it (1, 2, ...).
    """

    kind: str
    source_object: str | None = None
    rotation_deg: float | None = None
    scale: float | None = None
    parent: int | None = None
    round: int | None = None

    def __post_init__(self) -> None:
        if self.kind not in PROVENANCE_KINDS:
            raise ValueError(
                f"provenance kind must be one of {PROVENANCE_KINDS}, got {self.kind!r}")


@dataclass(frozen=True)
class Certificate:
    """The grid labeller's verdict on one configuration, with the resolution it holds at.

    ``in_cage`` is ``eps_col - q_cl > tolerance`` with no collision; ``tolerance`` bounds the
    error of ``q_cl`` both ways (docs/labelling.md). Re-running
    ``cagelearn.caging.label(object_disks, tool_disks, cells_per_radius=..., n_theta=...)``
    reproduces it.
    """

    q_cl: float
    eps_col: float
    tolerance: float
    in_cage: bool
    collision: bool
    complete_cage: bool
    labeller: str
    cells_per_radius: float
    step: float
    n_theta: int

    @property
    def margin(self) -> float:
        """``eps_col - q_cl``: the offsets between gate and contact at which the object is caged."""
        return self.eps_col - self.q_cl

    @staticmethod
    def of(label: CageLabel, cells_per_radius: float, step: float, n_theta: int) -> Certificate:
        """The certificate of a :class:`CageLabel` made at the given grid resolution."""
        return Certificate(
            q_cl=float(label.q_cl), eps_col=float(label.eps_col),
            tolerance=float(label.tolerance), in_cage=bool(label.in_cage),
            collision=bool(label.collision), complete_cage=bool(label.complete_cage),
            labeller=label.method, cells_per_radius=float(cells_per_radius), step=float(step),
            n_theta=int(n_theta),
        )


def quality_key(cert: Certificate) -> tuple[bool, float, float]:
    """Sort key, best first: in C_cage first, then the lowest Q_cl, then the largest margin."""
    return (not cert.in_cage, cert.q_cl, -cert.margin)


@dataclass(frozen=True)
class Robustness:
    """A verified proposal re-labelled under seeded perturbations of the object's pose.

    Attributes:
        n_poses: perturbed poses labelled.
        n_in_cage: poses still in C_cage.
        n_collision: poses in which the object overlaps a tool (counted as failures).
        fraction_in_cage: ``n_in_cage / n_poses``.
        worst_q_cl: the largest Q_cl over the poses in C_cage (None if none is).
        max_shift, max_turn_deg: the perturbation's bounds (uniform in ``±max_shift`` per axis
            and ``±max_turn_deg`` about a pivot: the object's centre for the planner).
    """

    n_poses: int
    n_in_cage: int
    n_collision: int
    fraction_in_cage: float
    worst_q_cl: float | None
    max_shift: float
    max_turn_deg: float


def robust_key(proposal: Proposal) -> tuple[float, float, tuple[bool, float, float]]:
    """Sort key, best first: the largest fraction in C_cage under perturbation, then the lowest
    worst Q_cl, then :func:`quality_key`."""
    return robust_key_of(proposal.robustness, proposal.certificate)


def holding_key(rob: Robustness | None) -> tuple[float, float]:
    """How well a cage holds, smaller first: the largest fraction of poses in C_cage, then the
    lowest worst Q_cl there (None: not measured, last)."""
    fraction = rob.fraction_in_cage if rob is not None else -1.0
    worst = rob.worst_q_cl if rob is not None and rob.worst_q_cl is not None else math.inf
    return (-fraction, worst)


def robust_key_of(rob: Robustness | None, cert: Certificate
                  ) -> tuple[float, float, tuple[bool, float, float]]:
    """:func:`robust_key` of a cage's figure ``rob`` (None: not measured, last) and its
    certificate."""
    return (*holding_key(rob), quality_key(cert))


@dataclass(frozen=True)
class NetworkScore:
    """The pipeline's prediction for a configuration: ``p_cage`` and ``q_cl`` (-1: not caged)."""

    p_cage: float
    q_cl: float


@dataclass(frozen=True)
class Proposal:
    """One verified partial cage for the query.

    Attributes:
        rank: 1 for the best.
        candidate: its index in the planner's candidate pool.
        tool_kinds: the tools' kind names, in tool order.
        tool_poses: ``(T, 3)`` ``x, y, theta`` per tool.
        tool_disks: ``(M, 3)`` all tool disks.
        certificate: the labeller's verdict at the verifying resolution.
        robustness: the verdict under perturbed object poses (None if not measured).
        network: the pipeline's prediction (None without a pipeline).
        provenance: where the candidate came from.
        hold: its hold rate when shaken (:mod:`cagelearn.planning.holding`; None if not).
    """

    rank: int
    candidate: int
    tool_kinds: list[str]
    tool_poses: NDArray[np.float64]
    tool_disks: NDArray[np.float64]
    certificate: Certificate
    robustness: Robustness | None
    network: NetworkScore | None
    provenance: Provenance
    hold: HoldRate | None = None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (arrays as nested lists)."""
        return {
            "rank": self.rank,
            **_candidate_json(self, verified=True),
            "robustness": None if self.robustness is None else asdict(self.robustness),
            "network": None if self.network is None else asdict(self.network),
            "hold_rate": None if self.hold is None else self.hold.to_dict(),
            "weak": self.hold is not None and self.hold.upper < WEAK_HOLD_RATE,
        }


@dataclass(frozen=True)
class UnverifiedCandidate:
    """A candidate the planner scored but could not show as a cage (listed apart, never ranked).

    Attributes:
        candidate: index in the pool.
        tool_kinds, tool_poses, tool_disks: as in :class:`Proposal`.
        screen: how it was scored (``"coarse"`` labeller or ``"networks"``) and its score.
        certificate: the full-resolution verdict if it was verified (not in C_cage), else None.
        provenance: where it came from.
    """

    candidate: int
    tool_kinds: list[str]
    tool_poses: NDArray[np.float64]
    tool_disks: NDArray[np.float64]
    screen: dict[str, float | str]
    certificate: Certificate | None
    provenance: Provenance

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict, marked ``"verified": false``."""
        return {
            **_candidate_json(self, verified=False),
            "screen": dict(self.screen),
        }


@dataclass
class PlanStats:
    """The planner's accounts (counts are deterministic under a seed; times are not).

    Attributes:
        n_candidates: candidates made (sampled + formed + enclosed + transferred + refined).
        n_sampled, n_formed, n_enclosed, n_transferred, n_refined: by origin.
        n_screened: candidates scored by the screen (coarse labeller or networks).
        n_network_scored: candidates the pipeline scored.
        n_robust_screened: candidates coarse-labelled under the perturbed poses.
        n_verified: full-resolution labeller calls on candidates.
        n_robustness_labels: labeller calls under perturbed poses (coarse robust screen and
            full robustness figures).
        n_label_calls: every labeller call (coarse screen + verify + robustness).
        extra_sample_rounds: extra rounds of sampling run because no cage was verified yet.
        rescue_rounds: refinement rounds run around near misses because no cage was verified.
        finer_grids: finer verifying grids tried because no cage was verified (the last one
            tried is the result's ``resolution``).
        refine_rounds: refinement rounds run around verified cages.
        gate_rounds: gate-closing rounds run around partial cages.
        robust_rounds: refinement rounds run around the most robust cages, for robustness.
        converged: the refinement stopped because a round did not improve the best.
        stopped_by: ``"budget"``, ``"converged"``, ``"time_limit"`` or ``"label_cap"``.
        seconds: wall time of each stage and ``"total"``.
        seconds_to_first_cage: wall time until the first verified cage (None if none).
        seconds_to_top1: wall time until the top-1 proposal and its robustness were known.
    """

    n_candidates: int = 0
    n_sampled: int = 0
    n_transferred: int = 0
    n_refined: int = 0
    n_formed: int = 0
    n_enclosed: int = 0
    n_screened: int = 0
    n_network_scored: int = 0
    n_robust_screened: int = 0
    n_verified: int = 0
    n_robustness_labels: int = 0
    n_label_calls: int = 0
    extra_sample_rounds: int = 0
    rescue_rounds: int = 0
    finer_grids: int = 0
    refine_rounds: int = 0
    gate_rounds: int = 0
    robust_rounds: int = 0
    converged: bool = False
    stopped_by: str = "budget"
    seconds: dict[str, float] = field(default_factory=dict)
    seconds_to_first_cage: float | None = None
    seconds_to_top1: float | None = None


@dataclass(frozen=True)
class PlanResult:
    """The planner's answer for one object.

    Attributes:
        proposals: verified partial cages, best first (empty if none was found).
        unverified: when no cage was verified, the best screened candidates, marked as such.
        reason: why ``proposals`` is empty, or that the best is only a weak cage (None
            otherwise).
        ranked_by: ``"quality"`` (in C_cage, lowest Q_cl, largest margin) or ``"robust"``.
        screen: ``"coarse"`` (the labeller at a coarse grid) or ``"networks"``.
        resolution: the verifying grid (``cells_per_radius``, ``step``, ``n_theta``,
            ``tolerance``) and the screen's ``screen_cells_per_radius``.
        seed: the seed every random draw came from.
        stats: counts and times.
    """

    proposals: list[Proposal]
    unverified: list[UnverifiedCandidate]
    reason: str | None
    ranked_by: str
    screen: str
    resolution: dict[str, float | int | None]
    seed: int
    stats: PlanStats

    @property
    def best(self) -> Proposal | None:
        """The top-1 proposal, or None."""
        return self.proposals[0] if self.proposals else None

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of the whole result."""
        return {
            "proposals": [p.to_dict() for p in self.proposals],
            "unverified": [u.to_dict() for u in self.unverified],
            "reason": self.reason,
            "ranked_by": self.ranked_by,
            "screen": self.screen,
            "resolution": dict(self.resolution),
            "seed": self.seed,
            "stats": asdict(self.stats),
        }


def _candidate_json(entry: Proposal | UnverifiedCandidate, verified: bool) -> dict[str, Any]:
    """The fields proposals and unverified candidates share, JSON-ready."""
    return {
        "candidate": entry.candidate,
        "verified": verified,
        "tool_kinds": list(entry.tool_kinds),
        "tool_poses": np.asarray(entry.tool_poses).tolist(),
        "tool_disks": np.asarray(entry.tool_disks).tolist(),
        "certificate": None if entry.certificate is None else asdict(entry.certificate),
        "provenance": _without_none(asdict(entry.provenance)),
    }


def _without_none(entries: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in entries.items() if v is not None}
