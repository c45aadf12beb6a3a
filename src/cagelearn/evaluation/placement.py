"""``task=placement`` (paper Sec. 8.1, Fig. 15): where to put the last caging tool.

For a novel object and a partial cage (C_cage, Q_cl > 0) of ``n`` tools, ``n - 1`` tools stay
fixed and the last one (kind and orientation fixed) is placed at every cell centre of a
``grid x grid`` grid over the workspace. The pipeline predicts, per placement, C_cage
membership and Q_cl; the grid labeller gives the ground truth. Placements whose tool overlaps
the object or a fixed tool, or leaves the workspace, are collisions (grey), judged
geometrically and left out of every metric.

The predicted region is ``p_cage >= threshold`` (``threshold_mode=absolute``),
``p_cage >= threshold * max p_cage`` over the heatmap's placements (``relative``: the
placements nearly as likely caged as the heatmap's best, whatever the level of ``p_cage`` on
that object), or one of the two rules of :mod:`cagelearn.evaluation.region_rule` on a logistic
model of C_cage on ``p_cage``, the tools' clearance and the predicted Q_cl: its probability at
or above a threshold (``fitted``), or the region of the highest expected IoU under it
(``expected_iou``, the default: no threshold). For the shipped networks the model ships too
(:mod:`cagelearn.evaluation.shipped_region`, fit on val heatmaps), so the default run makes no
tuning heatmaps. With ``tune_objects`` val objects, their heatmaps, made the same way (a grid
beside a partial cage is far richer in C_cage than the sampler's configurations, to which
``p_cage`` is calibrated), choose the threshold with the best mean IoU and fit the model; every
rule is then tuned and scored on the same test heatmaps (``rules`` in the results), so the
rules compare paired. Metrics per object:
IoU of the predicted and true C_cage regions, Spearman rank correlation of the clearance
network's Q_cl with the true Q_cl inside the true region, AUROC of ``p_cage`` for the true
region, and the wall time of one heatmap (placement grid + pipeline on the collision-free
placements; also the pipeline on all ``grid^2`` placements), medians of ``repeats``.
Every heatmap (tuning and test) is kept in ``heatmaps.npz`` (:func:`save_heatmaps`), so other
region rules can be scored on the same placements without labelling them again.
"""

from __future__ import annotations

import io
import logging
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray
from scipy.stats import mannwhitneyu, spearmanr
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.caging.grid import batch_clearance, grid_resolution
from cagelearn.data.schema import atomic_write_bytes
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.region_rule import (
    MODEL_MODES,
    THRESHOLD_MODES,
    WEAK_EXPECTED_IOU,
    ExpectedIoURule,
    FittedRule,
    RegionRule,
    ThresholdRule,
    compare_rules,
    region_confidence,
    region_iou,
    rule_probability,
    tune_rules,
)
from cagelearn.evaluation.scenes import ObjectScenes, split_objects
from cagelearn.evaluation.shipped_region import (
    ShippedRegionModel,
    are_shipped,
    load_region_model,
)
from cagelearn.evaluation.timing import WORST_CASE_THRESHOLD, median_seconds
from cagelearn.evaluation.verified_region import (
    Labeller,
    RobustnessOf,
    label_arrays,
    robust_best,
    verify_region,
)
from cagelearn.geometry import WORKSPACE_HALF, Disks, signed_distance
from cagelearn.pipeline import CagePipeline
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.result import Robustness
from cagelearn.planning.robustness import planner_robustness
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import TOOL_COLOUR, draw_disks
from cagelearn.tools import ToolKind, tool_disks_per_tool

log = logging.getLogger(__name__)

FIGURE_FILE = "placement.png"
HEATMAPS_FILE = "heatmaps.npz"
CAGE_RGB = (0.42, 0.68, 0.84)  # C_cage cells of the mask panels (light blue)
COLLISION_RGB = (0.62, 0.62, 0.62)
LABELLED_RGB = (1.0, 0.93, 0.7)  # placements the verification labelled outside C_cage
OBJECT_DRAW_COLOUR = "#222222"
LABEL_CHUNK = 512  # ground-truth labels per progress step
MAX_BASE_TRIES = 20  # C_cage rows tried for a base configuration whose moved tool matters
DEFAULT_VERIFY_BUDGET = 256  # exact labels per heatmap verifying its region (task.verify_budget)


@dataclass(frozen=True, eq=False)
class PlacementGrid:
    """The last tool's placements over a ``size x size`` grid (row 0 at the top, image order).

    Attributes:
        xs, ys: cell-centre coordinates ``(size,)`` of the columns and rows (workspace units).
        tools: all tool disks of each placement, fixed tools first, ``size^2`` arrays.
        valid: ``(size, size)`` placements free of collisions and inside the workspace.
    """

    xs: NDArray[np.float64]
    ys: NDArray[np.float64]
    tools: list[Disks]
    valid: NDArray[np.bool_]


def placement_grid(
    object_disks: Disks, fixed: Disks, kind: ToolKind, theta: float, size: int,
    half: float = WORKSPACE_HALF,
) -> PlacementGrid:
    """Placements of a tool of ``kind`` at angle ``theta`` at the cell centres of a ``size``
    grid over ``[-half, half]^2`` beside the ``fixed`` tool disks ``(M, 3)``."""
    if not isinstance(size, int) or size < 2:
        raise ValueError(f"grid size must be an int >= 2, got {size!r}")
    centres = -half + (np.arange(size) + 0.5) * (2 * half / size)
    xs, ys = centres, centres[::-1]
    gx, gy = np.meshgrid(xs, ys)
    local = kind.disks((0.0, 0.0, theta))  # (k, 3) about the reference point
    placed = np.empty((size * size, local.shape[0], 3))
    placed[..., 0] = gx.reshape(-1, 1) + local[:, 0]
    placed[..., 1] = gy.reshape(-1, 1) + local[:, 1]
    placed[..., 2] = local[:, 2]
    centres_xy = placed[..., :2].reshape(-1, 2)
    gap_obj = signed_distance(centres_xy, object_disks) - placed[..., 2].reshape(-1)
    gap = gap_obj.reshape(size * size, -1).min(axis=1)
    if len(fixed):
        gap_fixed = signed_distance(centres_xy, fixed) - placed[..., 2].reshape(-1)
        gap = np.minimum(gap, gap_fixed.reshape(size * size, -1).min(axis=1))
    inside = np.all(np.abs(placed[..., :2]) + placed[..., 2:] <= half, axis=(1, 2))
    valid = (gap > 0) & inside
    tools = [np.concatenate([fixed, p]) for p in placed]
    return PlacementGrid(xs, ys, tools, valid.reshape(size, size))


@dataclass(frozen=True, eq=False)
class PlacementMaps:
    """Predicted and true maps ``(size, size)`` of one object; ``q_*`` is NaN off the region."""

    pred_cage: NDArray[np.bool_]
    pred_q: NDArray[np.float64]
    true_cage: NDArray[np.bool_]
    true_q: NDArray[np.float64]
    valid: NDArray[np.bool_]


def region_auroc(score: NDArray[np.float64], true: NDArray[np.bool_]) -> float | None:
    """AUROC of ``score`` for the ``true`` region (Mann-Whitney U; None if a class is empty)."""
    pos, neg = score[true], score[~true]
    if pos.size == 0 or neg.size == 0:
        return None
    return float(mannwhitneyu(pos, neg).statistic / (pos.size * neg.size))


def rank_correlation(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Spearman correlation of ``a`` and ``b`` (None for fewer than 3 values or a constant)."""
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(spearmanr(a, b).statistic)


@dataclass(frozen=True, eq=False)
class HeatmapArrays:
    """What :func:`save_heatmaps` keeps of a heatmap per collision-free placement ``(B,)``:
    the flat grid indices ``idx``, the pipeline's ``p_cage`` / ``q_net`` (clearance network on
    all), the tools' clearance ``eps_col`` and the labeller's error bound ``tolerance``
    (workspace units; both from the disks alone, the labeller's floats), and the labeller's
    ``in_cage`` / ``q_cl``."""

    idx: NDArray[np.int64]
    p_cage: NDArray[np.float64]
    q_net: NDArray[np.float64]
    eps_col: NDArray[np.float64]
    tolerance: NDArray[np.float64]
    in_cage: NDArray[np.bool_]
    q_cl: NDArray[np.float64]


HEATMAP_ARRAYS = tuple(f.name for f in fields(HeatmapArrays))


@dataclass(frozen=True, eq=False)
class HeatmapScene(HeatmapArrays):
    """One object's heatmap: its :class:`HeatmapArrays`, the base configuration (``row``,
    ``moved`` tool slot), the fixed tool disks, the moved tool's ``kind`` and angle, and the
    grid."""

    scene: ObjectScenes
    row: int
    moved: int
    fixed: Disks
    kind: ToolKind
    theta: float
    grid: PlacementGrid


def save_heatmaps(path: Path, heatmaps: dict[str, list[HeatmapScene]]) -> None:
    """Write the heatmaps of each split (``{split: [heatmap, ...]}``) to one ``.npz``,
    atomically: per heatmap ``<split>/<i>/<array>`` for :data:`HEATMAP_ARRAYS` (over its
    collision-free placements, flat indices ``idx`` into the grid), ``<split>/<i>/valid``
    ``(grid, grid)`` and ``<split>/<i>/object`` (the object's id)."""
    arrays: dict[str, NDArray] = {}
    for split, heats in heatmaps.items():
        for i, heat in enumerate(heats):
            key = f"{split}/{i}"
            arrays |= {f"{key}/{name}": getattr(heat, name) for name in HEATMAP_ARRAYS}
            arrays[f"{key}/valid"] = heat.grid.valid
            arrays[f"{key}/object"] = np.array(heat.scene.record.id)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


@dataclass(frozen=True, eq=False)
class StoredHeatmap(HeatmapArrays):
    """One heatmap as :func:`save_heatmaps` kept it: its :class:`HeatmapArrays`, the object's
    id and the ``(grid, grid)`` collision-free placements ``valid``."""

    object_id: str
    valid: NDArray[np.bool_]


def load_heatmaps(path: Path) -> dict[str, list[StoredHeatmap]]:
    """The heatmaps of each split in a ``heatmaps.npz`` of :func:`save_heatmaps`, in their
    order (``ValueError`` naming the file and key where one is incomplete)."""
    with np.load(path, allow_pickle=False) as kept:
        names = set(kept.files)
        splits: dict[str, int] = {}
        for name in names:
            parts = name.split("/")
            if len(parts) != 3 or not parts[1].isdigit():
                raise ValueError(f"{path} holds {name!r}, not a <split>/<i>/<array> key of "
                                 f"a heatmaps file")
            splits[parts[0]] = max(splits.get(parts[0], 0), int(parts[1]) + 1)
        heatmaps: dict[str, list[StoredHeatmap]] = {}
        for split, count in splits.items():
            heatmaps[split] = []
            for i in range(count):
                keys = [f"{split}/{i}/{a}" for a in (*HEATMAP_ARRAYS, "object", "valid")]
                missing = [k for k in keys if k not in names]
                if missing:
                    raise ValueError(f"{path} lacks {missing[0]!r}: not a complete heatmaps file")
                *arrays, obj, valid = (kept[k] for k in keys)
                heatmaps[split].append(StoredHeatmap(*arrays, str(obj), valid))
    return heatmaps


class PlacementTask:
    """Last-tool placement heatmaps on the novel (``split``) objects of ``context.data_root``.

    Args:
        n_objects: objects evaluated: those with the most partial cages (C_cage, Q_cl > 0) of
            ``n_tools`` tools (where there is a region to find).
        skip_objects: test objects of that ranking passed over first (e.g. 20: objects 21 to
            20 + ``n_objects``, fresh ones after a rule was designed on the first 20).
        n_tools: tools of the base configuration (``n - 1`` stay fixed).
        grid: placements per side (``grid^2`` per heatmap).
        threshold: ``p_cage`` at or above which a placement counts as caged (None: chosen on
            the ``tune_split`` objects' placement heatmaps, the one with the best mean IoU; with
            no ``tune_split``, the calibrated network's threshold).
        repeats: timed runs of the heatmap (median reported): the placement grid and the
            pipeline on its collision-free placements (``heatmap_s``), and the pipeline on all
            ``grid^2`` placements (``all_placements_s``).
        split: the dataset split the objects come from.
        tune_split: the split whose heatmaps choose the threshold (made as the test ones; a
            placement grid beside a partial cage is in C_cage far more often than the sampler's
            configurations, so the natural-prevalence threshold would call too little caged).
        tune_objects: heatmaps (objects of ``tune_split``) that choose the threshold or fit
            the region model; 0 (the default): none, so the model rules take the shipped
            region model (:mod:`cagelearn.evaluation.shipped_region`; the shipped networks
            only) and ``absolute`` the pipeline's threshold. With tuning heatmaps and the
            shipped networks, the shipped model's rules are scored beside the tuned ones
            (``rules``: ``<mode>_shipped``).
        threshold_mode: ``expected_iou`` (the default) or ``fitted``: the region model of
            :mod:`cagelearn.evaluation.region_rule` (the shipped one, or fit on the tuning
            heatmaps), its region of the highest expected IoU or its probability at or above
            the tuned threshold (both take no threshold); ``absolute`` (the region is ``p_cage
            >= threshold``) or ``relative`` (``p_cage >= threshold * max p_cage`` on the
            heatmap; needs a given threshold in (0, 1] or tuning heatmaps).
        verify_budget: exact grid labels spent per heatmap to verify the predicted region
            (:mod:`cagelearn.evaluation.verified_region`: the certified placements, most
            probable first, grown over their grid neighbours); 0: no verification.
    """

    def __init__(
        self, n_objects: int = 3, n_tools: int = 4, grid: int = 64, threshold: float | None = None,
        repeats: int = 3, split: str = "test", tune_split: str | None = "val",
        tune_objects: int = 0, threshold_mode: str = "expected_iou", skip_objects: int = 0,
        verify_budget: int = DEFAULT_VERIFY_BUDGET,
    ) -> None:
        if not isinstance(n_objects, int) or n_objects < 1:
            raise ValueError(f"n_objects must be a positive int, got {n_objects!r}")
        if isinstance(skip_objects, bool) or not isinstance(skip_objects, int) or skip_objects < 0:
            raise ValueError(f"skip_objects must be an int >= 0, got {skip_objects!r}")
        self.skip_objects = skip_objects
        if n_tools not in (2, 3, 4):
            raise ValueError(f"n_tools must be 2, 3 or 4, got {n_tools!r}")
        if not isinstance(repeats, int) or repeats < 1:
            raise ValueError(f"repeats must be a positive int, got {repeats!r}")
        self.n_objects, self.n_tools, self.grid = n_objects, n_tools, grid
        self.threshold, self.repeats, self.split = threshold, repeats, split
        if isinstance(tune_objects, bool) or not isinstance(tune_objects, int) or tune_objects < 0:
            raise ValueError(f"tune_objects must be an int >= 0, got {tune_objects!r}")
        self.tune_split, self.tune_objects = tune_split, tune_objects
        if threshold_mode not in THRESHOLD_MODES:
            raise ValueError(f"threshold_mode must be one of {THRESHOLD_MODES}, got "
                             f"{threshold_mode!r}")
        tunes = tune_split is not None and tune_objects > 0
        if threshold_mode == "relative" and threshold is None and not tunes:
            raise ValueError("threshold_mode='relative' needs a threshold or tuning heatmaps "
                             f"(a tune_split and tune_objects > 0), got tune_split="
                             f"{tune_split!r}, tune_objects={tune_objects!r}")
        if threshold_mode in MODEL_MODES and threshold is not None:
            raise ValueError(f"threshold_mode={threshold_mode!r} takes its rule from a region "
                             f"model, not a given threshold, got threshold={threshold!r}")
        if threshold_mode == "relative" and threshold is not None and not 0 < threshold <= 1:
            raise ValueError(f"a relative threshold must lie in (0, 1], got {threshold!r}")
        self.threshold_mode = threshold_mode
        if isinstance(verify_budget, bool) or not isinstance(verify_budget, int) \
                or verify_budget < 0:
            raise ValueError(f"verify_budget must be an int >= 0, got {verify_budget!r}")
        self.verify_budget = verify_budget

    def _partial(self, scene: ObjectScenes) -> NDArray[np.bool_]:
        """Rows of ``scene`` that are partial cages (C_cage, Q_cl > 0) of ``n_tools`` tools."""
        labels = scene.labels
        return labels.in_cage & (labels.q_cl > 0) & (scene.configs.n_tools == self.n_tools)

    def _scenes(self, context: EvalContext, split: str, n: int, skip: int = 0
                ) -> list[ObjectScenes]:
        """The ``n`` objects of ``split`` with the most partial cages of ``n_tools`` tools,
        after the ``skip`` with the most."""
        counts = {s: int(np.sum(self._partial(s))) for s in split_objects(context.data_root,
                                                                           split)}
        scenes = sorted((s for s in counts if counts[s]), key=lambda s: -counts[s])
        if not scenes:
            raise ValueError(f"no {split!r} object of {context.data_root} has a partial cage "
                             f"configuration of {self.n_tools} tools")
        if skip >= len(scenes):
            raise ValueError(f"skip_objects={skip} passes over all {len(scenes)} {split!r} "
                             f"objects of {context.data_root} with a partial cage of "
                             f"{self.n_tools} tools")
        return scenes[skip : skip + n]

    def _heatmaps(self, pipe: CagePipeline, scenes: list[ObjectScenes],
                  rng: np.random.Generator, split: str) -> list[HeatmapScene]:
        return [self._heatmap_scene(pipe, scene, rng)
                for scene in tqdm(scenes, desc=f"placement heatmaps ({split})", unit="object")]

    def run(self, context: EvalContext) -> dict[str, Any]:
        mode = self.threshold_mode
        pipe = context.pipeline(self.threshold if mode == "absolute" else None)
        tuning = self._tuning_heatmaps(context, pipe)
        rule: RegionRule
        rules = tune_rules(tuning, mode) if tuning else {}  # (no tuning with a given threshold)
        shipped = self._shipped_region_model(context, needed=mode in MODEL_MODES and not tuning)
        if shipped is not None and tuning:  # beside the rules tuned here, on the same heatmaps
            rules.update(shipped.named_rules())
        if self.threshold is not None:
            rule, source = ThresholdRule(mode, self.threshold), "given"
        elif tuning:
            rule, source = rules[mode], f"{self.tune_split} placements"
        elif shipped is not None and mode in MODEL_MODES:
            rule, source = shipped.rule(mode), "shipped region model"
        else:
            rule, source = ThresholdRule(mode, pipe.threshold), "pipeline"
        if mode == "absolute":
            pipe = pipe.with_threshold(rule.threshold)
        elif mode in MODEL_MODES:  # its features need the clearance network on every placement
            pipe = pipe.with_threshold(WORST_CASE_THRESHOLD)
        test = self.split_heatmaps(context, pipe)
        save_heatmaps(context.out_dir / HEATMAPS_FILE,
                      {self.tune_split: tuning, self.split: test} if tuning else {self.split: test})
        rows, panels = [], []
        for heat in test:
            region = rule.region(heat)
            result, panel = self._one_object(pipe, heat, region,
                                             region_confidence(rule, heat, region))
            if self.verify_budget:
                verified, panel["verified"] = self._verified(heat, rule, region, context.seed)
                result |= verified
            rows.append(result)
            panels.append(panel)
        figure = placement_figure(panels)
        save_figure(figure, context.out_dir / FIGURE_FILE)
        ious = [r["iou"] for r in rows if r["iou"] is not None]
        rhos = [r["spearman_q_cl"] for r in rows if r["spearman_q_cl"] is not None]
        results = {
            "grid": self.grid,
            "placements_per_heatmap": self.grid**2,
            "objects": rows,
            "mean_iou": float(np.mean(ious)) if ious else None,
            "mean_spearman_q_cl": float(np.mean(rhos)) if rhos else None,
            "median_heatmap_s": float(np.median([r["heatmap_s"] for r in rows])),
            "median_all_placements_s": float(np.median([r["all_placements_s"] for r in rows])),
            "figure": FIGURE_FILE,
            "heatmaps": HEATMAPS_FILE,
            "threshold": rule.threshold,
            "threshold_mode": mode,
            "threshold_source": source,
        }
        if self.verify_budget:
            results |= {
                "verify_budget": self.verify_budget,
                "mean_verified_iou": _mean_or_none([r["verified_iou"] for r in rows]),
                "median_verify_s": float(np.median([r["verify_s"] for r in rows])),
                "median_verify_labels": float(np.median([r["verify_labels"] for r in rows])),
                "mean_best_verified_robust": _mean_or_none(
                    [r["best_verified_robust"] for r in rows]),
                "mean_tightest_verified_robust": _mean_or_none(
                    [r["tightest_verified_robust"] for r in rows]),
            }
        if isinstance(rule, FittedRule | ExpectedIoURule):
            results["region_model"] = rule.model.to_dict()
        if rules:
            results["rules"] = compare_rules(rules, test)
        return results

    def split_heatmaps(self, context: EvalContext, pipe: CagePipeline) -> list[HeatmapScene]:
        """The heatmaps :meth:`run` scores: the ``split`` objects ranked ``skip_objects + 1``
        to ``skip_objects + n_objects`` by their partial cages, each beside a base
        configuration drawn from ``context.seed`` (the same seed, the same heatmaps)."""
        scenes = self._scenes(context, self.split, self.n_objects, self.skip_objects)
        return self._heatmaps(pipe, scenes, np.random.default_rng(context.seed), self.split)

    def _shipped_region_model(self, context: EvalContext, needed: bool
                              ) -> ShippedRegionModel | None:
        """The shipped region model if the context's networks are the shipped ones (None
        otherwise). If it is ``needed`` (a model rule without tuning heatmaps), other networks
        or a model fit for other weights raise ``ValueError``; if not (it is only compared),
        the latter is left out with a warning, so a run can make the heatmaps that refit it."""
        if are_shipped(context.mask_model, context.clearance_model, context.symmetry_views):
            try:
                return load_region_model()
            except (ValueError, FileNotFoundError) as error:
                if needed:
                    raise
                log.warning("the shipped region model is not compared: %s", error)
                return None
        if needed:
            raise ValueError(
                f"threshold_mode={self.threshold_mode!r} without tuning heatmaps takes the "
                f"shipped region model, fit for the shipped networks only, but models.mask="
                f"{context.mask_model}, models.clearance={context.clearance_model}, "
                f"models.symmetry_views={context.symmetry_views}: pass task.tune_objects=N "
                f"(e.g. 6){'' if self.tune_split else ' and task.tune_split=val'} to fit one "
                f"on N {self.tune_split or 'val'} heatmaps of these networks")
        return None

    def _tuning_heatmaps(self, context: EvalContext, pipe: CagePipeline) -> list[HeatmapScene]:
        """The ``tune_split`` heatmaps that choose the rule (none with a given threshold or
        ``tune_objects=0``)."""
        if self.threshold is not None or self.tune_split is None or self.tune_objects == 0:
            return []
        try:
            scenes = self._scenes(context, self.tune_split, self.tune_objects)
        except ValueError as error:  # no partial cage to tune on: keep the pipeline's
            if self.threshold_mode != "absolute":  # its threshold is a p_cage level
                alternative = " or a given threshold" if self.threshold_mode == "relative" else ""
                raise ValueError(f"threshold_mode={self.threshold_mode!r} needs tuning "
                                 f"heatmaps{alternative}: {error}") from error
            log.warning("placement threshold not tuned: %s", error)
            return []
        return self._heatmaps(pipe, scenes, np.random.default_rng([context.seed, 1]),
                              self.tune_split)

    def _heatmap(
        self, pipe: CagePipeline, obj: Disks, fixed: Disks, kind: ToolKind, theta: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """What one heatmap costs: the placement grid, then the pipeline on its collision-free
        placements (and, for a rule on the region model, their tools' clearance); ``p_cage``
        and ``q_cl`` of those."""
        grid = placement_grid(obj, fixed, kind, theta, self.grid)
        tools = [t for t, ok in zip(grid.tools, grid.valid.flat, strict=True) if ok]
        if self.threshold_mode in MODEL_MODES:
            batch_clearance(obj, tools)
        return pipe.evaluate_batch(obj, tools)

    def _base_configuration(
        self, scene: ObjectScenes, rng: np.random.Generator
    ) -> tuple[int, int]:
        """A random partial cage (C_cage, Q_cl > 0) of ``n_tools`` tools and the slot of the
        tool to move: one whose removal leaves the object outside C_cage (so its placement
        matters), else any."""
        candidates = np.flatnonzero(self._partial(scene))
        order = rng.permutation(candidates)
        for row in order[:MAX_BASE_TRIES]:
            slots = np.flatnonzero(scene.configs.kind_ids[row] >= 0)
            per_tool = tool_disks_per_tool(scene.tool_kinds, scene.configs.kind_ids[row],
                                           scene.configs.poses[row].astype(np.float64))
            rest = [np.concatenate([d for j, d in enumerate(per_tool) if j != i])
                    for i in range(len(per_tool))]
            breaking = [int(slots[i]) for i, lab in enumerate(label_batch(scene.record.disks, rest))
                        if not lab.in_cage]
            if breaking:
                return int(row), int(rng.choice(breaking))
        row = int(order[0])
        return row, int(rng.choice(np.flatnonzero(scene.configs.kind_ids[row] >= 0)))

    def _heatmap_scene(
        self, pipe: CagePipeline, scene: ObjectScenes, rng: np.random.Generator
    ) -> HeatmapScene:
        """One object's heatmap: a random C_cage base configuration, a random tool of it moved
        over the grid, the pipeline's raw outputs, the tools' clearance and the labeller's
        truth on every collision-free placement."""
        obj = scene.record.disks
        row, moved = self._base_configuration(scene, rng)
        kind_ids, poses = scene.configs.kind_ids[row], scene.configs.poses[row].astype(np.float64)
        slots = np.flatnonzero(kind_ids >= 0)
        keep = slots[slots != moved]
        fixed = np.concatenate(tool_disks_per_tool(scene.tool_kinds, kind_ids[keep], poses[keep]))
        kind = scene.tool_kinds[kind_ids[moved]]
        theta = float(poses[moved, 2])
        grid = placement_grid(obj, fixed, kind, theta, self.grid)
        idx = np.flatnonzero(grid.valid.reshape(-1))
        tools = [grid.tools[k] for k in idx]
        p_cage, q_net = pipe.with_threshold(WORST_CASE_THRESHOLD).evaluate_batch(obj, tools)
        eps_col = batch_clearance(obj, tools)  # the labeller's floats, without labelling
        tolerance = np.full(idx.size, grid_resolution(obj).tolerance)
        labels = []
        for start in range(0, idx.size, LABEL_CHUNK):
            labels += label_batch(obj, tools[start : start + LABEL_CHUNK])
        return HeatmapScene(idx, p_cage, q_net, eps_col, tolerance, *label_arrays(labels),
                            scene=scene, row=row, moved=moved, fixed=fixed, kind=kind,
                            theta=theta, grid=grid)

    def _verified(self, heat: HeatmapScene, rule: RegionRule, region: NDArray[np.bool_],
                  seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """The region verified by exact labels within ``verify_budget`` (placements ordered
        by the rule's region model, or by ``p_cage`` for a threshold rule): its metrics and
        its figure panel (the certified and the labelled maps, the best placement, chosen by
        its robustness under the planner's perturbed object poses of ``seed``)."""
        probability = rule_probability(rule, heat)
        if probability is None:
            probability = heat.p_cage
        tools = [heat.grid.tools[k] for k in heat.idx]
        label = placement_labeller(heat.scene.record.disks, tools)
        start = time.perf_counter()
        result = verify_region(probability, region, heat.idx, self.grid, label,
                               self.verify_budget)
        seconds = time.perf_counter() - start
        chosen = robust_best(result, placement_robustness(heat.scene.record.disks, tools, seed))
        best, robust, tightest = (None, None, None) if chosen is None else chosen
        shape = heat.grid.valid.shape
        iou = region_iou(result.certified, heat.in_cage)
        panel = {"certified": _scatter(heat.idx, result.certified, shape, False),
                 "labelled": _scatter(heat.idx, result.labelled, shape, False),
                 "best": None if best is None else _cell_centre(heat.grid, int(heat.idx[best])),
                 "iou": iou, "labels": result.n_labels}
        metrics = {
            "verified_region": int(result.certified.sum()),
            "verified_iou": iou,
            "verify_labels": result.n_labels,
            "verify_closed": result.closed,
            "verify_exhausted": result.exhausted,
            "verify_s": seconds,
            "best_verified_q_cl": None if best is None else float(result.q_cl[best]),
            "best_verified_placement": None if best is None else int(heat.idx[best]),
            "best_verified_robust": None if robust is None else robust.fraction_in_cage,
            "best_verified_worst_q_cl": None if robust is None else robust.worst_q_cl,
            "tightest_verified_robust": None if tightest is None else tightest.fraction_in_cage,
        }
        log.info("%s verified: %s", heat.scene.record.id, metrics)
        return metrics, panel

    def _one_object(
        self, pipe: CagePipeline, heat: HeatmapScene, region: NDArray[np.bool_],
        confidence: float | None,
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Metrics and figure panel of one object's heatmap, its predicted ``region`` (over
        the collision-free placements ``heat.idx``) and the region's expected IoU under its
        model (``confidence``; None for a threshold rule)."""
        obj, grid, idx, p_cage, q_net = heat.scene.record.disks, heat.grid, heat.idx, \
            heat.p_cage, heat.q_net
        heatmap_s = median_seconds(
            lambda: self._heatmap(pipe, obj, heat.fixed, heat.kind, heat.theta), self.repeats)
        all_s = median_seconds(lambda: pipe.evaluate_batch(obj, grid.tools), self.repeats)
        in_cage = heat.in_cage
        shape = grid.valid.shape
        maps = PlacementMaps(
            pred_cage=_scatter(idx, region, shape, False),
            pred_q=_scatter(idx, q_net, shape, np.nan),
            true_cage=_scatter(idx, in_cage, shape, False),
            true_q=_scatter(idx, heat.q_cl, shape, np.nan),
            valid=grid.valid,
        )
        iou = region_iou(maps.pred_cage, maps.true_cage)
        auroc = region_auroc(p_cage, in_cage)
        rho = rank_correlation(maps.pred_q[maps.true_cage], maps.true_q[maps.true_cage])
        result = {
            "object": heat.scene.record.id,
            "object_index": heat.scene.record.index,
            "config_row": heat.row,
            "moved_tool": heat.kind.name,
            "valid_placements": int(grid.valid.sum()),
            "true_region": int(maps.true_cage.sum()),
            "pred_region": int(maps.pred_cage.sum()),
            "iou": iou,
            "expected_iou": confidence,
            "weak_region": None if confidence is None else confidence < WEAK_EXPECTED_IOU,
            "auroc_p_cage": auroc,
            "max_p_cage": float(p_cage.max()) if p_cage.size else None,
            "spearman_q_cl": rho,
            "heatmap_s": heatmap_s,
            "all_placements_s": all_s,
        }
        log.info("%s", result)
        moved_at = heat.scene.configs.poses[heat.row, heat.moved, :2].astype(np.float64)
        panel = {"object": obj, "fixed": heat.fixed, "moved": moved_at, "maps": maps,
                 "extent": _extent(grid), "title": heat.scene.record.id, "iou": iou, "rho": rho}
        return result, panel


def placement_labeller(object_disks: Disks, tools: list[Disks]) -> Labeller:
    """The grid labeller on placements: positions into ``tools`` (each placement's tool
    disks ``(M, 3)``) to their ``(in_cage, q_cl)``."""
    def label(positions: NDArray[np.int64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        return label_arrays(label_batch(object_disks, [tools[k] for k in positions]))
    return label


def placement_robustness(object_disks: Disks, tools: list[Disks], seed: int) -> RobustnessOf:
    """The robustness of placements (positions into ``tools``) as a plan of ``seed`` measures
    its cages (:func:`cagelearn.planning.robustness.planner_robustness`), labelled on this
    process's cores."""
    def measure(positions: NDArray[np.int64]) -> list[Robustness]:
        with ThreadedLabeller(object_disks) as labeller:
            return planner_robustness(labeller, object_disks, [tools[k] for k in positions],
                                      seed)
    return measure


def _mean_or_none(values: list[float | None]) -> float | None:
    """The mean of the values that are not None (None if none is)."""
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def _scatter(idx: NDArray, values: NDArray, shape: tuple[int, int], fill: Any) -> NDArray:
    """``values`` at the flat indices ``idx`` of an array of ``shape``, ``fill`` elsewhere."""
    out = np.full(shape[0] * shape[1], fill, dtype=np.asarray(values).dtype)
    out[idx] = values
    return out.reshape(shape)


def _cell_centre(grid: PlacementGrid, flat: int) -> tuple[float, float]:
    """Workspace position (x, y) of the grid cell at flat index ``flat``."""
    row, col = divmod(flat, grid.xs.size)
    return float(grid.xs[col]), float(grid.ys[row])


def _extent(grid: PlacementGrid) -> tuple[float, float, float, float]:
    """imshow extent (left, right, bottom, top) of the grid's cells."""
    h = (grid.xs[1] - grid.xs[0]) / 2
    return (grid.xs[0] - h, grid.xs[-1] + h, grid.ys[-1] - h, grid.ys[0] + h)


def _mask_rgb(cage: NDArray[np.bool_], valid: NDArray[np.bool_]) -> NDArray[np.float64]:
    rgb = np.ones((*cage.shape, 3))
    rgb[cage] = CAGE_RGB
    rgb[~valid] = COLLISION_RGB
    return rgb


def _q_rgb(q: NDArray[np.float64], region: NDArray[np.bool_], valid: NDArray[np.bool_],
           vmin: float, vmax: float) -> NDArray[np.float64]:
    """Q_cl normalised to [0, 1] over ``[vmin, vmax]`` (viridis: dark = low Q_cl = best) inside
    ``region``, white outside, grey on collisions."""
    rgb = np.ones((*q.shape, 3))
    norm = np.clip((q - vmin) / max(vmax - vmin, 1e-9), 0, 1)
    rgb[region] = plt.get_cmap("viridis")(norm[region])[:, :3]
    rgb[~valid] = COLLISION_RGB
    return rgb


def _verified_rgb(verified: dict[str, Any], valid: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The certified placements in C_cage's colour, the others the labeller saw pale yellow."""
    rgb = np.ones((*valid.shape, 3))
    rgb[verified["labelled"]] = LABELLED_RGB
    rgb[verified["certified"]] = CAGE_RGB
    rgb[~valid] = COLLISION_RGB
    return rgb


def _draw_panel(ax: Axes, image: NDArray, panel: dict[str, Any], title: str) -> None:
    ax.imshow(image, extent=panel["extent"], interpolation="nearest")
    draw_disks(ax, panel["object"], OBJECT_DRAW_COLOUR, alpha=0.8)
    draw_disks(ax, panel["fixed"], TOOL_COLOUR, alpha=0.95)
    ax.plot(*panel["moved"], marker="x", color="red", markersize=4, mew=1)
    ax.set_xlim(panel["extent"][:2])
    ax.set_ylim(panel["extent"][2:])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=7, pad=2)


def placement_figure(panels: list[dict[str, Any]]) -> plt.Figure:
    """One row per object: predicted mask, predicted Q_cl, true mask, true Q_cl (Fig. 15),
    and where the panels carry one the verified region (its best placement a red star)."""
    columns = 5 if any("verified" in panel for panel in panels) else 4
    fig, axes = plt.subplots(len(panels), columns, figsize=(2 * columns, 2.1 * len(panels)),
                             squeeze=False)
    for ax_row, panel in zip(axes, panels, strict=True):
        m = panel["maps"]
        in_true = m.true_q[m.true_cage]
        vmin, vmax = (float(in_true.min()), float(in_true.max())) if in_true.size else (0.0, 1.0)
        iou = "n/a" if panel["iou"] is None else f"{panel['iou']:.2f}"
        rho = "n/a" if panel["rho"] is None else f"{panel['rho']:.2f}"
        _draw_panel(ax_row[0], _mask_rgb(m.pred_cage, m.valid), panel,
                    f"{panel['title']}\npredicted C_cage (IoU {iou})")
        _draw_panel(ax_row[1], _q_rgb(m.pred_q, m.pred_cage, m.valid, vmin, vmax), panel,
                    f"predicted Q_cl (Spearman {rho})")
        _draw_panel(ax_row[2], _mask_rgb(m.true_cage, m.valid), panel, "true C_cage (grid)")
        _draw_panel(ax_row[3], _q_rgb(m.true_q, m.true_cage, m.valid, vmin, vmax), panel,
                    f"true Q_cl ({vmin:.2f} dark to {vmax:.2f} yellow)")
        if "verified" in panel:
            v = panel["verified"]
            v_iou = "n/a" if v["iou"] is None else f"{v['iou']:.2f}"
            _draw_panel(ax_row[4], _verified_rgb(v, m.valid), panel,
                        f"verified C_cage (IoU {v_iou}, {v['labels']} labels)")
            if v["best"] is not None:
                ax_row[4].plot(*v["best"], marker="*", color="red", markersize=6)
    return fig
