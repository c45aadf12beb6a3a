"""The labelling CLI: validation, determinism, resumption after SIGKILL, Ray backend."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cagelearn.data.store import DatasetStore

REPO = Path(__file__).resolve().parents[1]
FAST = ["labeller.grid.cells_per_radius=8", "seed=3"]


def run_cli(*overrides: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "data_gen", *overrides, f"hydra.run.dir={REPO}/outputs/hydra/test"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"{cmd} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def tree_digest(root: Path) -> dict[str, str]:
    """sha256 of every file under ``root`` (relative paths), hidden temporaries excluded."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("n_objects=0", "n_objects"),
        ("configs_per_object=-5", "configs_per_object"),
        ("workers=0", "workers"),
        ("method=magic", "method"),
        ("tool_diameter=40", "tool_diameter"),
        ("n_tools=[5]", "n_tools"),
        ("boundary_children=-1", "boundary_children"),
        ("boundary_shift=0", "boundary_shift"),
    ],
)
def test_bad_parameters_fail_fast_naming_the_parameter(
    tmp_path: Path, override: str, needle: str
) -> None:
    proc = run_cli(override, f"out_dir={tmp_path / 'ds'}", check=False)
    assert proc.returncode != 0
    assert needle in proc.stderr
    assert not (tmp_path / "ds").exists(), "no work may start on bad parameters"


def test_unknown_dataset_and_unwritable_out_dir(tmp_path: Path) -> None:
    proc = run_cli("dataset=pc_nowhere", f"out_dir={tmp_path / 'ds'}", check=False)
    assert proc.returncode != 0 and "pc_nowhere" in proc.stderr
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    proc = run_cli(f"out_dir={blocker / 'ds'}", "n_objects=2", "configs_per_object=2", check=False)
    assert proc.returncode != 0 and "out_dir" in proc.stderr


def test_generation_is_complete_split_by_object_and_worker_independent(tmp_path: Path) -> None:
    args = ["dataset=pc_band", "n_objects=4", "configs_per_object=6", *FAST]
    run_cli(*args, "workers=1", f"out_dir={tmp_path / 'one'}")
    run_cli(*args, "workers=2", f"out_dir={tmp_path / 'two'}")
    assert tree_digest(tmp_path / "one") == tree_digest(tmp_path / "two")
    store = DatasetStore.open(tmp_path / "one")
    assert len(store) == 24
    shard = store.load_all()
    assert sorted(np.unique(shard.object_index)) == [0, 1, 2, 3]
    assert {o.split for o in store.objects} <= {"train", "val", "test"}
    assert np.all(shard.labels.labeller == 1)
    assert not (tmp_path / "one" / "parts").exists()


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().split()[2] == "Z")


@pytest.mark.parametrize("workers", [1, 2])
def test_resume_after_sigkill_is_byte_identical(tmp_path: Path, workers: int) -> None:
    args = ["dataset=pc_general", "n_objects=6", "configs_per_object=8", *FAST]
    run_cli(*args, "workers=1", f"out_dir={tmp_path / 'ref'}")

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "data_gen", *args, f"workers={workers}", f"out_dir={out}",
           f"hydra.run.dir={REPO}/outputs/hydra/test"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list((out / "parts").glob("*.done"))) < 2:
        time.sleep(0.02)
    workers_pids = _children(proc.pid)
    proc.send_signal(signal.SIGKILL)  # the main process only, as a user's `kill -9 PID`
    proc.wait()
    assert not (out / "manifest.json").exists(), "the run finished before it could be killed"
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in workers_pids):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers_pids), "pool workers outlived their parent"
    run_cli(*args, f"workers={workers}", f"out_dir={out}")
    assert tree_digest(out) == tree_digest(tmp_path / "ref")


def test_resume_refuses_other_parameters(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    run_cli("n_objects=2", "configs_per_object=3", *FAST, f"out_dir={out}")
    proc = run_cli("n_objects=2", "configs_per_object=4", *FAST, f"out_dir={out}", check=False)
    assert proc.returncode != 0 and "out_dir" in proc.stderr


def test_ray_backend_on_a_local_instance_matches_the_pool(tmp_path: Path) -> None:
    args = ["dataset=pc_band", "n_objects=3", "configs_per_object=4", *FAST]
    run_cli(*args, "workers=1", f"out_dir={tmp_path / 'pool'}")
    run_cli(*args, "backend=ray", "workers=2", f"out_dir={tmp_path / 'ray'}")
    assert tree_digest(tmp_path / "pool") == tree_digest(tmp_path / "ray")


def test_too_little_disk_space_is_refused_before_any_labelling(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import shutil
    from collections import namedtuple

    from data_gen import runner
    from data_gen.params import GenerationParams

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10 * 2**30, 10 * 2**30, 2**20))
    params = GenerationParams(name="pc_general", mode="general", n_objects=3811,
                              configs_per_object=5000, seed=0, out_dir=tmp_path / "big")
    needle = r"needs about 2\.5\d GiB .* 0\.00 GiB are free"
    with pytest.raises(runner.DiskSpaceError, match=needle):
        runner.generate(params)
    assert not (tmp_path / "big" / "parts").exists()


def _moved_slots(child: np.ndarray, child_ids: np.ndarray, parents_poses: np.ndarray,
                 parents_ids: np.ndarray) -> int:
    """Fewest tools in which ``child`` differs from a parent of the same tool kinds."""
    same = np.all(parents_ids == child_ids, axis=1)
    if not same.any():
        return -1
    differs = np.any(parents_poses[same] != child, axis=2)  # (parents, slots)
    return int(differs.sum(axis=1).min())


def test_boundary_children_extend_only_training_objects_and_keep_the_sampled_rows(
    tmp_path: Path,
) -> None:
    """With ``boundary_children`` the sampled rows stay bit for bit; training objects gain
    collision-free one-tool moves of their C_cage rows, labelled; val / test gain nothing."""
    from cagelearn.caging import label_batch
    from cagelearn.moves import valid_configurations
    from data_gen import runner
    from data_gen.params import GenerationParams

    common = dict(name="pc_band", mode="band", n_objects=5, configs_per_object=300, seed=3,
                  labeller_options={"cells_per_radius": 8}, split=(0.6, 0.2, 0.2))
    plain = runner.generate(GenerationParams(out_dir=tmp_path / "plain", **common),
                            progress=lambda sizes, total, already: sizes)
    boundary = runner.generate(GenerationParams(out_dir=tmp_path / "boundary",
                                                boundary_children=3, **common),
                               progress=lambda sizes, total, already: sizes)
    assert "boundary_children" not in plain.params
    assert boundary.params["boundary_children"] == 3
    a, b = DatasetStore.open(tmp_path / "plain"), DatasetStore.open(tmp_path / "boundary")
    sa, sb = a.load_all(), b.load_all()
    kinds = b.tool_kinds
    grown = 0
    for record in b.objects:
        ra = np.flatnonzero(sa.object_index == record.index)
        rb = np.flatnonzero(sb.object_index == record.index)
        sampled, extra = rb[:300], rb[300:]
        assert np.array_equal(sa.configs.poses[ra], sb.configs.poses[sampled])
        assert np.array_equal(sa.labels.q_cl[ra], sb.labels.q_cl[sampled])
        cages = sampled[sb.labels.in_cage[sampled]]
        if record.split != "train" or cages.size == 0:
            assert extra.size == 0, record.split
            continue
        assert 0 < extra.size <= 3 * cages.size
        grown += 1
        children = sb.configs.subset(extra)
        assert valid_configurations(record.disks, kinds, children).all()
        for i in range(len(children)):
            assert _moved_slots(children.poses[i], children.kind_ids[i], sb.configs.poses[cages],
                                sb.configs.kind_ids[cages]) == 1
        assert np.all(sb.labels.labeller[extra] == 1)
        relabelled = label_batch(record.disks, children.all_tool_disks(kinds)[:5],
                                 cells_per_radius=8)
        assert np.array_equal(np.float32([lab.q_cl for lab in relabelled]),
                              sb.labels.q_cl[extra[:5]])
        assert [lab.in_cage for lab in relabelled] == list(sb.labels.in_cage[extra[:5]])
    assert grown > 0, "no training object had a C_cage configuration to move"
    rows = np.flatnonzero(np.isin(sb.object_index, [o.index for o in b.objects
                                                    if o.split == "train"]))
    children_in_cage = sb.labels.in_cage[rows].sum() - sa.labels.in_cage[
        np.isin(sa.object_index, [o.index for o in a.objects if o.split == "train"])].sum()
    assert 0 < children_in_cage < len(sb.object_index) - len(sa.object_index), \
        "near-boundary children should fall on both sides of C_cage"
    sampled = b.sampled_rows(sb.object_index)
    assert a.sampled_rows(sa.object_index).all()
    assert np.array_equal(np.flatnonzero(~sampled), np.setdiff1d(
        np.arange(len(sb)), np.concatenate([np.flatnonzero(sb.object_index == o.index)[:300]
                                            for o in b.objects])))
    from data_gen.stats import dataset_stats, source_rows
    plain_stats, boundary_stats = (dataset_stats(tmp_path / d) for d in ("plain", "boundary"))
    assert boundary_stats.n_configs == plain_stats.n_configs == 1500
    assert boundary_stats.frac_cage == plain_stats.frac_cage
    assert source_rows(tmp_path / "boundary") == source_rows(tmp_path / "plain")
