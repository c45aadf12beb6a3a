"""CageDataModule and the set compositions behind it (cagelearn.data.composition)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from cagelearn.data import (
    DatasetStore,
    Manifest,
    ShardInfo,
    write_manifest,
    write_object_table,
    write_shard,
)
from cagelearn.data.composition import (
    balanced_eval,
    cage_only,
    objects_by_split,
    oversampled_train,
    subset_objects,
)
from cagelearn.data.datamodule import CageDataModule
from cagelearn.data.loaders import split_loader
from cagelearn.data.torch_dataset import CageDataset
from cagelearn.datasets import SHIPPED_DATASETS

PC_BAND = SHIPPED_DATASETS["pc_band"]


def labels(n_free: int, n_cage: int, seed: int = 0) -> np.ndarray:
    """An ``in_cage`` column of ``n_free + n_cage`` rows in shuffled order."""
    return np.random.default_rng(seed).permutation(np.arange(n_free + n_cage) >= n_free)


# --- pure compositions ----------------------------------------------------------------------


def test_objects_by_split_sorts_and_rejects_unknown_names():
    split = objects_by_split({5: "val", 2: "train", 9: "train", 1: "test"})
    assert {k: v.tolist() for k, v in split.items()} == {"train": [2, 9], "val": [5], "test": [1]}
    with pytest.raises(ValueError, match="unknown split names"):
        objects_by_split({0: "train", 1: "Train"})


def test_subset_objects_is_seeded_sorted_and_nested():
    pool = np.arange(100, 164)
    rng = np.random.default_rng
    subsets = {n: subset_objects(pool, n, rng(3)) for n in (1, 10, 64)}
    for n, sub in subsets.items():
        assert sub.size == n and np.all(np.diff(sub) > 0) and np.isin(sub, pool).all()
    assert set(subsets[1]) <= set(subsets[10]) <= set(subsets[64]) == set(pool)
    assert np.array_equal(subset_objects(pool, 10, rng(3)), subsets[10])
    assert not np.array_equal(subset_objects(pool, 10, rng(4)), subsets[10])
    assert np.array_equal(subset_objects(pool, None, rng(3)), pool)
    for bad in (0, 65):
        with pytest.raises(ValueError, match="n_objects"):
            subset_objects(pool, bad, rng(0))


def test_a_subset_skips_ineligible_objects_of_the_same_permutation():
    pool = np.arange(100, 164)
    rng = np.random.default_rng
    plain = {n: subset_objects(pool, n, rng(3)) for n in (1, 10, 40)}
    eligible = pool[pool % 3 != 0]
    subsets = {n: subset_objects(pool, n, rng(3), eligible=eligible) for n in (1, 10, 40)}
    for n, sub in subsets.items():
        assert sub.size == n and np.isin(sub, eligible).all()
        if np.isin(plain[n], eligible).all():  # nothing to skip: the subset drawn without it
            assert np.array_equal(sub, plain[n])
    assert set(subsets[1]) <= set(subsets[10]) <= set(subsets[40])
    # the eligible objects of the plain permutation, in order
    order = pool[rng(3).permutation(pool.size)]
    assert np.array_equal(subsets[10], np.sort(order[np.isin(order, eligible)][:10]))
    with pytest.raises(ValueError, match=r"\[1, 43\] \(43 of 64 eligible\), got 44"):
        subset_objects(pool, 44, rng(0), eligible=eligible)


@settings(max_examples=60, deadline=None)
@given(
    n_free=st.integers(1, 3000),
    n_cage=st.integers(1, 300),
    cage_ratio=st.floats(0.01, 0.6),
    rotations=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_oversampled_train_hits_the_ratio_and_cycles_rotations(
    n_free, n_cage, cage_ratio, rotations, seed
):
    in_cage = labels(n_free, n_cage, seed)
    rows = np.arange(in_cage.size)
    comp = oversampled_train(in_cage, rows, cage_ratio, rotations, np.random.default_rng(seed))
    is_cage = in_cage[comp.rows]
    m = int(is_cage.sum())
    # every non-cage row exactly once; M = ceil(r / (1 - r) * N) cage items
    assert np.array_equal(np.sort(comp.rows[~is_cage]), np.flatnonzero(~in_cage))
    assert m == math.ceil(cage_ratio / (1 - cage_ratio) * n_free)
    assert abs(m - cage_ratio * len(comp)) <= 1  # realised fraction within one sample
    # cage items cycle through the cage rows: item j is row perm[j % P] at (j // P) % 4 turns
    cage_rows, cage_turns = comp.rows[is_cage], comp.rotations[is_cage]
    p = n_cage
    j = np.arange(m)
    assert np.array_equal(cage_rows, cage_rows[j % p])
    assert np.unique(cage_rows[:p]).size == min(m, p)
    assert np.array_equal(cage_turns, (j // p) % 4 if rotations else np.zeros(m))
    if not rotations:
        assert not comp.rotations.any()
    again = oversampled_train(in_cage, rows, cage_ratio, rotations, np.random.default_rng(seed))
    assert np.array_equal(again.rows, comp.rows)
    assert np.array_equal(again.rotations, comp.rotations)


def test_near_boundary_negatives_repeat_as_often_as_the_cages():
    """10 C_cage rows, 90 others of which the last 10 are near-boundary moves, at 50 % C_cage:
    without repeats 90 cage items (9 per cage row), so each near-boundary row appears 9 times;
    then 170 non-cage items and 170 cage items. No marked row: the plain composition, bit for
    bit."""
    in_cage = np.zeros(100, bool)
    in_cage[:10] = True
    near = np.zeros(100, bool)
    near[90:] = True
    comp = oversampled_train(in_cage, np.arange(100), 0.5, True, np.random.default_rng(1), near)
    counts = np.bincount(comp.rows, minlength=100)
    assert list(np.unique(counts[10:90])) == [1] and list(np.unique(counts[90:])) == [9]
    assert counts[:10].sum() == 170 and counts[10:].sum() == 170
    plain = oversampled_train(in_cage, np.arange(100), 0.5, True, np.random.default_rng(1))
    unmarked = oversampled_train(in_cage, np.arange(100), 0.5, True, np.random.default_rng(1),
                                 np.zeros(100, bool))
    assert np.array_equal(plain.rows, unmarked.rows)
    assert np.array_equal(plain.rotations, unmarked.rotations)


def test_oversampled_train_needs_both_classes_and_a_valid_ratio():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="0 C_cage"):
        oversampled_train(np.zeros(10, bool), np.arange(10), 0.1, True, rng)
    with pytest.raises(ValueError, match="cage_ratio"):
        oversampled_train(labels(10, 2), np.arange(12), 1.5, True, rng)


@settings(max_examples=40, deadline=None)
@given(
    n_free=st.integers(0, 500), n_cage=st.integers(1, 100), fraction=st.sampled_from([0.25, 0.5])
)
def test_balanced_eval_takes_every_cage_and_samples_the_rest(n_free, n_cage, fraction):
    in_cage = labels(n_free, n_cage)
    rows = np.arange(in_cage.size)
    needed = round(n_cage * (1 - fraction) / fraction)
    if needed > n_free:
        with pytest.raises(ValueError, match="cannot make"):
            balanced_eval(in_cage, rows, fraction, np.random.default_rng(0))
        return
    comp = balanced_eval(in_cage, rows, fraction, np.random.default_rng(0))
    assert np.all(np.diff(comp.rows) > 0) and not comp.rotations.any()  # sorted, unique
    assert np.isin(np.flatnonzero(in_cage), comp.rows).all()
    assert in_cage[comp.rows].mean() == pytest.approx(fraction)


def test_cage_only_keeps_cages_in_four_turns():
    in_cage = labels(20, 5)
    rows = np.arange(25)
    cages = np.flatnonzero(in_cage)
    comp = cage_only(in_cage, rows, rotations=True)
    assert np.array_equal(comp.rows, np.repeat(cages, 4))
    assert np.array_equal(comp.rotations, np.tile([0, 1, 2, 3], 5))
    plain = cage_only(in_cage, rows, rotations=False)
    assert np.array_equal(plain.rows, cages) and not plain.rotations.any()
    with pytest.raises(ValueError, match="no C_cage"):
        cage_only(np.zeros(4, bool), np.arange(4), rotations=True)


# --- the data module on the shipped pc_band ---------------------------------------------------


@pytest.fixture(scope="module")
def store() -> DatasetStore:
    return DatasetStore.open(PC_BAND)


@pytest.fixture(scope="module")
def mask_dm() -> CageDataModule:
    dm = CageDataModule(str(PC_BAND), task="mask")
    dm.setup()
    return dm


def split_of(store: DatasetStore) -> dict[int, str]:
    return {rec.index: rec.split for rec in store.objects}


def test_splits_are_disjoint_by_object(mask_dm, store):
    split = split_of(store)
    seen = {}
    for name, ds in mask_dm.datasets.items():
        objects = set(np.unique(ds.shard.object_index[ds.rows]).tolist())
        assert {split[o] for o in objects} == {name}
        seen[name] = objects
    assert not (
        seen["train"] & seen["val"] or seen["train"] & seen["test"] or seen["val"] & seen["test"]
    )
    # with n_objects=None every training object takes part
    summary = mask_dm.summary()
    assert len(seen["train"]) == summary["train"]["objects"] == 64


@pytest.mark.parametrize("cage_ratio", [0.05, 0.1, 0.15, 0.2])
def test_realised_cage_ratio(cage_ratio):
    dm = CageDataModule(str(PC_BAND), cage_ratio=cage_ratio)
    train = dm.summary()["train"]
    assert train["configurations"] - train["cage_configurations"] == train["size"] - train["cage"]
    assert abs(train["cage"] - cage_ratio * train["size"]) <= 1


def test_n_objects_subset_is_seeded_and_leaves_eval_sets_alone(mask_dm, store):
    split = split_of(store)
    a = CageDataModule(str(PC_BAND), n_objects=10, seed=0)
    b = CageDataModule(str(PC_BAND), n_objects=10, seed=0, cage_ratio=0.2)
    c = CageDataModule(str(PC_BAND), n_objects=10, seed=1)
    for dm in (a, b, c):
        dm.setup()
    objects = {
        name: np.unique(dm.datasets["train"].shard.object_index[dm.datasets["train"].rows])
        for name, dm in {"a": a, "b": b, "c": c}.items()
    }
    assert objects["a"].size == 10 and {split[o] for o in objects["a"].tolist()} == {"train"}
    assert np.array_equal(objects["a"], objects["b"])  # the ratio does not move the subset
    assert not np.array_equal(objects["a"], objects["c"])
    assert a.summary()["train"]["objects"] == 10
    for name in ("val", "test"):
        assert np.array_equal(a.datasets[name].rows, mask_dm.datasets[name].rows)


def test_rotated_copies_are_exact_rot90(mask_dm, store):
    train = mask_dm.datasets["train"]
    in_cage = train.shard.labels.in_cage[train.rows]
    # the copies of one cage row cycle 0, 1, 2, 3, 0, ... quarter turns
    row = train.rows[in_cage][0]
    turns = train.rotations[train.rows == row]
    assert np.array_equal(turns, np.arange(turns.size) % 4) and turns.size >= 4
    items = [int(np.flatnonzero((train.rows == row) & (train.rotations == k))[0]) for k in range(4)]
    items += [int(np.flatnonzero(~in_cage & (train.rotations == k))[0]) for k in (1, 2, 3)]
    plain = CageDataset(
        store.object_disks(), train.shard, store.tool_kinds, rows=train.rows[items]
    ).images(np.arange(len(items)))
    turned = train.images(items)
    for b, item in enumerate(items):
        k = int(train.rotations[item])
        assert np.array_equal(turned[b], np.rot90(plain[b], k, axes=(1, 2)))
        assert k == 0 or not np.array_equal(turned[b], plain[b])


def test_eval_sets_are_half_cage(mask_dm):
    summary = mask_dm.summary()
    for name in ("val", "test"):
        ds = mask_dm.datasets[name]
        assert summary[name]["cage_fraction"] == 0.5
        assert summary[name]["cage"] == summary[name]["cage_configurations"]
        assert np.unique(ds.rows).size == len(ds) and not ds.rotations.any()


def test_clearance_sets_hold_only_cages():
    dm = CageDataModule(str(PC_BAND), task="clearance")
    summary = dm.summary()
    for name, ds in dm.datasets.items():
        assert ds.shard.labels.in_cage[ds.rows].all()
        copies = 4 if name == "train" else 1
        assert len(ds) == copies * summary[name]["cage_configurations"]
    assert np.array_equal(np.bincount(dm.datasets["train"].rotations), [403] * 4)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"batch_size": -1}, "batch_size"),
        ({"cage_ratio": 1.5}, "cage_ratio"),
        ({"cage_ratio": 0.0}, "cage_ratio"),
        ({"eval_cage_fraction": 1.0}, "eval_cage_fraction"),
        ({"n_objects": 0}, "n_objects"),
        ({"num_workers": -1}, "num_workers"),
        ({"seed": -3}, "seed"),
        ({"task": "grasp"}, "task"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        CageDataModule(str(PC_BAND), **kwargs)


def test_one_object_subsets_always_hold_a_cage(tmp_path, store):
    """Training objects without C_cage rows are never drawn: with every cage removed from all
    but two training objects, each seed's one-object subset is one of those two."""
    shard = store.load_all()
    train = [r.index for r in store.objects if r.split == "train"]
    keep_cages = np.isin(shard.object_index, train[:2]) | ~np.isin(shard.object_index, train)
    root = write_copy(tmp_path / "two_caged", store,
                      shard.subset(np.flatnonzero(keep_cages | ~shard.labels.in_cage)))
    for seed in range(6):
        dm = CageDataModule(str(root), n_objects=1, seed=seed)
        dm.setup()
        drawn = np.unique(dm.datasets["train"].shard.object_index[dm.datasets["train"].rows])
        assert drawn.tolist() in ([train[0]], [train[1]])
    with pytest.raises(ValueError, match=r"two_caged: split 'train'.*2 of 64 eligible"):
        CageDataModule(str(root), n_objects=3).setup()


def test_too_many_objects_names_root_and_split():
    dm = CageDataModule(str(PC_BAND), n_objects=65)
    with pytest.raises(ValueError, match=r"pc_band: split 'train'.*n_objects"):
        dm.setup()


def test_split_without_cages_names_root_and_split(tmp_path, store):
    shard = store.load_all()
    val = np.isin(shard.object_index, [r.index for r in store.objects if r.split == "val"])
    keep = shard.subset(np.flatnonzero(~(val & shard.labels.in_cage)))
    root = write_copy(tmp_path / "no_val_cages", store, keep)
    with pytest.raises(ValueError, match=r"no_val_cages: split 'val'.*0 C_cage"):
        CageDataModule(str(root)).setup()


def write_copy(root: Path, store: DatasetStore, shard) -> Path:
    """A dataset at ``root`` with the objects and tool kinds of ``store`` and rows ``shard``."""
    (root / "shards").mkdir(parents=True)
    objects_sha = write_object_table(root / "objects.parquet", store.objects)
    shard_sha = write_shard(root / "shards" / "s.parquet", shard)
    manifest = store.manifest
    write_manifest(
        root,
        Manifest(
            format_version=manifest.format_version,
            name="copy",
            params={},
            tool_kinds=manifest.tool_kinds,
            objects_file="objects.parquet",
            objects_sha256=objects_sha,
            shards=[ShardInfo("shards/s.parquet", len(shard), shard_sha)],
        ),
    )
    return root


def test_loader_batches_match_the_contract(mask_dm):
    images, targets = next(iter(mask_dm.train_dataloader()))
    assert images.shape == (100, 2, 64, 64) and images.dtype == torch.float32
    assert set(targets) == {"in_cage", "q_cl", "eps_col", "object_index"}
    for name in ("in_cage", "q_cl", "eps_col"):
        assert targets[name].shape == (100,) and targets[name].dtype == torch.float32
    assert targets["object_index"].dtype == torch.int64
    assert images.min() >= 0.0 and images.max() <= 1.0


def test_train_shuffle_is_seeded_and_eval_keeps_order(mask_dm):
    def first(loader):
        return next(iter(loader))[1]["object_index"]

    assert torch.equal(first(mask_dm.train_dataloader()), first(mask_dm.train_dataloader()))
    other = CageDataModule(str(PC_BAND), seed=1)
    other.setup()
    assert not torch.equal(first(mask_dm.train_dataloader()), first(other.train_dataloader()))
    val = mask_dm.datasets["val"]
    expected = val.shard.object_index[val.rows[:100]].astype(np.int64)
    assert np.array_equal(first(mask_dm.val_dataloader()).numpy(), expected)


def test_worker_loader_gives_the_same_batches():
    serial = CageDataModule(str(PC_BAND), task="clearance", batch_size=50)
    workers = CageDataModule(str(PC_BAND), task="clearance", batch_size=50, num_workers=1)
    loader = workers.train_dataloader()
    assert loader.persistent_workers
    for (xa, ya), (xb, yb) in zip(serial.train_dataloader(), loader, strict=True):
        assert torch.equal(xa, xb) and torch.equal(ya["q_cl"], yb["q_cl"])


def _batches(loader, n: int | None = None) -> list[list[int]]:
    """The first ``n`` batches (all when None) of a loader of ``range`` items, as lists."""
    out = []
    for batch in loader:
        if n is not None and len(out) == n:
            break
        out.append(batch.tolist())
    return out


@pytest.mark.parametrize("drop_last", [False, True])
def test_the_training_order_is_torchs_seeded_shuffle(drop_last):
    """A run that is never resumed sees the batches of ``DataLoader(shuffle=True)`` on the
    seeded generator, epoch after epoch, whole or cut short: runs made before the resumable
    sampler keep their numbers."""
    data = torch.arange(50)
    ours = split_loader(data, 8, True, seed=3, drop_last=drop_last)
    torchs = torch.utils.data.DataLoader(data, 8, shuffle=True, drop_last=drop_last,
                                         generator=torch.Generator().manual_seed(3))
    for n in (None, 2, None, 3):  # whole passes and passes cut short, as limit_train_batches
        assert _batches(ours, n) == _batches(torchs, n)


@pytest.mark.parametrize(("epoch", "done"), [(0, 2), (1, 0), (1, 4), (1, 7), (2, 6)])
def test_a_loaded_sampler_state_resumes_the_pass(epoch, done):
    """Stop after ``done`` batches (of 7) of epoch ``epoch`` and load the state into a new
    loader: it gives the rest of that pass and the next pass of a loader never stopped."""
    data, steps = torch.arange(50), [0]
    never_stopped = split_loader(data, 8, True, seed=5)
    passes = []
    for e in range(epoch + 2):
        never_stopped.sampler.set_epoch(e)
        passes.append(_batches(never_stopped))
    stopped = split_loader(data, 8, True, seed=5, steps=lambda: steps[0])
    for e in range(epoch):
        stopped.sampler.set_epoch(e)
        steps[0] += len(_batches(stopped))
    stopped.sampler.set_epoch(epoch)
    steps[0] += len(_batches(stopped, done))
    resumed = split_loader(data, 8, True, seed=5, steps=lambda: steps[0])
    resumed.load_state_dict(stopped.state_dict())
    resumed.sampler.set_epoch(epoch)
    assert _batches(resumed) == passes[epoch][done:]
    resumed.sampler.set_epoch(epoch + 1)
    assert _batches(resumed) == passes[epoch + 1]


def test_a_sampler_state_of_a_later_epoch_is_refused():
    data, steps = torch.arange(20), [0]
    loader = split_loader(data, 4, True, seed=0, steps=lambda: steps[0])
    for e in range(3):
        loader.sampler.set_epoch(e)
        _batches(loader, 1)
    other = split_loader(data, 4, True, seed=0, steps=lambda: steps[0])
    other.load_state_dict(loader.state_dict())
    with pytest.raises(ValueError, match="loader state is of epoch 2, after the epoch 1"):
        other.sampler.set_epoch(1)
