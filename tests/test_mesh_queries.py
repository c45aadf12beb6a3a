"""Mesh files as queries (``query=part.stl|.obj|.ply``): the resting pose's silhouette, planned
through the real ``eval.py``; bad meshes exit 1 with one message and write no proposals."""

import re
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from test_eval_acquisition import SMALL_BUDGET, check_planned, eval_py

from cagelearn.disks import approximate_by_disks
from cagelearn.planning.inputs import read_query
from cagelearn.shapes import DEFAULT_CIRCUMRADIUS
from cagelearn.shapes.meshes import (
    HELD_OUT_MESHES,
    MeshSkipped,
    held_out_mesh_shape,
    mesh_data_path,
    mesh_file_outline,
)

L_OUTLINE = shapely.Polygon([(0, 0), (30, 0), (30, 8), (8, 8), (8, 25), (0, 25)])
"""The L's footprint (mesh units): a 30 x 8 bar and an 8 x 25 bar sharing a corner."""


def box(extents: tuple[float, float, float], centre: tuple[float, float, float]
        ) -> trimesh.Trimesh:
    return trimesh.creation.box(extents).apply_translation(centre)


def l_part() -> trimesh.Trimesh:
    """The L extruded 6 units high (two overlapping boxes): it rests on its footprint."""
    return trimesh.util.concatenate([box((30, 8, 6), (15, 4, 3)), box((8, 25, 6), (4, 12.5, 3))])


def test_a_mesh_rests_on_its_footprint_in_every_format(tmp_path: Path):
    centre = np.array(L_OUTLINE.centroid.coords[0])
    extent = np.max(np.hypot(*(np.array(L_OUTLINE.exterior.coords) - centre).T))
    for suffix in (".stl", ".obj", ".ply"):
        path = tmp_path / f"l{suffix}"
        l_part().export(path)
        outline, pose = mesh_file_outline(path)
        assert outline.area == pytest.approx(L_OUTLINE.area, rel=1e-6)  # the L seen from above
        assert 0 < pose.probability < 1 and np.allclose(pose.transform[3], [0, 0, 0, 1])
        query = read_query(path)
        assert query.kind == "mesh"
        assert query.scale == pytest.approx(DEFAULT_CIRCUMRADIUS / extent, rel=1e-6)
        assert 10 <= len(query.disks) <= 100 and query.a_e < 0.06
        frame = query.frame()
        assert frame["kind"] == "mesh" and len(frame["resting_pose"]["transform"]) == 4
    kept = read_query(tmp_path / "l.obj", keep_units=True)  # mesh units as workspace units
    assert kept.scale == 1.0 and np.max(np.abs(kept.disks[:, :2])) > DEFAULT_CIRCUMRADIUS


def test_a_held_out_mesh_as_a_query_is_the_datasets_object():
    query = read_query(mesh_data_path() / HELD_OUT_MESHES["duck"])  # pybullet_data's duck
    expected = approximate_by_disks(held_out_mesh_shape("duck").polygon, max_disks=100)
    assert np.array_equal(query.disks, expected.disks) and query.a_e == expected.a_e


def test_a_mesh_query_plans_through_eval_py(tmp_path: Path):
    path = tmp_path / "l.stl"
    l_part().export(path)
    run = eval_py(tmp_path / "run", f"query={path}", "task.n_rotations=24",
                  "task.n_proposals=2", SMALL_BUDGET)
    assert run.returncode == 0, run.stderr[-3000:]
    content = check_planned(tmp_path / "run", 2)
    assert content["input_frame"]["kind"] == "mesh"
    assert content["input_frame"]["resting_pose"]["probability"] > 0


def open_walls() -> trimesh.Trimesh:
    """A 20 x 20 x 4 box without its top and bottom: seen from above it is lines, no area."""
    whole = trimesh.creation.box((20, 20, 4))
    return trimesh.Trimesh(whole.vertices, whole.faces[np.abs(whole.face_normals[:, 2]) < 0.5])


def write_bad(tmp_path: Path, problem: str) -> Path:
    """A mesh file with ``problem``."""
    if problem == "unreadable":
        path = tmp_path / "garbage.obj"
        path.write_text("v 1 2\nf 1 2 3\n")
    elif problem == "empty silhouette":
        path = tmp_path / "walls.stl"
        open_walls().export(path)
    elif problem == "several pieces":
        path = tmp_path / "two.stl"
        trimesh.util.concatenate([box((5, 5, 5), (0, 0, 0)), box((5, 5, 5), (20, 0, 0))]
                                 ).export(path)
    else:  # flat: every vertex in one plane (trimesh's pose search never ends on it)
        path = tmp_path / "sheet.obj"
        trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]],
                        [[0, 1, 2], [0, 2, 3]]).export(path)
    return path


EXPECTED = {"unreadable": "cannot read mesh", "empty silhouette": "is empty (empty slice)",
            "several pieces": "2 separate components", "flat": "is flat"}


@pytest.mark.parametrize("problem", list(EXPECTED))
def test_bad_meshes_are_refused_by_name(tmp_path: Path, problem: str):
    path = write_bad(tmp_path, problem)
    with pytest.raises(MeshSkipped, match=re.escape(EXPECTED[problem])) as error:
        read_query(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("problem", list(EXPECTED))
def test_bad_mesh_queries_exit_one_with_one_message_and_write_nothing(tmp_path: Path,
                                                                      problem: str):
    path = write_bad(tmp_path, problem)
    run = eval_py(tmp_path / "run", f"query={path}")
    assert run.returncode == 1
    log = run.stdout + run.stderr
    errors = [line for line in log.splitlines() if "[ERROR]" in line]
    assert len(errors) == 1 and str(path) in errors[0] and EXPECTED[problem] in errors[0]
    assert "Traceback" not in log
    assert not (tmp_path / "run" / "proposals.json").exists()
    assert not (tmp_path / "run" / "results.json").exists()
