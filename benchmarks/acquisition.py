"""``python -m benchmarks.acquisition [--vae CKPT]``: timings of the acquisition distances.

One Hamming distance (two 256 x 256 binary images), one Hausdorff distance (disk centres of the
two shipped objects with the most disks), one VAE encoding (one 256 x 256 image; ``--vae`` a
checkpoint or run dir, else an untrained cpu-size VAE: the time does not depend on the
weights), and 360-rotation searches over ``--n-known`` known objects (the shipped objects, each
at several rotations). Medians, printed as a Markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from cagelearn.acquisition.distances import (
    HammingIndex,
    HausdorffIndex,
    hamming_distance,
    hausdorff_distance,
    latent_matrix,
)
from cagelearn.acquisition.retrieval import closest
from cagelearn.acquisition.views import binarize, query_views
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.evaluation.timing import median_seconds
from cagelearn.geometry import transform_disks
from cagelearn.render import render_object


def _encoder(path: str | None):
    """The VAE encoder of ``path``, or of an untrained default-size VAE (eval mode)."""
    if path:
        from cagelearn.checkpoints import load_encoder

        return load_encoder(path)
    from cagelearn.models.vae import VAE

    net = VAE().eval()

    def encode(images: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return net.encode(torch.from_numpy(images[:, None]))[0].numpy()

    return encode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-known", type=int, default=600)
    parser.add_argument("--vae", default=None,
                        help="VAE: pretrained, a checkpoint or a train.py run directory")
    args = parser.parse_args()
    store = DatasetStore.open(SHIPPED_DATASETS["pc_band"])
    disks = [rec.disks for rec in store.objects]
    rng = np.random.default_rng(0)
    known = [transform_disks(disks[k % len(disks)], theta=rng.uniform(0, 2 * np.pi))
             for k in range(args.n_known)]
    images = np.stack([render_object(d) for d in known])
    binary = binarize(images)
    rows: list[tuple[str, str]] = []

    t = median_seconds(lambda: hamming_distance(binary[0], binary[1]), repeats=200)
    rows.append(("one Hamming distance (256x256)", f"{1e3 * t:.4f} ms (paper 1.7 ms)"))
    largest = np.argsort([-len(d) for d in disks], kind="stable")
    a, b = disks[largest[0]][:, :2], disks[largest[1]][:, :2]
    t = median_seconds(lambda: hausdorff_distance(a, b), repeats=200)
    rows.append((f"one Hausdorff distance ({len(a)} x {len(b)} centres)",
                 f"{1e3 * t:.4f} ms (paper 0.5 ms)"))
    encode = _encoder(args.vae)
    t = median_seconds(lambda: encode(images[:1]), repeats=20)
    rows.append(("one VAE encoding (batch 1)", f"{1e3 * t:.2f} ms (paper 5 ms)"))
    t = median_seconds(lambda: encode(images[:64]), repeats=3)
    rows.append(("VAE encoding in batches of 64", f"{1e3 * t / 64:.2f} ms/image"))

    query = disks[2]
    t = median_seconds(lambda: query_views(query), repeats=5)
    rows.append(("360 query views (render 256x256 each)", f"{t:.3f} s"))
    views = query_views(query)
    hamming = HammingIndex(binary)
    t = median_seconds(lambda: closest(hamming.distances(binarize(views.images)), views.angles, 5),
                       repeats=5)
    rows.append((f"360-rotation Hamming search, {args.n_known} known", f"{t:.3f} s"))
    t_total = median_seconds(
        lambda: closest(hamming.distances(binarize(query_views(query).images)), views.angles, 5),
        repeats=5)
    rows.append(("  the same with the views rendered", f"{t_total:.3f} s"))
    hausdorff = HausdorffIndex([d[:, :2] for d in known])
    t = median_seconds(lambda: closest(hausdorff.distances(views.points), views.angles, 5),
                       repeats=3)
    rows.append((f"360-rotation Hausdorff search, {args.n_known} known", f"{t:.3f} s"))
    codes = encode(images)
    t0 = time.perf_counter()
    query_codes = encode(views.images)
    t_enc = time.perf_counter() - t0
    t = median_seconds(lambda: closest(latent_matrix(query_codes, codes), views.angles, 5),
                       repeats=20)
    rows.append((f"360-rotation VAE search, {args.n_known} known",
                 f"{t_enc:.3f} s encoding + {1e3 * t:.2f} ms distances"))

    print("| what | median |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
