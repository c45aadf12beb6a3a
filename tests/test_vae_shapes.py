"""The VAE's extra training shapes (``data.library_shapes`` under ``data.library_mix``: drawn
apart from the dataset's val / test objects, cached exactly) and its seeded augmentation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from cagelearn.data.object_images import (
    DEFAULT_LIBRARY_SEED,
    ObjectImageDataModule,
    library_disks,
    render_objects,
)
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.disks import approximate_by_disks
from cagelearn.shapes import ShapeMix, iter_library, library_shape, shape_key
from cagelearn.shapes.meshes import HELD_OUT_MESHES

SHIPPED = SHIPPED_DATASETS["pc_band"]
N_EXTRA = 24


def dataset_mix() -> ShapeMix:
    params = DatasetStore.open(SHIPPED).manifest.params
    return ShapeMix(params["mesh_fraction"], params["mesh_slice"])


def test_shape_keys():
    assert shape_key("mesh:random_urdfs/046/046.obj:pose 7 (p=0.045):projection "
                     "rotation=3.5006") == "mesh:random_urdfs/046/046.obj"
    glyph = "font:DejaVuSans.ttf:glyph 'A'"
    assert shape_key(f"{glyph} rotation=1.2") == glyph
    assert shape_key("procedural:star(tips[4],valleys[4],rounding=0.0171) rotation=0.4") is None


def test_default_extras_are_unchanged():
    """library_mix=procedural (the default) makes the images the first library shapes made."""
    dm = ObjectImageDataModule(str(SHIPPED), library_shapes=6, batch_size=4)
    dm.setup()
    store = DatasetStore.open(SHIPPED)
    disks = [r.disks for r in store.objects if r.split == "train"] + [
        approximate_by_disks(s.polygon, max_disks=100).disks
        for s in iter_library(6, DEFAULT_LIBRARY_SEED)]
    assert torch.equal(dm.images["train"], render_objects(disks, 256, "expected"))
    assert dm.summary()["library_mix"] == "procedural"


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> tuple[ObjectImageDataModule, Path]:
    """Shipped PC-band objects + N_EXTRA shapes of its mix, cached in a fresh folder."""
    cache = tmp_path_factory.mktemp("cache")
    dm = ObjectImageDataModule(str(SHIPPED), library_shapes=N_EXTRA, library_mix="dataset",
                               cache_dir=str(cache), batch_size=4)
    dm.setup()
    return dm, cache


def test_dataset_mix_extras_are_deterministic_cached_and_apart_from_val_test(mixed):
    dm, cache = mixed
    store = DatasetStore.open(SHIPPED)
    n_train = sum(r.split == "train" for r in store.objects)
    extras = dm.images["train"][n_train:]
    assert extras.shape == (N_EXTRA, 1, 256, 256)
    assert dm.summary()["train"] == {"images": n_train + N_EXTRA, "dataset_objects": n_train,
                                     "library_shapes": N_EXTRA}
    # no extra image is a val / test object's image, nor the same mesh or glyph in a new pose
    held = torch.cat([dm.images["val"], dm.images["test"]])
    assert not any(torch.equal(e, h) for e in extras for h in held)
    held_keys = {shape_key(r.source) for r in store.objects if r.split != "train"} - {None}
    assert any(k.startswith("mesh:") for k in held_keys)
    shapes = [library_shape(DEFAULT_LIBRARY_SEED, i, dataset_mix()) for i in range(N_EXTRA + 8)]
    kept = [s for s in shapes if shape_key(s.source) not in held_keys][:N_EXTRA]
    assert sum(s.family == "mesh" for s in kept) >= N_EXTRA // 4  # meshes are in the mix
    held_out_files = set(HELD_OUT_MESHES.values())
    assert not any(s.source.split(":")[1] in held_out_files for s in kept if s.family == "mesh")
    expected = [approximate_by_disks(s.polygon, max_disks=100).disks for s in kept]
    assert torch.equal(extras, render_objects(expected, 256, "expected"))
    # the cache holds them exactly; a second module reads them back
    assert len(list(cache.glob("library-*.npz"))) == 1
    again = ObjectImageDataModule(str(SHIPPED), library_shapes=N_EXTRA, library_mix="dataset",
                                  cache_dir=str(cache), batch_size=4)
    again.setup()
    assert torch.equal(again.images["train"], dm.images["train"])


def test_extras_skip_shapes_of_excluded_keys():
    mix = dataset_mix()
    first = next(i for i in range(50) if library_shape(7, i, mix).family == "mesh")
    key = shape_key(library_shape(7, first, mix).source)
    skipped = library_disks(first + 1, 7, mix=mix, exclude={key})
    plain = library_disks(first + 2, 7, mix=mix)
    wanted = plain[:first] + plain[first + 1:]
    assert len(skipped) == len(wanted) == first + 1
    assert all(np.array_equal(a, b) for a, b in zip(skipped, wanted, strict=True))


def test_bad_library_options_raise():
    with pytest.raises(ValueError, match="library_mix must be one of"):
        ObjectImageDataModule(str(SHIPPED), library_mix="meshes")
    dm = ObjectImageDataModule(str(SHIPPED), library_shapes=2, library_seed=0, batch_size=4)
    with pytest.raises(ValueError, match="library_seed 0 is the seed of"):
        dm.setup()


def test_augmented_batches_are_symmetries_and_seeded(mixed):
    dm, _ = mixed
    batch = next(iter(dm.train_dataloader()))

    def seen(seed: int) -> torch.Tensor:
        module = ObjectImageDataModule(str(SHIPPED), augmentation="quarter", invert=False,
                                       seed=seed)
        return module.transform(batch, training=True)

    out = seen(3)
    for image, original in zip(out, batch, strict=True):
        turns = [torch.rot90(f, k, (-2, -1)) for f in (original, original.flip(-1))
                 for k in range(4)]
        assert any(torch.equal(image, t) for t in turns)
    assert torch.equal(seen(3), out)  # the same seed, the same batch
    assert not all(torch.equal(seen(s), out) for s in (4, 5, 6))
