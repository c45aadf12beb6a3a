"""The shipped placement region model, ``pretrained/region_model.json``.

The region rules ``fitted`` and ``expected_iou`` (:mod:`cagelearn.evaluation.region_rule`) need a
region model fit on placement heatmaps whose C_cage truth is known. For the shipped networks one
is fit once, on val heatmaps (``python -m sweeps.region_model``; docs/eval_pipeline_tasks.md), and
shipped beside their weights, so that ``task=placement`` and the studio need no tuning heatmaps.
The model reads the networks' ``p_cage`` and Q_cl, so the file names the networks it was fit for
(their sha256 and symmetry views) and is refused for any others.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cagelearn.checkpoints import PRETRAINED, PRETRAINED_DIR, ModelRef, pretrained_manifest
from cagelearn.data.schema import atomic_write_bytes
from cagelearn.evaluation.region_rule import (
    MODEL_MODES,
    ExpectedIoURule,
    FittedRule,
    RegionModel,
)

REGION_MODEL_FILE = PRETRAINED_DIR / "region_model.json"
REFIT_COMMAND = "python -m sweeps.region_model"
NETWORK_TASKS = ("mask", "clearance")
SHIPPED_SUFFIX = "_shipped"
"""Of the shipped model's rules where they are scored beside tuned ones (``rules``)."""


@dataclass(frozen=True)
class NetworkIdentity:
    """Which networks a region model reads: ``sha256`` per task and their ``symmetry_views``."""

    sha256: dict[str, str]
    symmetry_views: int


def shipped_networks() -> NetworkIdentity:
    """The shipped CageMaskNN's and CageClearanceNN's sha256 and views (from the manifest)."""
    files = pretrained_manifest()["files"]
    views = {files[task].get("symmetry_views", 1) for task in NETWORK_TASKS}
    if len(views) != 1:
        raise ValueError(f"the shipped networks average over different symmetry views {views}")
    return NetworkIdentity({task: files[task]["sha256"] for task in NETWORK_TASKS}, views.pop())


def are_shipped(mask: ModelRef, clearance: ModelRef, symmetry_views: int | None) -> bool:
    """Whether these model references and views give the shipped networks as shipped."""
    return (str(mask) == PRETRAINED and str(clearance) == PRETRAINED
            and symmetry_views in (None, shipped_networks().symmetry_views))


@dataclass(frozen=True)
class ShippedRegionModel:
    """A region model, the ``fitted`` rule's threshold chosen on the same heatmaps, the
    networks it reads, and what it was fit on (``fit_on``: runs, heatmaps, placements)."""

    model: RegionModel
    fitted_threshold: float
    networks: NetworkIdentity
    fit_on: dict[str, Any]

    def rule(self, mode: str) -> FittedRule | ExpectedIoURule:
        """The rule of a model ``mode`` (:data:`MODEL_MODES`) on this model."""
        if mode == "expected_iou":
            return ExpectedIoURule(self.model)
        if mode == "fitted":
            return FittedRule(self.model, self.fitted_threshold)
        raise ValueError(f"a region model gives the rules {MODEL_MODES}, not {mode!r}")

    def named_rules(self) -> dict[str, FittedRule | ExpectedIoURule]:
        """Both rules, named ``<mode>_shipped`` to stand beside rules tuned elsewhere."""
        return {f"{mode}{SHIPPED_SUFFIX}": self.rule(mode) for mode in MODEL_MODES}

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model.to_dict(), "fitted_threshold": self.fitted_threshold,
                "networks": {"sha256": self.networks.sha256,
                             "symmetry_views": self.networks.symmetry_views},
                "fit_on": self.fit_on}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ShippedRegionModel:
        threshold = data.get("fitted_threshold")
        if not isinstance(threshold, float) or not 0 < threshold < 1:
            raise ValueError(f"fitted_threshold must lie in (0, 1), got {threshold!r}")
        networks = data.get("networks") or {}
        sha = networks.get("sha256") or {}
        if sorted(sha) != sorted(NETWORK_TASKS):
            raise ValueError(f"networks.sha256 must name {NETWORK_TASKS}, got {sorted(sha)}")
        return cls(RegionModel.from_dict(data.get("model") or {}), threshold,
                   NetworkIdentity(dict(sha), int(networks.get("symmetry_views", 0))),
                   dict(data.get("fit_on") or {}))


def write_region_model(shipped: ShippedRegionModel, path: Path = REGION_MODEL_FILE) -> None:
    """Write ``shipped`` as JSON at ``path``, atomically."""
    atomic_write_bytes(path, (json.dumps(shipped.to_dict(), indent=1) + "\n").encode())


def load_region_model(path: Path = REGION_MODEL_FILE) -> ShippedRegionModel:
    """The region model at ``path``, checked against the shipped networks: ``FileNotFoundError``
    if it is missing, ``ValueError`` naming the file if it is malformed or was fit for other
    networks (then refit it with :data:`REFIT_COMMAND`)."""
    if not path.is_file():
        raise FileNotFoundError(f"the shipped region model {path} is missing; restore it with "
                                f"`git checkout -- {path.name}` or refit it with {REFIT_COMMAND}")
    try:
        shipped = ShippedRegionModel.from_dict(json.loads(path.read_text()))
    except (ValueError, TypeError, AttributeError) as error:
        raise ValueError(f"{path} is not a region model: {error}") from error
    current = shipped_networks()
    if shipped.networks != current:
        short = {task: sha[:12] for task, sha in shipped.networks.sha256.items()}
        now = {task: sha[:12] for task, sha in current.sha256.items()}
        raise ValueError(f"{path} was fit for the networks {short} at "
                         f"{shipped.networks.symmetry_views} views, but the shipped ones are "
                         f"{now} at {current.symmetry_views}: refit it with {REFIT_COMMAND}")
    return shipped
