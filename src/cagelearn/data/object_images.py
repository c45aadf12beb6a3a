"""``ObjectImageDataModule``: 256 x 256 object images for the shape VAE (paper Sec. 8.4.1).

The objects are those of a dataset's object table, split train / val / test as the table says,
rendered with :func:`cagelearn.render.render_object`; the training set can be enlarged with
freshly generated library shapes (:func:`cagelearn.shapes.library_shape` of ``library_seed``,
under the procedural mix or the dataset's own, approximated by disks as the dataset generator
does), which are never in val / test: their seed is not the dataset's, and a shape that is a
val / test object in another pose or size (the same mesh, the same glyph:
:func:`cagelearn.shapes.shape_key`) is skipped.

Batches are images ``(B, 1, S, S)`` float32 in [0, 1]. After a batch reaches its device
(:meth:`ObjectImageDataModule.on_after_batch_transfer`), training batches are augmented
(:func:`augment`: a random rotation, arbitrary or by quarter turns, and a random mirror) and half
of every batch is inverted (:func:`invert_half`: ``1 - image``, at random positions in training,
at the odd positions in val / test), as the paper does against collapse to all-black or
all-white reconstructions. All randomness comes from ``seed``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Collection
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader
from tqdm import tqdm

from cagelearn.data.composition import SPLITS
from cagelearn.data.loaders import split_loader, trainer_steps
from cagelearn.data.schema import atomic_write_bytes
from cagelearn.data.store import DatasetStore
from cagelearn.disks import approximate_by_disks
from cagelearn.render import OBJECT_IMAGE_SIZE, render_object
from cagelearn.shapes import ShapeMix, library_shape, shape_key
from cagelearn.validation import check_int

AUGMENTATIONS = ("rotate", "quarter", "none")
"""``rotate``: a uniform angle in [0, 2 pi) and a mirror; ``quarter``: one of the 8 exact
symmetries of the square (quarter turns and mirrors); ``none``."""

DEFAULT_LIBRARY_SEED = 1000
"""Seed of the extra library shapes: not a dataset seed, so they are not dataset objects."""

LIBRARY_MIXES = ("procedural", "dataset")
"""What the extra library shapes are drawn from: ``procedural`` (the procedural families and
glyphs, no meshes: ``ShapeMix()``) or ``dataset`` (the dataset's own mix: its ``mesh_fraction``
of mesh silhouettes, made by its ``mesh_slice``; needs ``cagelearn[meshes]``)."""


def render_objects(disks: list[np.ndarray], size: int, desc: str) -> torch.Tensor:
    """Images ``(N, 1, size, size)`` float32 of ``N`` disk unions ``(k, 3)`` each."""
    images = torch.empty((len(disks), 1, size, size), dtype=torch.float32)
    for k, d in enumerate(tqdm(disks, desc=desc, leave=False, disable=len(disks) < 100)):
        images[k, 0] = torch.from_numpy(render_object(d, size))
    return images


def library_disks(n: int, seed: int, max_disks: int = 100, mix: ShapeMix | None = None,
                  exclude: Collection[str] = ()) -> list[np.ndarray]:
    """Disk unions ``(k, 3)`` (workspace units, ``max_disks`` each) of the first ``n`` library
    shapes of ``seed`` under ``mix`` (default: procedural) whose :func:`shape_key` is not in
    ``exclude``, in library order."""
    disks: list[np.ndarray] = []
    index = 0
    with tqdm(total=n, desc="library shapes", leave=False, disable=n < 50) as bar:
        while len(disks) < n:
            shape = library_shape(seed, index, mix)
            index += 1
            if shape_key(shape.source) not in exclude:
                disks.append(approximate_by_disks(shape.polygon, max_disks=max_disks).disks)
                bar.update()
    return disks


def cached_library_disks(n: int, seed: int, max_disks: int, mix: ShapeMix,
                         exclude: Collection[str], cache_dir: Path | None) -> list[np.ndarray]:
    """:func:`library_disks`, kept in ``cache_dir`` (None: not cached) as one ``.npz`` per
    argument set (the disks are exact float64: the images are those made without the cache).
    Delete the folder after changing the shape library."""
    if cache_dir is None:
        return library_disks(n, seed, max_disks, mix, exclude)
    key = json.dumps({"n": n, "seed": seed, "max_disks": max_disks,
                      "mesh_fraction": mix.mesh_fraction, "mesh_slice": mix.mesh_slice,
                      "exclude": sorted(exclude)}, sort_keys=True)
    path = Path(cache_dir) / f"library-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
    if path.is_file():
        with np.load(path) as cached:
            return np.split(cached["disks"], np.cumsum(cached["counts"])[:-1])
    disks = library_disks(n, seed, max_disks, mix, exclude)
    buffer = io.BytesIO()
    np.savez(buffer, disks=np.concatenate(disks), counts=np.array([len(d) for d in disks]))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buffer.getvalue())
    return disks


def invert_half(images: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
    """``images`` ``(B, ...)`` with ``B // 2`` of them replaced by ``1 - image``: at positions
    drawn from ``generator`` (CPU), or at the odd positions when it is None. A new tensor."""
    b = images.shape[0]
    if generator is None:
        chosen = torch.arange(1, b, 2)
    else:
        chosen = torch.randperm(b, generator=generator)[: b // 2]
    out = images.clone()
    chosen = chosen.to(images.device)
    out[chosen] = 1.0 - out[chosen]
    return out


def augment(images: torch.Tensor, kind: str, generator: torch.Generator) -> torch.Tensor:
    """``images`` ``(B, 1, S, S)`` each transformed at random (see :data:`AUGMENTATIONS`).

    ``quarter`` is exact (``torch.rot90`` / ``flip``: the pixel grid is symmetric about the
    origin); ``rotate`` resamples bilinearly about the image centre (the origin), background 0.
    """
    if kind not in AUGMENTATIONS:
        raise ValueError(f"augmentation must be one of {AUGMENTATIONS}, got {kind!r}")
    b = images.shape[0]
    if kind == "none" or b == 0:
        return images
    mirror = torch.randint(0, 2, (b,), generator=generator).bool().to(images.device)
    images = torch.where(mirror[:, None, None, None], images.flip(-1), images)
    if kind == "quarter":
        turns = torch.randint(0, 4, (b,), generator=generator)
        out = images.clone()
        for k in range(1, 4):
            chosen = (turns == k).nonzero()[:, 0].to(images.device)
            out[chosen] = torch.rot90(images[chosen], k, dims=(-2, -1))
        return out
    angle = torch.rand(b, generator=generator, dtype=torch.float64) * (2 * math.pi)
    cos, sin = torch.cos(angle), torch.sin(angle)
    theta = torch.stack(
        [torch.stack([cos, -sin, torch.zeros(b, dtype=torch.float64)], 1),
         torch.stack([sin, cos, torch.zeros(b, dtype=torch.float64)], 1)], 1
    ).to(images.device, images.dtype)
    grid = F.affine_grid(theta, list(images.shape), align_corners=False)
    return F.grid_sample(images, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


class ObjectImageDataModule(L.LightningDataModule):
    """Object images of the dataset at ``root`` (see the module docstring).

    Args:
        root: dataset folder (``manifest.json`` inside); its object table gives the objects and
            their split.
        library_shapes: extra training objects: the first this many library shapes of
            ``library_seed`` under ``library_mix`` that are no val / test object in another
            pose or size (0: none). Making them costs ~30 ms each (disk approximation), a mesh
            object ~0.1 s more (cached in ``cache_dir``).
        library_seed: seed of the extra shapes; must differ from the dataset's seed.
        library_mix: one of :data:`LIBRARY_MIXES`.
        cache_dir: folder caching the extra shapes' disks (None: no cache).
        image_size: side of the images in pixels (the paper: 256; 0.25 units/px at 256).
        augmentation: training augmentation, one of :data:`AUGMENTATIONS`.
        invert: invert half of each batch (the paper); False: never.
        batch_size: images per batch (the paper: 32); training drops a last incomplete batch.
        num_workers: DataLoader worker processes (the images are in memory: 0 is fine).
        seed: seeds the training shuffle, the augmentation and the inversion.
        pin_memory: passed to the DataLoaders.
    """

    def __init__(
        self,
        root: str,
        library_shapes: int = 0,
        library_seed: int = DEFAULT_LIBRARY_SEED,
        library_mix: str = "procedural",
        cache_dir: str | None = None,
        image_size: int = OBJECT_IMAGE_SIZE,
        augmentation: str = "rotate",
        invert: bool = True,
        batch_size: int = 32,
        num_workers: int = 0,
        seed: int = 0,
        pin_memory: bool = False,
    ) -> None:
        super().__init__()
        if augmentation not in AUGMENTATIONS:
            raise ValueError(f"augmentation must be one of {AUGMENTATIONS}, got {augmentation!r}")
        if library_mix not in LIBRARY_MIXES:
            raise ValueError(f"library_mix must be one of {LIBRARY_MIXES}, got {library_mix!r}")
        self.root = Path(root)
        self.library_shapes = check_int("library_shapes", library_shapes, 0)
        self.library_seed = check_int("library_seed", library_seed, 0)
        self.library_mix = library_mix
        self.cache_dir = None if cache_dir is None else Path(cache_dir)
        self.image_size = check_int("image_size", image_size, 1)
        self.augmentation = augmentation
        self.invert = bool(invert)
        self.batch_size = check_int("batch_size", batch_size, 2)
        self.num_workers = check_int("num_workers", num_workers, 0)
        self.seed = check_int("seed", seed, 0)
        self.pin_memory = bool(pin_memory)
        self.images: dict[str, torch.Tensor] = {}
        self._counts: dict[str, dict[str, int]] = {}
        self._generator = torch.Generator().manual_seed(self.seed)

    def setup(self, stage: str | None = None) -> None:
        """Render every object (once; later calls do nothing)."""
        if self.images:
            return
        store = DatasetStore.open(self.root)
        images, counts = {}, {}
        for split in SPLITS:
            disks = [rec.disks for rec in store.objects if rec.split == split]
            if not disks:
                raise ValueError(f"{self.root}: the object table has no {split!r} object")
            counts[split] = {"dataset_objects": len(disks), "library_shapes": 0}
            if split == "train" and self.library_shapes:
                disks += self._library_disks(store)
                counts[split]["library_shapes"] = self.library_shapes
            images[split] = render_objects(disks, self.image_size, f"rendering {split}")
        if images["train"].shape[0] < self.batch_size:
            raise ValueError(
                f"{self.root}: {images['train'].shape[0]} training images, fewer than "
                f"batch_size {self.batch_size}"
            )
        self.images, self._counts = images, counts

    def _library_disks(self, store: DatasetStore) -> list[np.ndarray]:
        """The extra training shapes (``library_shapes`` of them) for the dataset ``store``."""
        params = store.manifest.params
        if self.library_seed == int(params["seed"]):
            raise ValueError(f"library_seed {self.library_seed} is the seed of {self.root}: its "
                             "library shapes are the dataset's own objects and query top-ups")
        mix = (ShapeMix(float(params.get("mesh_fraction", 0.0)),
                        str(params.get("mesh_slice", "projection")))
               if self.library_mix == "dataset" else ShapeMix())
        keys = (shape_key(rec.source) for rec in store.objects if rec.split != "train")
        held = {key for key in keys if key is not None}
        return cached_library_disks(self.library_shapes, self.library_seed,
                                    int(params.get("max_disks", 100)), mix, held, self.cache_dir)

    def _loader(self, split: str) -> DataLoader:
        self.setup()
        return split_loader(self.images[split], self.batch_size, False, self.seed,
                            self.num_workers, self.pin_memory)

    def train_dataloader(self) -> DataLoader:
        """Shuffled (seeded) batches of the training images, not yet augmented or inverted; a
        resumed fit goes on with the batches of the run it resumes."""
        self.setup()
        return split_loader(  # drop_last: BatchNorm needs more than one image per batch
            self.images["train"], self.batch_size, True, self.seed, self.num_workers,
            self.pin_memory, drop_last=True, steps=trainer_steps(self))

    def state_dict(self) -> dict[str, Any]:
        """Lightning hook: the augmentation generator's state, in every checkpoint."""
        return {"augmentation": self._generator.get_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Lightning hook, on resuming: the augmentation generator as it was."""
        if "augmentation" in state_dict:
            self._generator.set_state(state_dict["augmentation"])

    def val_dataloader(self) -> DataLoader:
        return self._loader("val")

    def test_dataloader(self) -> DataLoader:
        return self._loader("test")

    def transform(self, images: torch.Tensor, training: bool) -> torch.Tensor:
        """A batch as the model sees it: augmented (training only), then half inverted."""
        if training:
            images = augment(images, self.augmentation, self._generator)
        if self.invert:
            images = invert_half(images, self._generator if training else None)
        return images

    def on_after_batch_transfer(self, batch: torch.Tensor, dataloader_idx: int) -> torch.Tensor:
        """Lightning hook: :meth:`transform` of every batch on its device."""
        return self.transform(batch, training=self.trainer is not None and self.trainer.training)

    def summary(self) -> dict[str, Any]:
        """Plain-typed description for logging: root, image size, augmentation and per split
        the ``images``, ``dataset_objects`` and ``library_shapes``."""
        self.setup()
        out: dict[str, Any] = {
            "root": str(self.root), "image_size": self.image_size,
            "augmentation": self.augmentation, "invert": self.invert,
            "library_seed": self.library_seed, "library_mix": self.library_mix,
        }
        for split in SPLITS:
            out[split] = {"images": int(self.images[split].shape[0]), **self._counts[split]}
        return out
