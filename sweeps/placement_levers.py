"""``python -m sweeps.placement_levers HEATMAPS.npz [...] --out OUT``: what a placement region
rule can still gain on the shipped networks' outputs, by cross-validation over heatmaps.

The heatmaps are files of ``python -m sweeps.placement_heatmaps`` (or eval runs'
``heatmaps.npz``; every split is read), all of them treated as one pool of heatmaps to tune on.
Every figure is a mean IoU with the true region over the heatmaps (95 % t interval):

* ``shipped``: the shipped region model's expected-IoU region (``task=placement``'s default);
* ceilings, which read the truth: ``oracle_size`` (the shipped model's ``|true|`` most probable
  placements) and ``oracle_best_k`` (its best top-``k`` region for any ``k``);
* levers, each scored by ``--folds``-fold cross-validation over the heatmaps and compared,
  paired, with ``refit`` (the four-feature region model refit on the other folds; its own
  paired difference is against ``shipped``):
  ``quadratic`` (the features' squares and products added), ``collision_distance`` (log of 1 +
  the grid distance to the nearest placement in collision), ``top_distance`` (log of 1 + the
  distance to the shipped model's most probable placement), ``neighbour_max`` (the shipped
  logit's 3 x 3 maximum), all on the expected-IoU region; ``size_correction`` (the shipped
  model's top-``k`` with ``log k`` the expected-IoU region's plus a ridge regression, on
  heatmap-level statistics, of the log ratio of the best ``k`` to it); and, with ``--cnn``,
  ``grid_cnn`` (:class:`RegionNet`, a small convolutional correction to the shipped logit that
  sees the whole grid).

Writes ``OUT/placement_levers.json`` and ``OUT/placement_levers.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from scipy import ndimage
from torch import nn

from cagelearn.evaluation.placement import StoredHeatmap, load_heatmaps
from cagelearn.evaluation.region_rule import (
    RegionModel,
    expected_iou,
    expected_iou_region,
    fit_region_model,
    heatmap_features,
    region_iou,
)
from cagelearn.evaluation.shipped_region import load_region_model
from sweeps.placement_rules import interval_text, mean_interval, paired_interval

FEATURE_LEVERS = ("quadratic", "collision_distance", "top_distance", "neighbour_max")
SIZE_RIDGE = 1.0  # on the standardised heatmap statistics of the size correction
INVALID_LOGIT = -10.0  # the CNN's shipped-logit channel on placements in collision
LOGIT_CLIP = 12.0


def shipped_logit(heat: StoredHeatmap, model: RegionModel) -> NDArray[np.float64]:
    """The region model's logit ``(B,)`` on a heatmap's collision-free placements."""
    return (heatmap_features(heat) - model.mean) / model.scale @ model.weights + model.bias


def _on_grid(heat: StoredHeatmap, values: NDArray, fill: float) -> NDArray[np.float64]:
    g = heat.valid.shape[0]
    grid = np.full(g * g, fill)
    grid[heat.idx] = values
    return grid.reshape(g, g)


def lever_features(heat: StoredHeatmap, lever: str, model: RegionModel) -> NDArray[np.float64]:
    """The four region-model features ``(B, 4)`` and, for a lever of :data:`FEATURE_LEVERS`,
    its extra columns."""
    base = heatmap_features(heat)
    if lever == "refit":
        return base
    if lever == "quadratic":
        z = (base - model.mean) / model.scale
        return np.column_stack([base] + [z[:, i] * z[:, j] for i in range(4) for j in range(i, 4)])
    if lever == "collision_distance":
        distance = ndimage.distance_transform_edt(heat.valid).reshape(-1)[heat.idx]
        return np.column_stack([base, np.log1p(distance)])
    g = heat.valid.shape[0]
    logit = shipped_logit(heat, model)
    if lever == "top_distance":
        top_row, top_col = divmod(int(heat.idx[np.argmax(logit)]), g)
        rows, cols = np.divmod(heat.idx, g)
        return np.column_stack([base, np.log1p(np.hypot(rows - top_row, cols - top_col))])
    if lever == "neighbour_max":
        grid = _on_grid(heat, logit, INVALID_LOGIT)
        return np.column_stack([base, ndimage.maximum_filter(grid, 3).reshape(-1)[heat.idx]])
    raise ValueError(f"unknown lever {lever!r}")


def top_k_ious(probability: NDArray[np.float64], truth: NDArray[np.bool_]) -> NDArray[np.float64]:
    """IoU ``(B,)`` of the ``k`` most probable placements with the truth, ``k = 1..B``."""
    hits = np.cumsum(truth[np.argsort(-probability, kind="stable")])
    return hits / (np.arange(1, truth.size + 1) + truth.sum() - hits)


def size_statistics(probability: NDArray[np.float64]) -> NDArray[np.float64]:
    """Heatmap-level statistics of the size correction: log of the expected-IoU region's size,
    of the summed probability, of the collision-free placements and of those above 1/2, the
    top logit and the region's expected IoU."""
    region = expected_iou_region(probability)
    top = float(np.clip(probability.max(), 1e-9, 1 - 1e-9))
    return np.array([np.log(region.sum()), np.log(probability.sum()), np.log(probability.size),
                     np.log1p((probability > 0.5).sum()), np.log(top / (1 - top)),
                     expected_iou(probability, region)])


class RegionNet(nn.Module):
    """Dilated 3 x 3 convolutions over a heatmap's maps (:func:`grid_maps`); a
    zero-initialised correction to the shipped logit (channel 0), so it starts as the shipped
    model."""

    def __init__(self, channels: int = 16, dilations: tuple[int, ...] = (1, 2, 4, 8, 1)):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = 6
        for d in dilations:
            layers += [nn.Conv2d(c_in, channels, 3, padding=d, dilation=d), nn.ReLU()]
            c_in = channels
        self.body = nn.Sequential(*layers)
        self.head = nn.Conv2d(channels, 1, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(N, G, G)`` of maps ``(N, 6, G, G)``."""
        return x[:, 0] + self.head(self.body(x))[:, 0]


def grid_maps(heat: StoredHeatmap, model: RegionModel) -> NDArray[np.float32]:
    """The CNN's input ``(6, G, G)``: the shipped logit, the four standardised features and
    the collision-free mask (features 0 in collision)."""
    g = heat.valid.shape[0]
    z = (heatmap_features(heat) - model.mean) / model.scale
    maps = np.zeros((6, g * g), dtype=np.float32)
    maps[0] = INVALID_LOGIT
    maps[0, heat.idx] = np.clip(shipped_logit(heat, model), -LOGIT_CLIP, LOGIT_CLIP)
    maps[1:5, heat.idx] = z.T
    maps[5, heat.idx] = 1.0
    return maps.reshape(6, g, g)


def symmetry(x: torch.Tensor, k: int) -> torch.Tensor:
    """The ``k``-th (0..7) of the square's symmetries on the last two axes."""
    x = torch.rot90(x, k % 4, dims=(-2, -1))
    return torch.flip(x, dims=(-1,)) if k >= 4 else x


def inverse_symmetry(k: int) -> int:
    """The index of the inverse of :func:`symmetry` ``k``."""
    return (4 - k) % 4 if k < 4 else k


def train_cnn(heats: list[StoredHeatmap], model: RegionModel, seed: int, steps: int,
              channels: int, batch: int = 8, lr: float = 1e-3) -> RegionNet:
    """A :class:`RegionNet` trained by BCE on the collision-free placements of ``heats``
    (one grid size), a random symmetry per batch, AdamW with a cosine schedule, seeded."""
    generator = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    net = RegionNet(channels)
    optimiser = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, steps)
    x_all = torch.as_tensor(np.stack([grid_maps(h, model) for h in heats]))
    y_all = torch.as_tensor(np.stack([_on_grid(h, h.in_cage, 0.0) for h in heats]),
                            dtype=torch.float32)
    m_all = torch.as_tensor(np.stack([h.valid for h in heats]))
    loss = nn.BCEWithLogitsLoss(reduction="sum")
    for _ in range(steps):
        pick = torch.randint(0, len(heats), (batch,), generator=generator)
        k = int(torch.randint(0, 8, (1,), generator=generator))
        x, y, m = (symmetry(a[pick], k) for a in (x_all, y_all, m_all))
        value = loss(net(x)[m], y[m]) / m.sum().clamp(min=1)
        optimiser.zero_grad()
        value.backward()
        optimiser.step()
        schedule.step()
    return net.eval()


def cnn_probability(net: RegionNet, heat: StoredHeatmap, model: RegionModel
                    ) -> NDArray[np.float64]:
    """The CNN's ``P(C_cage)`` ``(B,)`` on a heatmap's collision-free placements, averaged over
    the 8 symmetries."""
    x = torch.as_tensor(grid_maps(heat, model))[None]
    with torch.no_grad():
        p = torch.stack([symmetry(torch.sigmoid(net(symmetry(x, k))), inverse_symmetry(k))
                         for k in range(8)]).mean(0)[0]
    return p.reshape(-1).numpy().astype(np.float64)[heat.idx]


def cross_validate(heats: list[StoredHeatmap], model: RegionModel, shipped: list[NDArray],
                   curves: list[NDArray], folds: int, seed: int, cnn_steps: int = 0,
                   cnn_channels: int = 16) -> dict[str, list[float | None]]:
    """Per lever, the IoU of each heatmap when the lever was fit on the other folds;
    ``shipped``: the shipped ``model``'s probabilities per heatmap, ``curves`` their
    :func:`top_k_ious`."""
    fold = np.random.default_rng(seed).permutation(len(heats)) % folds
    levers = ("refit", *FEATURE_LEVERS)
    features = {lever: [lever_features(h, lever, model) for h in heats] for lever in levers}
    stats = np.stack([size_statistics(p) for p in shipped])
    best_log_ratio = np.array([np.log(np.argmax(c) + 1) for c in curves]) - stats[:, 0]
    ious: dict[str, list[float | None]] = {name: [None] * len(heats)
                                           for name in (*levers, "size_correction")}
    if cnn_steps:
        ious["grid_cnn"] = [None] * len(heats)
    for f in range(folds):
        fit, held = np.flatnonzero(fold != f), np.flatnonzero(fold == f)
        for lever in levers:
            fitted = fit_region_model([features[lever][i] for i in fit],
                                      [heats[i].in_cage for i in fit])
            for i in held:
                region = expected_iou_region(fitted.probability(features[lever][i]))
                ious[lever][i] = region_iou(region, heats[i].in_cage)
        mean, scale = stats[fit].mean(0), stats[fit].std(0) + 1e-12
        a = np.column_stack([(stats[fit] - mean) / scale, np.ones(fit.size)])
        w = np.linalg.solve(a.T @ a + SIZE_RIDGE * np.diag([1.0] * stats.shape[1] + [0.0]),
                            a.T @ best_log_ratio[fit])
        for i in held:
            log_k = stats[i, 0] + np.append((stats[i] - mean) / scale, 1.0) @ w
            k = int(np.clip(np.round(np.exp(log_k)), 1, curves[i].size))
            ious["size_correction"][i] = float(curves[i][k - 1])
        if cnn_steps:
            net = train_cnn([heats[i] for i in fit], model, seed + f, cnn_steps, cnn_channels)
            for i in held:
                ious["grid_cnn"][i] = region_iou(
                    expected_iou_region(cnn_probability(net, heats[i], model)), heats[i].in_cage)
    return ious


def levers(heats: list[StoredHeatmap], folds: int = 5, seed: int = 0, cnn_steps: int = 0,
           cnn_channels: int = 16) -> dict[str, Any]:
    """The figures of the module docstring: ``{name: {mean, low, high[, minus, minus_what,
    minus_shipped]}}`` plus each heatmap's IoUs (``iou``)."""
    model = load_region_model().model
    shipped_p = [model.probability(heatmap_features(h)) for h in heats]
    per = {"shipped": [region_iou(expected_iou_region(p), h.in_cage)
                       for p, h in zip(shipped_p, heats, strict=True)]}
    curves = [top_k_ious(p, h.in_cage) for p, h in zip(shipped_p, heats, strict=True)]
    per["oracle_size"] = [float(c[int(h.in_cage.sum()) - 1]) for c, h in
                          zip(curves, heats, strict=True)]
    per["oracle_best_k"] = [float(c.max()) for c in curves]
    per |= cross_validate(heats, model, shipped_p, curves, folds, seed, cnn_steps,
                          cnn_channels)
    rows: dict[str, Any] = {}
    for name, values in per.items():
        rows[name] = mean_interval(values)
        against = {"refit": "shipped", "shipped": None, "oracle_size": "shipped",
                   "oracle_best_k": "shipped"}.get(name, "refit")
        if against:
            rows[name] |= {"minus_what": against,
                           "minus": paired_interval(values, per[against])}
        if against == "refit":  # the cross-validated levers, also against the default
            rows[name]["minus_shipped"] = paired_interval(values, per["shipped"])
    return {"n": len(heats), "folds": folds, "seed": seed, "cnn_steps": cnn_steps,
            "median_true_region": float(np.median([h.in_cage.sum() for h in heats])),
            "rows": rows, "iou": per, "objects": [h.object_id for h in heats]}


def report(results: dict[str, Any]) -> str:
    """The markdown table of :func:`levers`' results."""
    lines = [f"{results['n']} heatmaps (median true region {results['median_true_region']:.0f} "
             f"placements), {results['folds']}-fold cross-validation", "",
             "| rule | mean IoU [95 %] | paired difference | vs shipped |", "|---|---|---|---|"]
    for name, row in results["rows"].items():
        diff = f"{interval_text(row['minus'])} vs {row['minus_what']}" if "minus" in row else ""
        shipped = interval_text(row["minus_shipped"]) if "minus_shipped" in row else ""
        lines.append(f"| {name} | {row['mean']:.3f} [{row['low']:.3f}, {row['high']:.3f}] "
                     f"| {diff} | {shipped} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("heatmaps", type=Path, nargs="+")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cnn", type=int, default=0, metavar="STEPS",
                        help="also cross-validate the grid CNN, trained this many steps")
    parser.add_argument("--cnn-channels", type=int, default=16)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.folds < 2:
        raise SystemExit(f"--folds must be at least 2, got {args.folds}")
    heats = [h for path in args.heatmaps for split in load_heatmaps(path).values() for h in split]
    if len(heats) < args.folds:
        raise SystemExit(f"{len(heats)} heatmaps cannot make {args.folds} folds")
    results = levers(heats, args.folds, args.seed, args.cnn, args.cnn_channels)
    results["heatmaps"] = [str(p) for p in args.heatmaps]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "placement_levers.json").write_text(json.dumps(results, indent=2) + "\n")
    text = report(results)
    (args.out / "placement_levers.md").write_text(text)
    print(text, end="")
    return results


if __name__ == "__main__":
    main()
