"""The shape VAE: network shapes, loss, the object-image DataModule, train.py model=vae, the
checkpoint and the public encoder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import lightning
import numpy as np
import pytest
import torch

from cagelearn.checkpoints import load_encoder, load_model, read_checkpoint
from cagelearn.data.object_images import ObjectImageDataModule, augment, invert_half
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.models.vae import VAE, VAELitModule, block_channels, vae_loss
from cagelearn.render import render_object

ROOT = Path(__file__).resolve().parents[1]
TINY = {"width": 2, "max_channels": 8, "fc_dim": 32, "patch": 4}


def test_shapes_and_channels():
    net = VAE(**TINY).eval()
    x = torch.rand(3, 1, 256, 256)
    mu, logvar = net.encode(x)
    assert mu.shape == logvar.shape == (3, 128)
    logits, mu2, _ = net(x)
    assert logits.shape == (3, 1, 256, 256)
    torch.testing.assert_close(mu, mu2)
    assert block_channels(32, 256) == [32, 64, 128, 256, 256, 256, 256]
    paper = VAE(width=4, max_channels=8, fc_dim=16, patch=1, image_size=64)  # plain ResNet
    assert paper(torch.rand(2, 1, 64, 64))[0].shape == (2, 1, 64, 64)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match=r"multiple of patch \* 64 = 256, got 128"):
        VAE(patch=4, image_size=128)
    with pytest.raises(ValueError, match="dropout"):
        VAE(dropout=1.0)
    with pytest.raises(ValueError, match="width must be an integer >= 1, got 0"):
        VAE(width=0)
    with pytest.raises(ValueError, match=r"images must have shape \(B, 1, 256, 256\)"):
        VAE(**TINY).encode(torch.rand(2, 256, 256))
    with pytest.raises(ValueError, match="task must be 'vae', got 'mask'"):
        VAELitModule(task="mask")
    with pytest.raises(ValueError, match="beta must be > 0, got 0"):
        VAELitModule(beta=0)
    with pytest.raises(ValueError, match="augmentation must be one of"):
        ObjectImageDataModule("x", augmentation="shear")
    with pytest.raises(ValueError, match="batch_size must be an integer >= 2, got 1"):
        ObjectImageDataModule("x", batch_size=1)


def test_loss_known_values():
    x = torch.tensor([[[[1.0, 0.0]]]])
    logits = torch.zeros_like(x)
    mu, logvar = torch.zeros(1, 3), torch.zeros(1, 3)
    terms = vae_loss(logits, x, mu, logvar, beta=2.0)
    torch.testing.assert_close(terms["recon"], torch.tensor(2 * np.log(2.0), dtype=torch.float32))
    assert terms["kl"] == 0
    terms = vae_loss(logits, x, torch.ones(1, 3), logvar, beta=2.0)  # KL = 3 * 0.5
    torch.testing.assert_close(terms["loss"], terms["recon"] + 2.0 * 1.5)


def test_overfits_a_tiny_batch():
    """30 Adam steps on 4 object images (2 inverted) more than halve the loss."""
    lightning.seed_everything(1)
    disks = [np.array([[0.0, 0.0, 8.0]]), np.array([[-5.0, 3.0, 6.0], [5.0, -3.0, 4.0]])]
    images = torch.from_numpy(np.stack([render_object(d) for d in disks]))[:, None]
    images = invert_half(torch.cat([images, images]))
    net = VAE(**TINY, dropout=0.0)
    opt = torch.optim.Adam(net.parameters(), lr=3e-2)
    losses = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # two threads on the shared 2-core machine are many times slower
    try:
        for _ in range(30):
            logits, mu, logvar = net(images)
            loss = vae_loss(logits, images, mu, logvar, beta=1.0)["loss"]
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
    finally:
        torch.set_num_threads(threads)
    assert np.all(np.isfinite(losses))
    assert losses[-1] < 0.5 * losses[0]


def test_invert_half_and_augment():
    images = torch.zeros(6, 1, 8, 8)
    fixed = invert_half(images)
    assert fixed[:, 0, 0, 0].tolist() == [0, 1, 0, 1, 0, 1]
    gen = torch.Generator().manual_seed(0)
    drawn = invert_half(images, gen)
    assert drawn[:, 0, 0, 0].sum() == 3 and images.sum() == 0  # exactly half, input untouched
    again = invert_half(images, torch.Generator().manual_seed(0))
    assert torch.equal(drawn, again)  # seeded
    square = torch.from_numpy(render_object(np.array([[6.0, 2.0, 5.0]])))[None, None]
    batch = square.repeat(16, 1, 1, 1)
    quarter = augment(batch, "quarter", gen)
    for image in quarter:  # exact: some quarter turn and mirror of the input
        candidates = [torch.rot90(f, k, (-2, -1)) for f in (square[0], square[0].flip(-1))
                      for k in range(4)]
        assert any(torch.equal(image, c) for c in candidates)
    rotated = augment(batch, "rotate", gen)
    area = batch.sum((1, 2, 3))
    torch.testing.assert_close(rotated.sum((1, 2, 3)), area, rtol=0.01, atol=0)  # area kept
    assert not torch.equal(rotated[0], rotated[1])


@pytest.fixture(scope="module")
def datamodule():
    dm = ObjectImageDataModule(str(SHIPPED_DATASETS["pc_band"]), library_shapes=2, batch_size=4)
    dm.setup()
    return dm


def test_datamodule_splits_and_batches(datamodule):
    summary = datamodule.summary()
    assert summary["train"] == {"images": 64 + 2, "dataset_objects": 64, "library_shapes": 2}
    assert summary["val"]["images"] == summary["test"]["images"] == 8
    batch = next(iter(datamodule.train_dataloader()))
    assert batch.shape == (4, 1, 256, 256) and batch.dtype == torch.float32
    assert batch.min() >= 0 and batch.max() <= 1
    seen = datamodule.transform(batch, training=True)
    inverted = (seen.mean((1, 2, 3)) > 0.5).sum()  # objects cover < half the image
    assert inverted == 2
    val = next(iter(datamodule.val_dataloader()))
    assert torch.equal(datamodule.transform(val, training=False)[0], val[0])
    assert torch.equal(datamodule.transform(val, training=False)[1], 1 - val[1])


@pytest.fixture(scope="module")
def vae_run(tmp_path_factory) -> Path:
    """``python train.py model=vae`` with a tiny model and 3 training batches."""
    run = tmp_path_factory.mktemp("vae_run")
    command = [
        sys.executable, "train.py", "model=vae", "debug=limit", f"hydra.run.dir={run}",
        "data.library_shapes=0", "data.batch_size=8", "model.width=2", "model.max_channels=8",
        "model.fc_dim=32", "num_threads=1",
    ]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return run


def test_train_py_writes_metrics_and_tensorboard(vae_run):
    metrics = json.loads((vae_run / "metrics.json").read_text())
    assert metrics["monitor"] == "val/loss"
    for key in ("test/loss", "test/recon", "test/kl", "best/val/loss"):
        assert np.isfinite(metrics[key]), key
    assert metrics["global_step"] == 3
    events = list((vae_run / "tensorboard").glob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = {}
    for event in events:
        acc = EventAccumulator(str(event), size_guidance={"images": 0, "histograms": 0})
        acc.Reload()
        for kind, names in acc.Tags().items():
            if isinstance(names, list):
                tags.setdefault(kind, set()).update(names)
    assert "val/reconstructions" in tags["images"]
    assert {"val/latent_mu", "val/latent_var", "val/kl_per_dim"} <= tags["histograms"]


def test_checkpoint_and_encoder(vae_run):
    path = Path(json.loads((vae_run / "metrics.json").read_text())["best_model_path"])
    assert read_checkpoint(path, task="vae")["hyper_parameters"]["latent_dim"] == 128
    with pytest.raises(ValueError, match="holds a 'vae' model, expected 'mask'"):
        read_checkpoint(path, task="mask")
    model = load_model(path, task="vae")
    assert isinstance(model, VAELitModule) and not model.training
    encode = load_encoder(path)
    images = np.stack([render_object(np.array([[0.0, 0.0, r]])) for r in (4.0, 8.0, 12.0)])
    codes = encode(images)
    assert codes.shape == (3, 128) and codes.dtype == np.float32
    with torch.inference_mode():
        expected = model.net.encode(torch.from_numpy(images)[:, None])[0].numpy()
    np.testing.assert_allclose(codes, expected, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(load_encoder(path, batch_size=2)(images), codes, atol=1e-6)
    with pytest.raises(ValueError, match=r"images must have shape \(B, 256, 256\)"):
        encode(images[:, :64, :64])
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        encode(images * 2)
    with pytest.raises(FileNotFoundError):
        load_encoder(vae_run / "missing.ckpt")
