"""``python -m benchmarks.escape_engines``: which physics engine keeps a complete cage complete?

A complete cage (Q_cl = 0) admits no escaping path, so a sound simulation never lets its object
out, and never lets an object disk sink into a tool disk. This benchmark builds a set of complete
cages of the named objects on which **both labellers agree** (grid labeller at its default and at
a fine resolution, and the rrt labeller, Alg. 1 on OMPL), shakes each ``--trials`` times at the
escape task's strength (step 2 units, t_max 10 s) in every ``--engines`` engine, and reports per
engine:

* the deepest object-tool overlap per trial, relative to the smaller radius (max and p99) and
  the trials above the tolerance (``ShakeParams.overlap_tolerance``);
* escapes of complete cages under the ``separated`` and ``literal`` tests, over all cages and over
  the cages whose opening depth (the least shrinkage of the tools that opens them, fine grid)
  exceeds the fine grid's own error bound (gates the labellers resolve);
* seconds per trial (median) and whether the same seed gave the same trajectory.

``--legacy COMMIT`` adds the pymunk simulation as it was at ``COMMIT`` (read with ``git show``
from this checkout's history: 5 substeps, Chipmunk's default slop and iterations). The cage set
is kept in ``--out``/cages.pkl: a rerun reuses it. Results: ``--out``/engines.json and .md.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import pickle
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from cagelearn.caging import label
from cagelearn.caging.grid import GridObject
from cagelearn.evaluation.escape import find_cages
from cagelearn.evaluation.escape_check import required_penetration
from cagelearn.evaluation.scenes import named_objects
from cagelearn.simulation import ShakeParams, shake_trial
from cagelearn.tools import default_tool_kinds

OBJECTS = ("disk", "clench", "cone", "balloon_animal", "hook", "washer", "pin", "hourglass",
           "duck", "drill")
FINE_CELLS = 64.0
RRT_ITERATIONS = 20_000
TESTS = ("hull", "literal", "separated")


def _split_tools(tool_kinds: list[str], poses: np.ndarray) -> list[np.ndarray]:
    kinds = {k.name: k for k in default_tool_kinds()}
    return [kinds[name].disks(pose) for name, pose in zip(tool_kinds, poses, strict=True)]


def candidate_cages(obj: Any, per_object: int, seed: int) -> list[list[np.ndarray]]:
    """Complete cages of one object by the default grid labeller: the planner's (quality
    ranking: it refines towards Q_cl = 0) and sampled ones."""
    from cagelearn.planning import plan_cages

    plan = plan_cages(obj.disks, n_proposals=2 * per_object, seed=seed, rank_by="quality",
                      a_e=obj.a_e)
    out = [_split_tools(p.tool_kinds, p.tool_poses) for p in plan.proposals
           if p.certificate.complete_cage]
    sampled = find_cages(obj, 4 * per_object, np.random.default_rng([seed, 1]), 2000, 20_000,
                         require_inside=False)
    out += [t for t, q in zip(sampled.tools, sampled.q_cl, strict=True) if q == 0]
    return out


def agreed_cages(per_object: int, seed: int) -> list[dict[str, Any]]:
    """Up to ``per_object`` complete cages per object on which the fine grid and rrt agree,
    with their opening depth (units) and the fine grid's error bound."""
    cages = []
    for obj in tqdm(named_objects(OBJECTS, seed), desc="complete cages", unit="object"):
        fine = GridObject(obj.disks, cells_per_radius=FINE_CELLS)
        kept = 0
        for tools in candidate_cages(obj, per_object, seed):
            if kept == per_object:
                break
            disks = np.concatenate(tools)
            if not (fine.label(disks).complete_cage
                    and label(obj.disks, disks, method="rrt",
                              max_iterations=RRT_ITERATIONS).complete_cage):
                continue
            opening, opens = required_penetration(fine, disks, 1.0, 0.01)
            cages.append({"object": obj.name, "object_disks": obj.disks, "tools": tools,
                          "opening": float(opening) if opens else None,
                          "fine_tolerance": float(fine.resolution.tolerance)})
            kept += 1
    return cages


@functools.cache
def _load_legacy(commit: str) -> Any:
    """The simulation module as it was at ``commit`` (a single file then)."""
    source = subprocess.run(["git", "show", f"{commit}:src/cagelearn/simulation.py"],
                            check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "legacy_simulation.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("legacy_simulation", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["legacy_simulation"] = module
    spec.loader.exec_module(module)
    return module


def _trials(engine: str, cage_index: int, cage: dict[str, Any], trials: int, seed: int,
            legacy: str | None) -> list[dict[str, Any]]:
    """Worker: ``trials`` trials of one cage in one engine (``pymunk-legacy``: the old module)."""
    rows = []
    for t in range(trials):
        rng = np.random.default_rng([seed, cage_index, t])
        start = time.perf_counter()
        if engine == "pymunk-legacy":
            old = _load_legacy(legacy)
            params = old.ShakeParams(step=2.0, t_max=10.0, substeps=5)
            rec = old.shake_trial(cage["object_disks"], cage["tools"], params, rng)
            row = {"escape_s": rec.escape_s,
                   "deepest_relative": max(rec.relative_penetration.values())}
        else:
            params = ShakeParams(step=2.0, t_max=10.0, engine=engine)
            rec = shake_trial(cage["object_disks"], cage["tools"], params, rng, TESTS)
            row = {"escape_s": rec.escape_s, "deepest_relative": rec.deepest_relative,
                   "substeps": rec.substeps}
        row.update(seconds=time.perf_counter() - start, cage=cage_index, trial=t)
        rows.append(row)
    return rows


def deterministic(engine: str, cage: dict[str, Any]) -> bool:
    """The same seed twice gives the same path of the object, step by step."""
    params = ShakeParams(step=2.0, t_max=2.0, engine=engine)
    paths = [shake_trial(cage["object_disks"], cage["tools"], params,
                         np.random.default_rng(11), snapshots=True).path for _ in range(2)]
    return bool(np.array_equal(paths[0], paths[1]))


def summarise(rows: list[dict[str, Any]], cages: list[dict[str, Any]], tolerance: float
              ) -> dict[str, Any]:
    deep = np.array([r["deepest_relative"] for r in rows])
    resolved = {i for i, c in enumerate(cages)
                if c["opening"] is None or c["opening"] > c["fine_tolerance"]}
    out: dict[str, Any] = {
        "trials": len(rows), "cages": len({r["cage"] for r in rows}),
        "overlap_max": float(deep.max()), "overlap_p99": float(np.percentile(deep, 99)),
        "overlap_median": float(np.median(deep)),
        "trials_over_tolerance": int(np.sum(deep > tolerance)),
        "median_s_per_trial": float(np.median([r["seconds"] for r in rows])),
        "resolved_cages": len(resolved),
        "resolved_trials": sum(r["cage"] in resolved for r in rows),
    }
    for test in ("literal", "separated"):
        if not any(test in r["escape_s"] for r in rows):  # the legacy module had no such test
            out[f"escaped_{test}"] = out[f"escaped_{test}_resolved"] = "—"
            continue
        escaped = [r for r in rows if r["escape_s"][test] < 10.0]
        out[f"escaped_{test}"] = len(escaped)
        out[f"escaped_{test}_resolved"] = sum(r["cage"] in resolved for r in escaped)
        out[f"escaped_{test}_cages"] = sorted({cages[r["cage"]]["object"] + f"#{r['cage']}"
                                               for r in escaped})
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", nargs="+", default=["box2d", "pymunk", "pymunk-legacy"])
    parser.add_argument("--trials", type=int, default=100, help="trials per cage (box2d)")
    parser.add_argument("--slow-trials", type=int, default=5,
                        help="trials per cage for the pymunk engines (slower)")
    parser.add_argument("--per-object", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--legacy", default="55b5993", help="commit of the old pymunk module")
    parser.add_argument("--out", type=Path, default=Path("outputs/benchmarks/escape_engines"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cache = args.out / "cages.pkl"
    if cache.exists():
        cages = pickle.loads(cache.read_bytes())
    else:
        cages = agreed_cages(args.per_object, args.seed)
        cache.write_bytes(pickle.dumps(cages))
    print(f"{len(cages)} complete cages of {len({c['object'] for c in cages})} objects "
          "(fine grid and rrt agree)")
    tolerance = ShakeParams().overlap_tolerance
    results = {}
    for engine in args.engines:
        trials = args.trials if engine == "box2d" else args.slow_trials
        start = time.perf_counter()
        with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_trials, engine, i, c, trials, args.seed, args.legacy)
                       for i, c in enumerate(cages)]
            rows = [row for f in tqdm(futures, desc=engine, unit="cage") for row in f.result()]
        results[engine] = summarise(rows, cages, tolerance)
        results[engine]["wall_s"] = time.perf_counter() - start
        if engine != "pymunk-legacy":
            results[engine]["deterministic"] = all(deterministic(engine, c) for c in cages[:3])
        print(engine, json.dumps(results[engine]), flush=True)
    info = {"cages": [{k: v for k, v in c.items() if k not in ("object_disks", "tools")}
                      for c in cages], "engines": results, "tolerance": tolerance}
    (args.out / "engines.json").write_text(json.dumps(info, indent=1))
    lines = ["| engine | trials (cages) | overlap max / p99 / median (rel.) | trials over "
             f"{tolerance:g} | escaped: literal / separated | of them from resolved cages | "
             "median s / trial | same seed, same path |", "|---|---|---|---|---|---|---|---|"]
    for engine, r in results.items():
        lines.append(
            f"| {engine} | {r['trials']} ({r['cages']}) | {r['overlap_max']:.3f} / "
            f"{r['overlap_p99']:.3f} / {r['overlap_median']:.4f} | {r['trials_over_tolerance']} |"
            f" {r['escaped_literal']} / {r['escaped_separated']} | "
            f"{r['escaped_literal_resolved']} / {r['escaped_separated_resolved']} of "
            f"{r['resolved_trials']} | {r['median_s_per_trial']:.3f} | "
            f"{r.get('deterministic', '—')} |")
    (args.out / "engines.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
