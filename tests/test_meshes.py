"""Mesh silhouettes of pybullet_data meshes: slicing, the library mix, the prefix-stable split."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from cagelearn.disks import approximate_by_disks
from cagelearn.shapes import MESH_FAMILY, ShapeMix, generate_library, library_shape
from cagelearn.shapes.meshes import (
    HELD_OUT_MESHES,
    MESH_POOL_SIZE,
    MeshSkipped,
    held_out_mesh_shape,
    mesh_outline,
    pool_mesh_file,
    resting_poses,
)
from data_gen.runner import split_objects

A_E_GOAL = 0.06  # the a_e goal at 100 disks (README; the paper's hook object: 0.051)


@pytest.mark.parametrize("name", ["duck", "teddy", "bunny"])
def test_real_meshes_slice_to_one_polygon_with_a_good_disk_fit(name: str) -> None:
    shape = held_out_mesh_shape(name, circumradius=11.0)
    assert shape.id == f"mesh-{name}" and shape.family == MESH_FAMILY
    assert shape.source.startswith(f"mesh:{HELD_OUT_MESHES[name]}:pose ")
    assert shape.polygon.is_valid
    assert shape.circumradius == pytest.approx(11.0)
    approx = approximate_by_disks(shape.polygon, max_disks=100)
    assert len(approx.disks) <= 100
    assert 0 <= approx.a_e < A_E_GOAL


def test_projection_of_a_cube_is_its_square_face() -> None:
    # jenga.obj is a unit cube: every resting pose shows a 1 x 1 square from above
    pose = resting_poses("jenga/jenga.obj")[0]
    outline = mesh_outline("jenga/jenga.obj", pose)
    assert outline.area == pytest.approx(1.0, rel=1e-3)
    assert len(outline.interiors) == 0


def test_resting_poses_are_deterministic_and_sum_to_one() -> None:
    poses = resting_poses(pool_mesh_file(7))
    probs = [p.probability for p in poses]
    assert probs == sorted(probs, reverse=True)
    assert sum(probs) == pytest.approx(1.0, abs=1e-6)
    for pose in poses:  # every pose puts the mesh on the table z = 0
        assert np.allclose(pose.transform[3], [0, 0, 0, 1])


def test_section_of_an_open_mesh_is_skipped_by_reason() -> None:
    pose = resting_poses(HELD_OUT_MESHES["duck"])[0]  # the duck's surface is open
    with pytest.raises(MeshSkipped) as error:
        mesh_outline(HELD_OUT_MESHES["duck"], pose, mode="section")
    assert error.value.reason == "not watertight"


def test_library_mix_is_seeded_stable_and_keeps_held_out_meshes_out() -> None:
    mix = ShapeMix(mesh_fraction=0.5)
    first = generate_library(40, seed=0, mix=mix)
    again = generate_library(40, seed=0, mix=ShapeMix(mesh_fraction=0.5))
    assert [s.source for s in first] == [s.source for s in again]
    assert [s.id for s in first[:20]] == [s.id for s in generate_library(20, 0, mix)]
    meshes = [s for s in first if s.family == MESH_FAMILY]
    assert 10 <= len(meshes) <= 30  # about half
    assert all(s.id.startswith("mesh-") and s.source.startswith("mesh:random_urdfs/")
               for s in meshes)
    held_out = set(HELD_OUT_MESHES.values())
    assert not any(s.source.split(":")[1] in held_out for s in meshes)
    used = Counter(s.source.split(":")[1] for s in meshes)
    assert max(used.values()) == 1  # train and test objects are different meshes
    # without meshes the library is the procedural + glyph one, unchanged
    plain = generate_library(10, seed=0)
    assert [s.source for s in plain] == [library_shape(0, i).source for i in range(10)]
    assert not any(s.family == MESH_FAMILY for s in plain)


def test_bad_mix_values_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="mesh_fraction"):
        ShapeMix(mesh_fraction=1.5)
    with pytest.raises(ValueError, match="mesh_slice"):
        ShapeMix(mesh_fraction=0.5, mesh_slice="xray")
    with pytest.raises(ValueError, match="pool_index"):
        pool_mesh_file(MESH_POOL_SIZE)


def test_split_is_prefix_stable_and_exact_per_block() -> None:
    big = split_objects(300, (0.8, 0.1, 0.1), seed=0)
    small = split_objects(80, (0.8, 0.1, 0.1), seed=0)
    assert big[:80] == small  # the shipped data's test objects are the presets' test objects
    assert Counter(big) == {"train": 240, "val": 30, "test": 30}
    for start in range(0, 300, 10):
        assert Counter(big[start : start + 10]) == {"train": 8, "val": 1, "test": 1}
    assert split_objects(300, (0.8, 0.1, 0.1), seed=1) != big
