"""Does a verified cage hold when the tools shake? A hold rate for the planner's proposals.

The top proposals are shaken (``cagelearn.simulation``, Box2D, the ``separated`` escape test:
the object has escaped once it is clear of the tools' bounding circle, the rrt labeller's escape
region; the ``literal`` hull test fires at once for a cage whose tools sit inside the object's
hole or mouth) at one documented strength, :data:`HOLD_PARAMS`, chosen on tuning objects (the
named shapes) by ``python -m benchmarks.hold_strength`` (docs/physics.md): complete cages hold
(mean 1.00), configurations outside C_cage seldom do (mean 0.07) and partial cages fall between
(mean 0.19). Those
shaken are re-ranked by hold rate (ties keep the planner's order), and a cage that holds in
fewer than :data:`WEAK_HOLD_RATE` of its trials is flagged weak.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from cagelearn.geometry import Disks
from cagelearn.planning.result import WEAK_HOLD_RATE, Proposal
from cagelearn.simulation import HoldRate, ShakeParams, hold_rate
from cagelearn.tools import ToolKind

HOLD_PARAMS = ShakeParams(step=3.0, t_max=5.0, escape_test="separated")
"""The shaking strength of every proposal's hold rate (steps of 3 units per 0.05 s, 5 s)."""
DEFAULT_HOLD_TRIALS: int = 10
DEFAULT_HOLD_TOP: int = 3
"""Proposals shaken by default (the rest keep ``hold=None``)."""


def proposal_tools(proposal: Proposal, kinds: Sequence[ToolKind]) -> list[Disks]:
    """One ``(n_k, 3)`` disk array per tool of ``proposal`` (its kinds by name)."""
    by_name = {kind.name: kind for kind in kinds}
    return [by_name[name].disks(pose)
            for name, pose in zip(proposal.tool_kinds, proposal.tool_poses, strict=True)]


def with_hold_rates(object_disks: Disks, proposals: Sequence[Proposal],
                    kinds: Sequence[ToolKind], trials: int, seed: int,
                    top: int = DEFAULT_HOLD_TOP, params: ShakeParams = HOLD_PARAMS
                    ) -> list[Proposal]:
    """``proposals`` with the first ``top`` shaken ``trials`` times each (seeded
    ``[seed, candidate]``), those re-ranked by hold rate, best first (stable), ranks renumbered;
    the rest follow unchanged."""
    shaken = [dataclasses.replace(p, hold=hold_rate(object_disks, proposal_tools(p, kinds),
                                                    params, trials, seed=seed * 1_000_003
                                                    + p.candidate))
              for p in proposals[:top]]
    order = sorted(range(len(shaken)), key=lambda i: (-_rate(shaken[i].hold), i))
    ranked = [shaken[i] for i in order] + list(proposals[top:])
    return [dataclasses.replace(p, rank=k + 1) for k, p in enumerate(ranked)]


def _rate(hold: HoldRate | None) -> float:
    return -np.inf if hold is None else hold.rate


def is_weak(proposal: Proposal) -> bool:
    """Whether a shaken proposal holds in fewer than :data:`WEAK_HOLD_RATE` of its trials."""
    return proposal.hold is not None and proposal.hold.rate < WEAK_HOLD_RATE


def weak_reason(proposal: Proposal) -> str:
    """The message for a top proposal that is only a weak cage."""
    hold = proposal.hold
    assert hold is not None
    return (f"weak cage: the best verified cage holds the object in only {hold.held} of "
            f"{hold.trials} shaking trials (step {hold.step:g}, t_max {hold.t_max:g} s); "
            "nothing better was found within the budget")
