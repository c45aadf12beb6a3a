"""Dataset format: bit-exact round trips, size, integrity checks, atomic writes, torch Dataset."""

import dataclasses
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch.utils.data import DataLoader

from cagelearn.caging.labels import CageLabel
from cagelearn.data import (
    FORMAT_VERSION,
    LABELLER_CODES,
    DatasetStore,
    LabelArrays,
    Manifest,
    ObjectRecord,
    Shard,
    ShardInfo,
    read_manifest,
    read_object_table,
    read_shard,
    sha256_file,
    tool_kinds_from_json,
    tool_kinds_to_json,
    write_manifest,
    write_object_table,
    write_shard,
)
from cagelearn.data.torch_dataset import CageDataset
from cagelearn.render import render_scene
from cagelearn.sampling import MAX_TOOLS, Configurations
from cagelearn.tools import default_tool_kinds

KINDS = default_tool_kinds()


def make_objects(n: int, rng: np.random.Generator) -> list[ObjectRecord]:
    records = []
    for k in range(n):
        m = int(rng.integers(1, 30))
        disks = np.column_stack([rng.uniform(-10, 10, (m, 2)), rng.uniform(0.5, 4, m)])
        records.append(
            ObjectRecord(
                index=k,
                id=f"poly/{k:04d}",
                family="polygon" if k % 2 else "glyph",
                source="procedural",
                split=("train", "val", "test")[k % 3],
                a_e=float(rng.uniform(0, 0.2)),
                disks=disks,
            )
        )
    return records


def make_shard(n: int, rng: np.random.Generator, n_objects: int = 10) -> Shard:
    """A realistic shard: 3 or 4 tools (pose 0 in empty slots), float32 poses and labels."""
    ids = rng.integers(0, len(KINDS), (n, MAX_TOOLS)).astype(np.int8)
    three = rng.random(n) < 0.5
    ids[three, 3] = -1
    xy = rng.uniform(-28, 28, (n, MAX_TOOLS, 2))
    theta = rng.uniform(-np.pi, np.pi, (n, MAX_TOOLS, 1))
    poses = np.concatenate([xy, theta], axis=-1).astype(np.float32)
    poses[three, 3] = 0
    eps = rng.uniform(-1, 10, n)
    q = np.minimum(eps, rng.uniform(0, 8, n))
    labels = LabelArrays(
        q_cl=q,
        eps_col=eps,
        in_cage=(eps > 0) & (eps - q > 0.1),
        collision=eps <= 0,
        labeller=rng.choice([LABELLER_CODES["grid"], LABELLER_CODES["rrt"]], n),
        tolerance=np.full(n, 0.1),
    )
    object_index = np.sort(rng.integers(0, n_objects, n))
    return Shard(object_index, Configurations(kind_ids=ids, poses=poses), labels)


def assert_shards_equal(a: Shard, b: Shard) -> None:
    """Bit-for-bit equality of every array."""
    pairs = [
        (a.object_index, b.object_index),
        (a.configs.kind_ids, b.configs.kind_ids),
        (a.configs.poses, b.configs.poses),
    ] + [
        (getattr(a.labels, f.name), getattr(b.labels, f.name)) for f in dataclasses.fields(a.labels)
    ]
    for x, y in pairs:
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()


def write_dataset(root: Path, rng: np.random.Generator, sizes=(300, 200)) -> list[Shard]:
    records = make_objects(10, rng)
    objects_sha = write_object_table(root / "objects.parquet", records)
    (root / "shards").mkdir()
    shards, infos = [], []
    for k, n in enumerate(sizes):
        shard = make_shard(n, rng)
        name = f"shards/part-{k:05d}.parquet"
        infos.append(ShardInfo(name, n, write_shard(root / name, shard)))
        shards.append(shard)
    manifest = Manifest(
        format_version=FORMAT_VERSION,
        name="tiny",
        params={"seed": 7, "band": True},
        tool_kinds=tool_kinds_to_json(KINDS),
        objects_file="objects.parquet",
        objects_sha256=objects_sha,
        shards=infos,
    )
    write_manifest(root, manifest)
    return shards


# ---------------------------------------------------------------- labels


def test_label_arrays_from_labels():
    labels = [
        CageLabel(1.5, 3.0, True, False, False, "grid", 0.25),
        CageLabel(0.0, -0.5, False, True, False, "rrt", 0.01),
    ]
    arr = LabelArrays.from_labels(labels)
    assert arr.q_cl.dtype == np.float32 and arr.labeller.dtype == np.uint8
    np.testing.assert_array_equal(arr.labeller, [1, 2])
    np.testing.assert_array_equal(arr.in_cage, [True, False])
    np.testing.assert_array_equal(arr.tolerance, np.float32([0.25, 0.01]))
    both = LabelArrays.concat([arr, arr])
    assert len(both) == 4 and both.eps_col[3] == np.float32(-0.5)


def test_label_arrays_reject_bad_input():
    with pytest.raises(ValueError, match="unknown labeller"):
        LabelArrays.from_labels([CageLabel(0, 1, True, False, True, "magic", 0.1)])
    ok = {"q_cl": [1.0], "eps_col": [2.0], "in_cage": [True], "collision": [False]}
    with pytest.raises(ValueError, match="labeller"):
        LabelArrays(**ok, labeller=[257], tolerance=[0.1])
    with pytest.raises(ValueError, match="tolerance"):
        LabelArrays(**ok, labeller=[1], tolerance=[0.1, 0.2])
    with pytest.raises(ValueError, match="in_cage"):
        LabelArrays(**{**ok, "in_cage": [1.0]}, labeller=[1], tolerance=[0.1])


# ---------------------------------------------------------------- files


def test_object_table_round_trip(tmp_path):
    records = make_objects(12, np.random.default_rng(0))
    sha = write_object_table(tmp_path / "objects.parquet", records)
    assert sha == sha256_file(tmp_path / "objects.parquet")
    back = read_object_table(tmp_path / "objects.parquet", sha)
    assert len(back) == len(records)
    for a, b in zip(records, back, strict=True):
        assert (a.index, a.id, a.family, a.source, a.split) == (
            b.index,
            b.id,
            b.family,
            b.source,
            b.split,
        )
        assert a.a_e == b.a_e
        assert b.disks.dtype == np.float64 and a.disks.tobytes() == b.disks.tobytes()


def test_object_table_rejects_duplicate_index(tmp_path):
    records = make_objects(3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="unique"):
        write_object_table(tmp_path / "o.parquet", [*records, records[0]])


def test_shard_round_trip(tmp_path):
    shard = make_shard(1000, np.random.default_rng(1))
    sha = write_shard(tmp_path / "s.parquet", shard)
    assert_shards_equal(read_shard(tmp_path / "s.parquet", sha), shard)


def test_subset_and_concat_are_inverse():
    shard = make_shard(100, np.random.default_rng(17))
    mask = np.random.default_rng(18).random(100) < 0.3
    assert_shards_equal(
        Shard.concat([shard.subset(slice(0, 40)), shard.subset(slice(40, None))]), shard
    )
    picked = shard.subset(mask)
    assert len(picked) == mask.sum()
    assert picked.labels.q_cl.tobytes() == shard.labels.q_cl[mask].tobytes()
    assert picked.configs.poses.tobytes() == shard.configs.poses[mask].tobytes()


@given(st.integers(0, 40), st.integers(0, 2**32 - 1))
@settings(max_examples=15, deadline=None)
def test_shard_round_trip_any_float_bits(tmp_path_factory, n, seed):
    """Arbitrary float32 bit patterns (NaN payloads, -0.0, inf) survive the round trip."""
    rng = np.random.default_rng(seed)
    shard = make_shard(n, rng)
    bits = rng.integers(0, 2**32, (n, MAX_TOOLS, 3), dtype=np.uint32)
    weird = Shard(
        shard.object_index,
        Configurations(shard.configs.kind_ids, bits.view(np.float32)),
        shard.labels,
    )
    path = tmp_path_factory.mktemp("bits") / "s.parquet"
    write_shard(path, weird)
    assert_shards_equal(read_shard(path), weird)


def test_bytes_per_configuration(tmp_path):
    n = 5000
    write_shard(tmp_path / "s.parquet", make_shard(n, np.random.default_rng(2), n_objects=50))
    per_config = (tmp_path / "s.parquet").stat().st_size / n
    assert per_config <= 200
    assert per_config < 60  # 4 + 4 + 48 raw bytes of geometry dominate; labels compress well


def test_writes_are_deterministic(tmp_path):
    shard = make_shard(700, np.random.default_rng(3))
    records = make_objects(5, np.random.default_rng(4))
    assert write_shard(tmp_path / "a.parquet", shard) == write_shard(tmp_path / "b.parquet", shard)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    assert write_object_table(tmp_path / "a.obj", records) == write_object_table(
        tmp_path / "b.obj", records
    )


def flip_byte(path: Path, pos: int) -> None:
    data = bytearray(path.read_bytes())
    data[pos] ^= 0x01
    path.write_bytes(bytes(data))


def test_corrupted_byte_is_detected(tmp_path):
    path = tmp_path / "s.parquet"
    sha = write_shard(path, make_shard(500, np.random.default_rng(5)))
    column = pq.ParquetFile(path).metadata.row_group(0).column(8)  # a pose column's data page
    flip_byte(path, column.data_page_offset + column.total_compressed_size // 2)
    with pytest.raises(ValueError, match=r"s\.parquet.*sha256 mismatch"):
        read_shard(path, sha)
    with pytest.raises(ValueError, match=r"s\.parquet.*(CRC|corrupted)"):
        read_shard(path)  # without the manifest's sha256 the page CRC still catches it


def test_truncated_shard_is_detected(tmp_path):
    path = tmp_path / "s.parquet"
    write_shard(path, make_shard(500, np.random.default_rng(6)))
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(ValueError, match=r"s\.parquet.*truncated"):
        read_shard(path)


def test_wrong_sha_and_wrong_kind_are_detected(tmp_path):
    write_shard(tmp_path / "s.parquet", make_shard(10, np.random.default_rng(7)))
    with pytest.raises(ValueError, match="sha256 mismatch"):
        read_shard(tmp_path / "s.parquet", "0" * 64)
    write_object_table(tmp_path / "o.parquet", make_objects(2, np.random.default_rng(7)))
    with pytest.raises(ValueError, match=r"o\.parquet: not a cagelearn shard"):
        read_shard(tmp_path / "o.parquet")


@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch, failing):
    path = tmp_path / "s.parquet"
    old = make_shard(20, np.random.default_rng(8))
    write_shard(path, old)

    def boom(*args, **kwargs):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(os, failing, boom)
    with pytest.raises(OSError, match="simulated"):
        write_shard(path, make_shard(30, np.random.default_rng(9)))
    with pytest.raises(OSError, match="simulated"):
        write_shard(tmp_path / "new.parquet", old)
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.parquet"]
    assert_shards_equal(read_shard(path), old)  # the old file is intact


# ---------------------------------------------------------------- store


def test_store_open_len_read_load_all(tmp_path):
    shards = write_dataset(tmp_path, np.random.default_rng(10))
    store = DatasetStore.open(tmp_path)
    assert len(store) == 500 and store.n_shards == 2
    assert store.tool_kinds == KINDS
    assert [rec.index for rec in store.objects] == list(range(10))
    assert_shards_equal(store.read(1), shards[1])
    assert store.read(1) is store.read(1)  # cached
    assert_shards_equal(store.load_all(), Shard.concat(shards))
    assert store.manifest == read_manifest(tmp_path)


def test_manifest_bytes_are_stable(tmp_path):
    write_dataset(tmp_path, np.random.default_rng(11))
    first = (tmp_path / "manifest.json").read_bytes()
    write_manifest(tmp_path, read_manifest(tmp_path))
    assert (tmp_path / "manifest.json").read_bytes() == first
    data = json.loads(first)
    assert list(data) == sorted(data)
    assert tool_kinds_from_json(data["tool_kinds"]) == KINDS


def test_store_verifies_shards_on_read(tmp_path):
    write_dataset(tmp_path, np.random.default_rng(12))
    flip_byte(tmp_path / "shards/part-00001.parquet", 200)
    store = DatasetStore.open(tmp_path)  # shards are checked lazily
    store.read(0)
    with pytest.raises(ValueError, match=r"part-00001\.parquet.*sha256 mismatch"):
        store.read(1)


def test_store_rejects_bad_references(tmp_path):
    write_dataset(tmp_path, np.random.default_rng(13), sizes=(50,))
    manifest = read_manifest(tmp_path)
    bad = make_shard(50, np.random.default_rng(14), n_objects=20)  # objects 10..19 do not exist
    bad_info = ShardInfo(
        "shards/bad.parquet", 50, write_shard(tmp_path / "shards/bad.parquet", bad)
    )
    write_manifest(tmp_path, dataclasses.replace(manifest, shards=[bad_info]))
    with pytest.raises(ValueError, match=r"bad\.parquet: object indices .* not in object table"):
        DatasetStore.open(tmp_path).read(0)
    write_manifest(tmp_path, dataclasses.replace(manifest, tool_kinds=manifest.tool_kinds[:2]))
    with pytest.raises(ValueError, match="tool kind ids"):
        DatasetStore.open(tmp_path).read(0)
    short = dataclasses.replace(manifest.shards[0], n_rows=49)
    write_manifest(tmp_path, dataclasses.replace(manifest, shards=[short]))
    with pytest.raises(ValueError, match="the manifest says 49"):
        DatasetStore.open(tmp_path).read(0)


def test_store_rejects_bad_manifest(tmp_path):
    write_dataset(tmp_path, np.random.default_rng(15), sizes=(10,))
    manifest = read_manifest(tmp_path)
    with pytest.raises(ValueError, match="inside the dataset root"):
        write_manifest(tmp_path, dataclasses.replace(manifest, objects_file="../objects.parquet"))
    with pytest.raises(ValueError, match="sha256 mismatch"):
        write_manifest(tmp_path, dataclasses.replace(manifest, objects_sha256="f" * 64))
        DatasetStore.open(tmp_path)
    write_manifest(tmp_path, dataclasses.replace(manifest, format_version=FORMAT_VERSION + 1))
    with pytest.raises(ValueError, match=r"manifest\.json: invalid manifest: format_version"):
        DatasetStore.open(tmp_path)
    missing = ShardInfo("shards/nope.parquet", 1, "0" * 64)
    write_manifest(tmp_path, dataclasses.replace(manifest, shards=[missing]))
    with pytest.raises(FileNotFoundError, match=r"nope\.parquet"):
        DatasetStore.open(tmp_path)


# ---------------------------------------------------------------- torch Dataset


@pytest.fixture
def store(tmp_path) -> DatasetStore:
    write_dataset(tmp_path, np.random.default_rng(16), sizes=(40, 24))
    return DatasetStore.open(tmp_path)


def test_cage_dataset_items(store):
    data = CageDataset.from_store(store)
    shard = store.load_all()
    disks = store.object_disks()
    assert len(data) == 64
    for i in (0, 17, 63):
        image, target = data[i]
        assert image.dtype == torch.float32 and image.shape == (2, 64, 64)
        obj = int(shard.object_index[i])
        expected = render_scene(disks[obj], shard.configs.tool_disks(i, KINDS))
        np.testing.assert_array_equal(image.numpy(), expected)
        assert target["in_cage"].dtype == torch.float32 and target["in_cage"].shape == ()
        assert target["in_cage"].item() == float(shard.labels.in_cage[i])
        assert target["q_cl"].item() == shard.labels.q_cl[i]
        assert target["eps_col"].item() == shard.labels.eps_col[i]
        assert target["object_index"].item() == obj


def test_cage_dataset_rotation(store):
    rows = np.array([5, 5, 9, 9, 9, 9])
    data = CageDataset.from_store(store, rows=rows, rotations=[0, 1, 0, 1, 2, 3])
    image0, target0 = data[0]
    image1, target1 = data[1]
    np.testing.assert_array_equal(image1.numpy(), np.rot90(image0.numpy(), 1, axes=(1, 2)))
    assert target0 == target1
    base = data[2][0].numpy()
    for k in (1, 2, 3):
        np.testing.assert_array_equal(data[2 + k][0].numpy(), np.rot90(base, k, axes=(1, 2)))


def test_cage_dataset_rejects_bad_rows(store):
    with pytest.raises(ValueError, match="rows"):
        CageDataset.from_store(store, rows=[64])
    with pytest.raises(ValueError, match="rotations"):
        CageDataset.from_store(store, rows=[1, 2], rotations=[0, 4])
    with pytest.raises(ValueError, match="lacks objects"):
        CageDataset({0: [[0.0, 0.0, 1.0]]}, store.load_all(), KINDS)


def test_cage_dataset_pickles_and_loads_in_workers(store):
    data = CageDataset.from_store(store, rows=np.arange(16))
    expected = torch.stack([data[i][0] for i in range(16)])
    clone = pickle.loads(pickle.dumps(data))
    assert torch.equal(clone[3][0], expected[3])
    loader = DataLoader(data, batch_size=8, num_workers=2)
    batches = list(loader)
    assert torch.equal(torch.cat([images for images, _ in batches]), expected)
    assert batches[0][1]["in_cage"].shape == (8,)
