"""Does a verified cage hold when the tools shake? A hold rate for the planner's proposals.

The top proposals are shaken (``cagelearn.simulation``, Box2D, the ``separated`` escape test:
the object has escaped once it is clear of the tools' bounding circle, the rrt labeller's escape
region; the ``literal`` hull test fires at once for a cage whose tools sit inside the object's
hole or mouth) at one documented strength, :data:`HOLD_PARAMS`, chosen on tuning objects (the
named shapes) by ``python -m benchmarks.hold_strength`` (docs/physics.md): complete cages hold
(mean 1.00), configurations outside C_cage seldom do (mean 0.07) and partial cages fall between
(mean 0.19). Those
shaken are re-ranked by their robust hold (:func:`robust_hold`: robust fraction times hold rate;
ties keep the planner's order), and a cage that holds in fewer than :data:`WEAK_HOLD_RATE` of
its trials is flagged weak.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from cagelearn.geometry import Disks
from cagelearn.planning.result import WEAK_HOLD_RATE, Proposal
from cagelearn.simulation import ShakeParams, hold_rate
from cagelearn.tools import ToolKind

HOLD_PARAMS = ShakeParams(step=3.0, t_max=5.0, escape_test="separated")
"""The shaking strength of every proposal's hold rate (steps of 3 units per 0.05 s, 5 s)."""
DEFAULT_HOLD_TRIALS: int = 10
DEFAULT_HOLD_TOP: int = 10
"""Proposals that may be shaken by default (all of the default 10; the rest keep ``hold=None``)."""
DEFAULT_HOLD_BUDGET: int = 40
"""Trials the whole race may spend by default (four proposals shaken in full)."""


def proposal_tools(proposal: Proposal, kinds: Sequence[ToolKind]) -> list[Disks]:
    """One ``(n_k, 3)`` disk array per tool of ``proposal`` (its kinds by name)."""
    by_name = {kind.name: kind for kind in kinds}
    return [by_name[name].disks(pose)
            for name, pose in zip(proposal.tool_kinds, proposal.tool_poses, strict=True)]


def robust_hold(proposal: Proposal) -> float:
    """The chance that the cage survives the pose error and the shaking: its robust fraction
    (1 if not measured) times its hold rate (``-inf`` if not shaken)."""
    if proposal.hold is None:
        return -np.inf
    return _fraction(proposal) * proposal.hold.rate


def _fraction(proposal: Proposal) -> float:
    rob = proposal.robustness
    return 1.0 if rob is None else rob.fraction_in_cage


def with_hold_rates(object_disks: Disks, proposals: Sequence[Proposal],
                    kinds: Sequence[ToolKind], trials: int, seed: int,
                    top: int = DEFAULT_HOLD_TOP, params: ShakeParams = HOLD_PARAMS,
                    max_trials: int | None = DEFAULT_HOLD_BUDGET) -> list[Proposal]:
    """``proposals`` (best first) with the first ``top`` shaken up to ``trials`` times each
    (seeded ``[seed, candidate]``) and re-ranked by :func:`robust_hold`, best first (ties keep
    the given order), ranks renumbered; the rest follow unchanged.

    A race, in the order most likely to hold first (complete cages, then the most robust, then
    the lowest Q_cl): the first is shaken in full; a later one is not shaken when even holding
    every trial could not beat the best so far, and stops once it can no longer beat it
    (``hold_rate(give_up_at=...)``), so, without a cap, the winner and its figure are those of
    shaking every one in full. ``max_trials`` caps the trials of the whole race (the first is
    always shaken in full; with the cap, a later proposal may go unshaken and keep
    ``hold=None``).
    """
    top_ones = list(proposals[:top])
    race = sorted(range(len(top_ones)), key=lambda i: (not top_ones[i].certificate.complete_cage,
                                                       -_fraction(top_ones[i]),
                                                       top_ones[i].certificate.q_cl, i))
    shaken = list(top_ones)
    best, best_at, spent = -np.inf, -1, 0
    for i in race:
        p, fraction = top_ones[i], _fraction(top_ones[i])
        beaten = best_at >= 0 and (fraction < best or (fraction == best and i > best_at))
        if beaten or (best_at >= 0 and max_trials is not None and spent >= max_trials):
            continue
        give_up = None
        if best_at >= 0 and best > 0:  # ties with an earlier proposal lose, with a later win
            give_up = best / fraction - (1e-12 if i < best_at else 0.0)
        shaken[i] = dataclasses.replace(p, hold=hold_rate(
            object_disks, proposal_tools(p, kinds), params, trials,
            seed=seed * 1_000_003 + p.candidate, give_up_at=give_up))
        spent += shaken[i].hold.trials
        score = robust_hold(shaken[i])
        if score > best or (score == best and i < best_at):
            best, best_at = score, i
    order = sorted(range(len(shaken)), key=lambda i: (-robust_hold(shaken[i]), i))
    ranked = [shaken[i] for i in order] + list(proposals[top:])
    return [dataclasses.replace(p, rank=k + 1) for k, p in enumerate(ranked)]


def is_weak(proposal: Proposal) -> bool:
    """Whether a shaken proposal holds in fewer than :data:`WEAK_HOLD_RATE` of its trials
    (of its planned trials, had every one not run held, when its shaking stopped early)."""
    return proposal.hold is not None and proposal.hold.upper < WEAK_HOLD_RATE


def weak_reason(proposal: Proposal) -> str:
    """The message for a top proposal that is only a weak cage."""
    hold = proposal.hold
    assert hold is not None
    return (f"weak cage: the best verified cage holds the object in only {hold.held} of "
            f"{hold.trials} shaking trials (step {hold.step:g}, t_max {hold.t_max:g} s); "
            "nothing better was found within the budget")
