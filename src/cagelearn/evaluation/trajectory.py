"""``task=trajectory`` (paper Sec. 8.2, Fig. 14): the pipeline along caging-tool trajectories.

Two reference trajectories around named objects (the paper's first is an hourglass, novel to
the networks):

* ``parallel``: two parallel long bars, horizontal, one on each side of the object. The pair
  slides down across the object's middle while closing in on it (gap ``gap_far`` to
  ``gap_near``) and opening again: the bars sweep through the object's waist.
* ``four_tools``: four tools (short bars and disks, alternating) on the diagonals close in on
  the object while turning about it by ``swirl`` radians; the gap shrinks continuously from
  ``gap_far`` to ``gap_near``.

Each tool's position along its path is solved so that its clearance to the object is the gap
asked for. At every step the pipeline gives ``p_cage`` and Q_cl (``-1`` where not caged), the
grid labeller the ground truth. Metrics: mask agreement, the lag (steps) of the predicted C_cage
onset, continuity (mean absolute step change of the prediction, beside the ground truth's), and
the offset of the clearance network's Q_cl from the true Q_cl on the true C_cage steps.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from cagelearn.caging import label_batch
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.scenes import NamedObject, named_objects
from cagelearn.evaluation.timing import WORST_CASE_THRESHOLD
from cagelearn.geometry import WORKSPACE_HALF, Disks, signed_distance
from cagelearn.pipeline import NOT_CAGED
from cagelearn.plotting.io import save_figure
from cagelearn.plotting.scene import TOOL_COLOUR, draw_disks, draw_scene
from cagelearn.tools import ToolKind, default_tool_kinds, tools_to_disks

log = logging.getLogger(__name__)

FIGURE_FILE = "trajectory.png"
SCENARIOS = ("parallel", "four_tools")
RAY_STEP = 0.01  # resolution (workspace units) of the gap search along a tool's approach ray
PRED_COLOUR, TRUE_COLOUR = "#ff7f0e", "#1f77b4"  # the paper's: predictions orange, truth blue


@dataclass(frozen=True, eq=False)
class ToolTrajectory:
    """Tools moving together: ``kinds`` ``(n,)`` and poses ``(steps, n, 3)`` (x, y, theta)."""

    kinds: tuple[ToolKind, ...]
    poses: NDArray[np.float64]

    def tool_disks(self, step: int) -> Disks:
        """All tool disks ``(M, 3)`` at ``step``."""
        return tools_to_disks(self.kinds, np.arange(len(self.kinds)), self.poses[step])


def place_at_gap(
    object_disks: Disks, kind: ToolKind, theta: float, start: NDArray[np.float64],
    towards: NDArray[np.float64], gap: float,
) -> NDArray[np.float64]:
    """The reference point on the segment ``start -> towards`` where a tool of ``kind`` at angle
    ``theta``, coming from ``start``, first has clearance ``gap`` (> 0) to the object (``start``
    itself if it is already that close)."""
    length = float(np.hypot(*(towards - start)))
    t = np.arange(0.0, length, RAY_STEP)
    u = (towards - start) / length
    local = kind.disks((0.0, 0.0, theta))
    centres = start + t[:, None, None] * u + local[None, :, :2]  # (T, k, 2)
    gaps = (signed_distance(centres, object_disks) - local[:, 2]).min(axis=1)
    reached = np.flatnonzero(gaps <= gap)
    return start + (t[max(reached[0] - 1, 0)] if reached.size else t[-1]) * u


def parallel_trajectory(
    obj: NamedObject, steps: int, gap_far: float, gap_near: float,
) -> ToolTrajectory:
    """Two horizontal long bars either side of the object: they slide from ``+h`` to ``-h``
    (``h`` = a quarter of the object's height) while the gap goes ``gap_far -> gap_near ->
    gap_far``."""
    kind = next(k for k in default_tool_kinds() if k.name == "long_bar")
    lo, hi = obj.disks[:, 1].min(), obj.disks[:, 1].max()
    mid, h = (lo + hi) / 2, (hi - lo) / 4
    s = np.linspace(0.0, 1.0, steps)
    ys = mid + h * (1 - 2 * s)
    gaps = gap_near + (gap_far - gap_near) * np.abs(1 - 2 * s)
    poses = np.zeros((steps, 2, 3))
    for k, (y, gap) in enumerate(zip(ys, gaps, strict=True)):
        for j, side in enumerate((-1.0, 1.0)):
            start = np.array([side * (WORKSPACE_HALF - kind.half_extent), y])
            poses[k, j, :2] = place_at_gap(obj.disks, kind, 0.0, start, np.array([0.0, y]), gap)
    return ToolTrajectory((kind, kind), poses)


def four_tool_trajectory(
    obj: NamedObject, steps: int, gap_far: float, gap_near: float, swirl: float,
) -> ToolTrajectory:
    """Four tools (short bar, disk, short bar, disk) on the diagonals, turning about the object
    centre by ``swirl`` radians while the gap shrinks from ``gap_far`` to ``gap_near``; bars lie
    tangentially."""
    kinds = {k.name: k for k in default_tool_kinds()}
    order = (kinds["short_bar"], kinds["disk"], kinds["short_bar"], kinds["disk"])
    centre = (obj.disks[:, :2].min(axis=0) + obj.disks[:, :2].max(axis=0)) / 2
    reach = WORKSPACE_HALF - max(k.half_extent for k in order)
    s = np.linspace(0.0, 1.0, steps)
    poses = np.zeros((steps, 4, 3))
    for k in range(steps):
        gap = gap_far + (gap_near - gap_far) * s[k]
        for j, kind in enumerate(order):
            phi = np.pi / 4 + j * np.pi / 2 + swirl * s[k]
            u = np.array([np.cos(phi), np.sin(phi)])
            theta = (phi + np.pi / 2) % np.pi
            start = centre + u * reach / np.abs(u).max()
            poses[k, j, :2] = place_at_gap(obj.disks, kind, theta, start, centre, gap)
            poses[k, j, 2] = theta
    return ToolTrajectory(order, poses)


def mean_step_change(values: NDArray[np.float64], valid: NDArray[np.bool_]) -> float | None:
    """Mean ``|v[t+1] - v[t]|`` over consecutive steps that are both ``valid`` (None if none)."""
    both = valid[1:] & valid[:-1]
    return float(np.mean(np.abs(np.diff(values))[both])) if both.any() else None


def onset_lag(pred: NDArray[np.bool_], true: NDArray[np.bool_]) -> int | None:
    """Steps from the first true C_cage step to the first predicted one (None if either never
    happens)."""
    if not pred.any() or not true.any():
        return None
    return int(np.argmax(pred) - np.argmax(true))


class TrajectoryTask:
    """The pipeline along the ``parallel`` and ``four_tools`` trajectories (module docstring).

    Args:
        scenarios: ``{name: shape}``, ``name`` in ``SCENARIOS``, ``shape`` a named shape.
        steps: configurations per trajectory.
        gap_far, gap_near: largest and smallest tool-object clearance along a trajectory
            (workspace units).
        swirl: turn of the four tools about the object over the trajectory (radians).
        threshold: ``p_cage`` at or above which a configuration counts as caged (None: the
            calibrated network's threshold, chosen on val).
    """

    def __init__(
        self, scenarios: dict[str, str] | None = None, steps: int = 80, gap_far: float = 6.0,
        gap_near: float = 1.0, swirl: float = 0.8, threshold: float | None = None,
    ) -> None:
        self.scenarios = dict(scenarios or {"parallel": "hourglass", "four_tools": "clench"})
        unknown = set(self.scenarios) - set(SCENARIOS)
        if unknown:
            raise ValueError(f"unknown trajectory scenarios {sorted(unknown)}; "
                             f"choose from {SCENARIOS}")
        if not isinstance(steps, int) or steps < 2:
            raise ValueError(f"steps must be an int >= 2, got {steps!r}")
        if not 0 < gap_near < gap_far:
            raise ValueError(f"need 0 < gap_near < gap_far, got {gap_near!r}, {gap_far!r}")
        self.steps, self.gap_far, self.gap_near = steps, gap_far, gap_near
        self.swirl, self.threshold = swirl, threshold

    def trajectory(self, name: str, obj: NamedObject) -> ToolTrajectory:
        """The trajectory of scenario ``name`` around ``obj``."""
        if name == "parallel":
            return parallel_trajectory(obj, self.steps, self.gap_far, self.gap_near)
        return four_tool_trajectory(obj, self.steps, self.gap_far, self.gap_near, self.swirl)

    def run(self, context: EvalContext) -> dict[str, Any]:
        pipe = context.pipeline(self.threshold)
        worst = pipe.with_threshold(WORST_CASE_THRESHOLD)
        objects = named_objects(list(self.scenarios.values()), context.seed)
        results, panels = {}, []
        items = list(zip(self.scenarios, objects, strict=True))
        for name, obj in tqdm(items, desc="trajectories", unit="trajectory"):
            traj = self.trajectory(name, obj)
            tools = [traj.tool_disks(k) for k in range(self.steps)]
            p_cage, q_pipe = pipe.evaluate_batch(obj.disks, tools)
            q_net = worst.evaluate_batch(obj.disks, tools)[1]
            labels = label_batch(obj.disks, tools)
            true_cage = np.array([lab.in_cage for lab in labels])
            q_true = np.array([lab.q_cl for lab in labels])
            pred_cage = p_cage >= pipe.threshold
            diff = (q_net - q_true)[true_cage]
            results[name] = {
                "object": obj.name,
                "steps": self.steps,
                "true_cage_steps": int(true_cage.sum()),
                "pred_cage_steps": int(pred_cage.sum()),
                "mask_agreement": float(np.mean(pred_cage == true_cage)),
                "mask_onset_lag_steps": onset_lag(pred_cage, true_cage),
                "p_cage_mean_step_change": mean_step_change(p_cage, np.ones(self.steps, bool)),
                "q_cl_pred_mean_step_change": mean_step_change(q_pipe, pred_cage),
                "q_cl_true_mean_step_change": mean_step_change(q_true, true_cage),
                "q_cl_mean_offset": float(diff.mean()) if diff.size else None,
                "q_cl_mean_abs_offset": float(np.abs(diff).mean()) if diff.size else None,
            }
            log.info("%s: %s", name, results[name])
            panels.append((name, obj, traj, p_cage, q_pipe, true_cage,
                           np.where(true_cage, q_true, NOT_CAGED)))
        save_figure(trajectory_figure(panels, pipe.threshold), context.out_dir / FIGURE_FILE)
        return {"trajectories": results, "figure": FIGURE_FILE}


def trajectory_figure(panels: list[tuple], threshold: float) -> plt.Figure:
    """One row per trajectory: the scene with the tool paths, the mask along it (predicted
    ``p_cage`` and truth), and Q_cl along it (-1: not in C_cage), like the paper's Fig. 14."""
    fig, axes = plt.subplots(len(panels), 3, figsize=(9, 2.8 * len(panels)), squeeze=False,
                             gridspec_kw={"width_ratios": [1, 1.4, 1.4]})
    for (ax_scene, ax_mask, ax_q), panel in zip(axes, panels, strict=True):
        name, obj, traj, p_cage, q_pipe, true_cage, q_true = panel
        steps = np.arange(len(p_cage))
        draw_scene(ax_scene, obj.disks, traj.tool_disks(len(steps) - 1), polygon=obj.polygon,
                   title=f"{name}: {obj.name}")
        draw_disks(ax_scene, traj.tool_disks(0), TOOL_COLOUR, alpha=0.25)
        for j in range(len(traj.kinds)):
            ax_scene.plot(traj.poses[:, j, 0], traj.poses[:, j, 1], color=TOOL_COLOUR, lw=0.8)
        ax_mask.step(steps, true_cage.astype(float), where="mid", color=TRUE_COLOUR,
                     label="in C_cage (grid)")
        ax_mask.plot(steps, p_cage, color=PRED_COLOUR, label="p_cage (CageMaskNN)")
        ax_mask.axhline(threshold, color="grey", lw=0.5, ls=":")
        ax_mask.set_ylim(-0.05, 1.05)
        ax_mask.set_xlabel("step", fontsize=7)
        ax_mask.set_title("mask along the trajectory", fontsize=8)
        ax_q.plot(steps, q_true, color=TRUE_COLOUR, marker=".", ms=2, lw=0.8, label="grid")
        ax_q.plot(steps, q_pipe, color=PRED_COLOUR, marker=".", ms=2, lw=0.8, label="pipeline")
        ax_q.set_xlabel("step", fontsize=7)
        ax_q.set_title("Q_cl along the trajectory (-1: not in C_cage)", fontsize=8)
        for ax in (ax_mask, ax_q):
            ax.tick_params(labelsize=6)
            ax.legend(fontsize=6, loc="upper right")
    return fig
