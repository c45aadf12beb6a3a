"""One formation of tools beside the session's object: its exact label, the networks' figures,
and, for the export, a proposal of it.

A formation is the tools' kind names and poses ``(T, 3)`` (``x, y, theta``: workspace units,
radians), as the page sends them.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import Disks
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.result import NetworkScore, Proposal, Provenance
from cagelearn.planning.robustness import planner_robustness
from cagelearn.sampling import MAX_TOOLS
from cagelearn.studio.objects import BadInput
from cagelearn.studio.resources import Resources


@dataclass(frozen=True)
class Formation:
    """Tools by kind name with poses ``(T, 3)`` and all their disks ``(M, 3)``."""

    kinds: list[str]
    poses: NDArray[np.float64]
    disks: Disks


def parse_formation(body: Any, resources: Resources) -> Formation:
    """The formation in a request body ``{"tool_kinds": [...], "tool_poses": [[x, y, t], ...]}``;
    ``BadInput`` for unknown kinds, non-finite poses or a count outside ``1..MAX_TOOLS``."""
    if not isinstance(body, dict):
        raise BadInput("a formation must be an object with tool_kinds and tool_poses")
    kinds, poses = body.get("tool_kinds"), body.get("tool_poses")
    if not isinstance(kinds, list) or not isinstance(poses, list) or len(kinds) != len(poses):
        raise BadInput("tool_kinds and tool_poses must be lists of the same length")
    if not 1 <= len(kinds) <= MAX_TOOLS:
        raise BadInput(f"a formation has 1 to {MAX_TOOLS} tools, got {len(kinds)}")
    try:
        array = np.asarray(poses, dtype=np.float64).reshape(len(kinds), 3)
        tools = [resources.kind(str(k)) for k in kinds]
    except (TypeError, ValueError) as error:
        raise BadInput(f"bad formation: {error}") from None
    if not np.all(np.isfinite(array)):
        raise BadInput("tool poses must be finite numbers")
    disks = np.concatenate([k.disks(p) for k, p in zip(tools, array, strict=True)])
    return Formation([str(k) for k in kinds], array, disks)


def exact_figures(labeller: ThreadedLabeller, formation: Formation) -> dict[str, Any]:
    """The grid labeller's verdict (the verifying resolution) and the seconds it took."""
    start = time.perf_counter()
    label = labeller.grid.label(formation.disks)
    seconds = time.perf_counter() - start
    return {**asdict(labeller.certificate(label)), "seconds": seconds}


def network_figures(resources: Resources, object_disks: Disks, formation: Formation
                    ) -> dict[str, Any] | None:
    """The networks' ``p_cage``, the clearance network's Q_cl (run whatever ``p_cage``), whether
    the pipeline calls it caged (``p_cage >= threshold``) and the seconds it took; None without
    networks."""
    pipes = resources.pipelines
    if pipes is None:
        return None
    pipe, every = pipes
    start = time.perf_counter()
    p_cage, q_cl = resources.run_network(every.evaluate_batch, object_disks, [formation.disks])
    seconds = time.perf_counter() - start
    return {"p_cage": float(p_cage[0]), "q_cl": float(q_cl[0]),
            "caged": bool(p_cage[0] >= pipe.threshold), "threshold": pipe.threshold,
            "seconds": seconds}


def edited_proposal(resources: Resources, labeller: ThreadedLabeller, object_disks: Disks,
                    formation: Formation, rank: int, parent: int | None, seed: int
                    ) -> Proposal | None:
    """The formation as a proposal (provenance ``edited``): its certificate and its robustness
    under the planner's perturbed poses (seeded as the planner seeds them); None unless the
    labeller puts it in C_cage. No hold rate (it was not shaken)."""
    cert = labeller.certificate(labeller.grid.label(formation.disks))
    if not cert.in_cage:
        return None
    rob = planner_robustness(labeller, object_disks, [formation.disks], seed)[0]
    net = network_figures(resources, object_disks, formation)
    network = None
    if net is not None:
        network = NetworkScore(net["p_cage"], net["q_cl"] if net["caged"] else -1.0)
    return Proposal(rank=rank, candidate=-1, tool_kinds=formation.kinds,
                    tool_poses=formation.poses, tool_disks=formation.disks, certificate=cert,
                    robustness=rob, network=network,
                    provenance=Provenance("edited", parent=parent))
