"""Cage proposals for one user object: ``python eval.py task=acquisition query=PATH``.

The planner (:mod:`cagelearn.planning`) searches and verifies by default; the paper's
retrieval-only proposals (the closest known objects' cages, transferred) stay available. Both
write ``proposals.json`` (the object, how its file maps to the workspace, the proposals best
first with their certificates) and ``proposals.png`` (drawn by :mod:`cagelearn.plotting.raster`:
this module loads no matplotlib).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cagelearn.geometry import Disks
from cagelearn.planning import PlanResult
from cagelearn.planning.inputs import ObjectQuery
from cagelearn.plotting import raster

N_SHOWN = 3
"""Proposals drawn in ``proposals.png``."""


def write_json_atomically(path: Path, content: Mapping[str, Any]) -> Path:
    """``content`` as indented JSON at ``path``, written to a temporary file first and renamed,
    so that a reader never sees half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(content, indent=2) + "\n")
    os.replace(tmp, path)
    return path


def query_header(query: ObjectQuery) -> dict[str, Any]:
    """The object part of ``proposals.json``."""
    header: dict[str, Any] = {
        "query": query.path,
        "units": "workspace units (the 64 x 64 workspace, one unit = one network-input pixel)",
        "input_frame": query.frame(),
        "object_disks": query.disks.tolist(),
        "a_e": query.a_e,
    }
    if query.photo is not None:
        header["origin_px"] = list(query.photo.origin)
        header["pixels_per_unit"] = query.photo.pixels_per_unit
    return header


def plan_caption(entry: Mapping[str, Any]) -> str:
    """A short caption of one ``proposals.json`` entry."""
    cert = entry.get("certificate")
    if cert is None:
        return f"#{entry.get('rank', '?')}: not verified"
    text = (f"#{entry['rank']}: Q_cl {cert['q_cl']:.2f}, eps_col {cert['eps_col']:.2f}"
            if entry.get("verified") else f"unverified: Q_cl {cert['q_cl']:.2f}")
    rob = entry.get("robustness")
    if rob:
        text += f", {rob['n_in_cage']}/{rob['n_poses']} poses"
    hold = entry.get("hold_rate")
    if hold:
        text += f"\nholds {hold['held']}/{hold['trials']} shakes" + (" (weak)" if entry.get("weak")
                                                                    else "")
    return text


def proposals_figure(query: ObjectQuery, tool_disks: Sequence[Disks], captions: Sequence[str]
                     ) -> raster.Image:
    """The first proposals side by side, each under its caption: on the photo (images; the
    view widens where tools reach past its border) or in the workspace (meshes, polygons,
    disks); the object alone, "no verified cage", when there is none."""
    tools = [np.asarray(t, dtype=np.float64).reshape(-1, 3) for t in tool_disks]
    shown = tools or [np.zeros((0, 3))]
    if query.photo is not None:
        lo, hi = raster.photo_extent(query.photo, tools)
        panels = [raster.photo_panel(query.photo, t, lo, hi) for t in shown]
    else:
        panels = [raster.workspace_panel(query.disks, t) for t in shown]
    texts = list(captions) if tools else ["no verified cage"]
    return raster.side_by_side([raster.captioned(p, c) for p, c in
                                zip(panels, texts, strict=True)])


def plan_document(query: ObjectQuery, result: PlanResult, settings: Mapping[str, Any]
                  ) -> dict[str, Any]:
    """The content of the planner's ``proposals.json`` (schema:
    :mod:`cagelearn.planning.schema`): the object, the planner's settings and its result."""
    return {**query_header(query), "proposer": "planner", "settings": dict(settings),
            **result.to_dict()}


def write_plan(out_dir: Path, query: ObjectQuery, result: PlanResult,
               settings: Mapping[str, Any]) -> dict[str, Any]:
    """``proposals.json`` and ``proposals.png`` of the planner's ``result``; returns the summary
    for ``results.json``."""
    plan = plan_document(query, result, settings)
    shown = plan["proposals"][:N_SHOWN] or plan["unverified"][:N_SHOWN]
    figure = raster.write_png(
        proposals_figure(query, [np.asarray(e["tool_disks"]) for e in shown],
                         [plan_caption(e) for e in shown]),
        out_dir / "proposals.png")
    path = write_json_atomically(out_dir / "proposals.json", plan)  # last: the result
    best = plan["proposals"][0] if plan["proposals"] else None
    return {
        "query": query.path,
        "proposer": "planner",
        "n_proposals": len(plan["proposals"]),
        "reason": result.reason,
        "best": None if best is None else {k: best[k] for k in
                                            ("certificate", "robustness", "hold_rate", "weak",
                                             "provenance")},
        "stats": plan["stats"],
        "files": [path.name, figure.name],
    }
