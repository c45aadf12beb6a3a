"""Validated parameters of one dataset-generation job (built from the Hydra config)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cagelearn.caging import METHODS
from cagelearn.geometry import WORKSPACE_HALF
from cagelearn.moves import BOUNDARY_SHIFT, BOUNDARY_TURN
from cagelearn.sampling import MAX_TOOLS
from cagelearn.shapes import SIZE_RANGE, ShapeMix
from cagelearn.tools import ToolKind, default_tool_kinds

MODES = ("general", "band")
BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class GenerationParams:
    """Everything that determines a dataset's bytes (and how to compute it).

    ``name``, ``mode``, counts, seed, split, tools, labeller and its options determine the
    content; ``workers``, ``backend`` and ``ray_address`` only how fast it is made.
    ``boundary_children`` > 0 adds, for each training object, that many near-boundary
    configurations per C_cage configuration: one tool moved by a normal step of
    ``boundary_shift`` units per axis and ``boundary_turn`` radians
    (:func:`cagelearn.moves.near_boundary`), kept if collision-free, labelled like the rest and
    written after the object's sampled configurations. Val and test objects keep only the
    sampled ones (the natural prevalence that calibration and the natural tables need).
    """

    name: str
    mode: str
    n_objects: int
    configs_per_object: int
    seed: int
    out_dir: Path
    method: str = "grid"
    labeller_options: dict[str, Any] = field(default_factory=dict)
    tool_diameter: float = 4.0
    tool_kind_names: tuple[str, ...] = ("disk", "short_bar", "long_bar")
    n_tools: tuple[int, ...] = (3, 4)
    gamma: float = 6.0
    max_disks: int = 100
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    mesh_fraction: float = 0.0
    mesh_slice: str = "projection"
    configs_per_shard: int = 20000
    boundary_children: int = 0
    boundary_shift: float = BOUNDARY_SHIFT
    boundary_turn: float = BOUNDARY_TURN
    workers: int = 1
    backend: str = "local"
    ray_address: str | None = None

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def tool_kinds(self) -> tuple[ToolKind, ...]:
        """The tool kinds in use, in the order of ``tool_kind_names`` (kind ids index this)."""
        by_name = {k.name: k for k in default_tool_kinds(self.tool_diameter)}
        return tuple(by_name[n] for n in self.tool_kind_names)

    def shape_mix(self) -> ShapeMix:
        """A fresh :class:`ShapeMix` of these parameters (its skip counter starts empty)."""
        return ShapeMix(self.mesh_fraction, self.mesh_slice)

    def content_dict(self) -> dict[str, Any]:
        """The parameters that determine the dataset's content (stored in its manifest)."""
        skip = {"out_dir", "workers", "backend", "ray_address"}
        if self.boundary_children == 0:  # added later: without them a manifest keeps its bytes
            skip |= {"boundary_children", "boundary_shift", "boundary_turn"}
        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in skip
        }
        for key, value in out.items():
            if isinstance(value, tuple):
                out[key] = list(value)
        return out


def _fail(param: str, value: Any, why: str) -> None:
    raise ValueError(f"bad parameter {param}={value!r}: {why}")


def _validate(p: GenerationParams) -> None:
    if p.mode not in MODES:
        _fail("dataset.mode", p.mode, f"unknown mode; choose one of {MODES}")
    for name in ("n_objects", "configs_per_object", "workers", "max_disks", "configs_per_shard"):
        value = getattr(p, name)
        if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
            _fail(name, value, "must be a positive integer")
    if not isinstance(p.boundary_children, int) or isinstance(p.boundary_children, bool) \
            or p.boundary_children < 0:
        _fail("boundary_children", p.boundary_children, "must be a non-negative integer")
    for name in ("boundary_shift", "boundary_turn"):
        value = getattr(p, name)
        if not isinstance(value, int | float) or isinstance(value, bool) or not value > 0:
            _fail(name, value, "must be a number > 0")
    if not isinstance(p.seed, int) or p.seed < 0:
        _fail("seed", p.seed, "must be a non-negative integer")
    if p.method not in METHODS:
        _fail("method", p.method, f"unknown labelling method; choose one of {METHODS}")
    if p.backend not in BACKENDS:
        _fail("backend", p.backend, f"unknown backend; choose one of {BACKENDS}")
    known = [k.name for k in default_tool_kinds()]
    if not p.tool_kind_names:
        _fail("tool_kinds", list(p.tool_kind_names), "at least one tool kind is needed")
    for n in p.tool_kind_names:
        if n not in known:
            _fail("tool_kinds", n, f"unknown tool kind; choose from {known}")
    if not p.tool_diameter > 0:
        _fail("tool_diameter", p.tool_diameter, "must be > 0")
    longest = max(k.length for k in p.tool_kinds)
    free_side = 2 * WORKSPACE_HALF - 2 * SIZE_RANGE[0]
    if longest >= free_side / 2:
        _fail(
            "tool_diameter",
            p.tool_diameter,
            f"tools of length {longest:g} do not fit beside an object in the "
            f"{2 * WORKSPACE_HALF:g}-unit workspace",
        )
    if not p.n_tools or any(not 1 <= n <= MAX_TOOLS for n in p.n_tools):
        _fail("n_tools", list(p.n_tools), f"each entry must be in 1..{MAX_TOOLS}")
    if not p.gamma > 0:
        _fail("dataset.gamma", p.gamma, "must be > 0")
    if len(p.split) != 3 or any(s < 0 for s in p.split) or abs(sum(p.split) - 1) > 1e-9:
        _fail("split", list(p.split), "three fractions (train, val, test) >= 0 summing to 1")
    try:
        p.shape_mix()
    except ValueError as exc:
        raise ValueError(str(exc).replace("bad ", "bad parameter ", 1)) from None
    _validate_out_dir(p.out_dir)


def _validate_out_dir(out_dir: Path) -> None:
    """Fail early unless ``out_dir`` exists as a writable directory or can be created."""
    existing = out_dir
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        _fail("out_dir", str(out_dir), f"{existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        _fail("out_dir", str(out_dir), f"{existing} is not writable")
