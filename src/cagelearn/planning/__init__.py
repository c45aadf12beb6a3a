"""The cage planner: verified partial cages for any object (docs/planning.md).

``plan_cages(object_disks, ...)`` searches candidates around the object (PC-band samples,
transferred known cages, local refinement), screens them (a coarse labeller or the networks),
verifies the best with the grid labeller and measures each proposal's robustness to pose noise.
"""

from cagelearn.planning.candidates import TransferSource
from cagelearn.planning.planner import RANKINGS, SCREENS, PlanBudget, plan_cages
from cagelearn.planning.result import (
    Certificate,
    NetworkScore,
    PlanResult,
    PlanStats,
    Proposal,
    Provenance,
    Robustness,
    UnverifiedCandidate,
)

__all__ = [
    "RANKINGS",
    "SCREENS",
    "Certificate",
    "NetworkScore",
    "PlanBudget",
    "PlanResult",
    "PlanStats",
    "Proposal",
    "Provenance",
    "Robustness",
    "TransferSource",
    "UnverifiedCandidate",
    "plan_cages",
]
