"""The fast grid flood against the reference kernel: the same labels, bit for bit, and datasets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_grid_labeller import BLOB, DISK, bar_object, bottle_trap, ring, segment_disks

from cagelearn.caging import label_batch
from cagelearn.caging.grid import GridObject, batch_clearance
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import clearance
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import library_shape
from cagelearn.tools import default_tool_kinds
from data_gen.params import GenerationParams
from data_gen.runner import generate

N_SAMPLED = 400  # PC-band configurations per object; band configurations hold most cages


def fixed_set() -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """(object, tool sets) pairs: sampled PC-band and PC-general configurations of two library
    objects (seeded), and constructed scenes: complete cages, collisions, a gate, tools on one
    side, and symmetric rings (equal values, where the fast flood hands over to the reference)."""
    kinds = default_tool_kinds()
    scenes = []
    for index in (1, 4):
        approx = approximate_by_disks(library_shape(0, index).polygon)
        tools = []
        for mode, n in (("band", N_SAMPLED), ("general", N_SAMPLED // 4)):
            cfg = sample_configurations(approx.disks, n, mode=mode, kinds=kinds,
                                        rng=np.random.default_rng([22, index]), a_e=approx.a_e)
            tools += cfg.all_tool_disks(kinds)
        scenes.append((approx.disks, tools))
    built = [
        ring(12, 6.0, 1.8),  # closed: complete cage
        ring(8, 6.0, 1.0, phase=0.2),  # gates
        ring(6, 4.3, 0.7, phase=1.0),
        np.array([[1.5, 0.0, 1.0], [-6.0, 0.0, 1.0]]),  # collision
        segment_disks((5.0, -3.0), (5.0, 3.0), 1.0, 0.5),  # all on one side
    ]
    scenes.append((BLOB, built))
    scenes.append((DISK, built))
    scenes.append((bar_object(), [bottle_trap(3.0), bottle_trap(2.2)]))
    return scenes


@pytest.fixture(scope="module")
def both_kernels() -> list[tuple[object, object, float]]:
    """(reference label, fast label, tolerance) of every configuration of :func:`fixed_set`."""
    out = []
    for obj, tools in fixed_set():
        grid = GridObject(obj)
        fast = grid.labels(tools)
        ref = [grid.label(t, reference=True) for t in tools]
        out += [(r, f, grid.resolution.tolerance) for r, f in zip(ref, fast, strict=True)]
    return out


def test_fast_labels_equal_the_reference_bit_for_bit(both_kernels: list) -> None:
    for ref, fast, _ in both_kernels:
        assert fast == ref  # every field: q_cl and eps_col as floats, in_cage, complete_cage


def test_the_fixed_set_holds_the_hard_cases(both_kernels: list) -> None:
    refs = [(r, tol) for r, _, tol in both_kernels]
    assert sum(r.in_cage and not r.complete_cage for r, _ in refs) >= 5  # partial cages
    assert any(r.complete_cage for r, _ in refs)
    assert any(r.collision for r, _ in refs)
    assert any(not r.collision and r.q_cl == r.eps_col for r, _ in refs)  # escape at the cap
    assert any(not r.collision and r.q_cl < r.eps_col and not r.in_cage for r, _ in refs)
    gaps = [(r.eps_col - r.q_cl) / tol for r, tol in refs if not r.collision and r.q_cl < r.eps_col]
    assert any(0.5 < g < 2.0 for g in gaps)  # near the C_cage threshold (gap = tolerance)


def test_single_and_batch_calls_agree() -> None:
    obj, tools = fixed_set()[0]
    grid = GridObject(obj)
    some = tools[:60]
    assert grid.labels(some) == [grid.label(t) for t in some]
    assert label_batch(obj, some, reference=True) == grid.labels(some)


def test_batch_clearance_is_the_same_float() -> None:
    obj, tools = fixed_set()[1]
    mixed = tools[:50] + [t[:1] for t in tools[:5]]  # tool sets of different sizes
    got = batch_clearance(obj, mixed, chunk=7)
    assert np.array_equal(got, [clearance(obj, t) for t in mixed])


def test_most_escapes_at_the_cap_are_proven_by_a_straight_ray() -> None:
    obj, tools = fixed_set()[0]
    grid = GridObject(obj)
    eps = [clearance(obj, t) for t in tools]
    ref = [grid.flood(t, e, reference=True) for t, e in zip(tools, eps, strict=True)]
    at_cap = [(t, e, r) for t, e, r in zip(tools, eps, ref, strict=True) if r.q_cl == e]
    fast = [grid.flood(t, e) for t, e, _ in at_cap]
    rays = [(f, r) for f, (_, _, r) in zip(fast, at_cap, strict=True) if f.n_popped == 1]
    assert len(at_cap) > 100 and len(rays) > 0.7 * len(at_cap)
    assert sum(f.n_evaluated for f, _ in rays) < 0.1 * sum(r.n_evaluated for _, r in rays)


def _digests(root: Path) -> tuple[str, list[str]]:
    manifest = json.loads((root / "manifest.json").read_text())
    return manifest["objects_sha256"], [s["sha256"] for s in manifest["shards"]]


def test_datasets_are_reproducible_and_match_the_reference_kernel(tmp_path: Path) -> None:
    def params(name: str, **options: object) -> GenerationParams:
        return GenerationParams(name="pc_band", mode="band", n_objects=2, configs_per_object=150,
                                seed=5, out_dir=tmp_path / name, workers=1,
                                labeller_options=dict(options), configs_per_shard=120)

    generate(params("a"), progress=lambda sizes, total, done: sizes)
    generate(params("b"), progress=lambda sizes, total, done: sizes)
    generate(params("ref", reference=True), progress=lambda sizes, total, done: sizes)
    a = (tmp_path / "a" / "manifest.json").read_bytes()
    assert a == (tmp_path / "b" / "manifest.json").read_bytes()
    assert _digests(tmp_path / "a") == _digests(tmp_path / "ref")  # same shard bytes
