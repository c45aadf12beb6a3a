"""The shape VAE of the paper's cage acquisition (Sec. 8.4.1) and its public encoder.

* :class:`VAE`: ResNet-style encoder (a stem convolution, then six residual blocks that each
  halve the map: 256 -> 4 px at ``patch`` 1, the paper size; 64 -> 1 px at the CPU default
  ``patch`` 4), a fully connected layer of ``fc_dim`` (1024) units with dropout, and a 128-d
  Gaussian posterior ``(mu, logvar)``; the decoder mirrors it (fully connected layers, six
  residual blocks that each double the map, a 1-channel logit convolution).
  "Skip connections" are the residual shortcuts of every block.
* Likelihood: Bernoulli on each pixel (BCE with logits against the coverage image); loss =
  reconstruction + ``beta`` * KL(q(z|x) || N(0, I)), both summed over pixels / latent dims and
  averaged over the batch (nats per image).
* :class:`VAELitModule`: training, TensorBoard reconstructions and latent statistics.
* :func:`cagelearn.checkpoints.load_encoder`: images ``(B, 256, 256)`` in [0, 1] -> latent
  means ``(B, 128)``.

Images are object images of :func:`cagelearn.render.render_object` (docs/conventions.md):
``(B, 1, S, S)`` float32 coverage, object = 1. Training inverts half of each batch (1 - image,
see :mod:`cagelearn.data.object_images`), so the model sees both polarities.
"""

from __future__ import annotations

import math

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.loggers import TensorBoardLogger
from matplotlib.figure import Figure
from torch import nn

from cagelearn.models.nets import count_parameters
from cagelearn.render import OBJECT_IMAGE_SIZE
from cagelearn.validation import check_int

N_BLOCKS = 6
"""Residual blocks of the encoder and of the decoder (the paper's six)."""

LATENT_DIM = 128
FC_DIM = 1024
RECON_GRID_SIZE = 8
"""Validation images shown with their reconstructions in TensorBoard."""

ACTIVE_VARIANCE = 0.01
"""A latent dimension is *active* when its posterior mean varies by more than this over the
evaluation set (variance of ``mu``; Burda et al.'s active-unit count)."""


def block_channels(width: int, max_channels: int) -> list[int]:
    """Channels at each encoder resolution: ``[stem, block 1, ..., block 6]``: ``width`` at full
    resolution, doubling per halving, capped at ``max_channels``."""
    return [min(width * 2**k, max_channels) for k in range(N_BLOCKS + 1)]


class ResBlock(nn.Module):
    """Residual block ``(B, C_in, H, W) -> (B, C_out, H', W')``: two 3x3 convolutions with
    BatchNorm and ReLU, plus the shortcut (identity, or a 1x1 convolution when the shape changes).

    ``scale`` 0.5 halves the map (stride-2 first convolution, stride-2 shortcut), 2 doubles it
    (nearest-neighbour upsampling before both branches), 1 keeps it.
    """

    def __init__(self, in_channels: int, out_channels: int, scale: float = 1.0):
        super().__init__()
        if scale not in (0.5, 1.0, 2.0):
            raise ValueError(f"scale must be 0.5, 1 or 2, got {scale!r}")
        stride = 2 if scale == 0.5 else 1
        self.upsample = nn.Upsample(scale_factor=2, mode="nearest") if scale == 2 else nn.Identity()
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(out_channels)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_channels)
        if in_channels == out_channels and scale == 1:
            self.shortcut: nn.Module = nn.Identity()
        else:
            self.shortcut = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, stride, bias=False),
                nn.BatchNorm2d(out_channels),
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.upsample(x)
        out = F.relu(self.bn1(self.conv1(x)), inplace=True)
        out = self.bn2(self.conv2(out))
        return F.relu(out + self.shortcut(x), inplace=True)


class VAE(nn.Module):
    """The shape VAE (module docstring): ``(B, 1, S, S)`` images <-> ``(B, latent_dim)`` codes.

    Args:
        width: channels of the full-resolution stem; they double per block up to
            ``max_channels`` (:func:`block_channels`). CPU default 8, paper-size 32.
        max_channels: cap on the channels (CPU default 64, paper-size 256).
        latent_dim: dimension of z (the paper: 128).
        fc_dim: units of the fully connected layer on each side (the paper: 1024).
        dropout: dropout probability after the fully connected layers (the paper: 0.2).
        image_size: ``S``, a multiple of ``64 * patch`` (the paper: 256).
        patch: side of the pixel patches the stem folds into channels (``PixelUnshuffle``) and
            the last layer unfolds (``PixelShuffle``); the blocks run at ``S / patch`` down to
            ``S / (64 * patch)``. 1 is the plain ResNet (paper size); the CPU default 4 makes a
            training step ~20x cheaper.
    """

    def __init__(
        self,
        width: int = 8,
        max_channels: int = 64,
        latent_dim: int = LATENT_DIM,
        fc_dim: int = FC_DIM,
        dropout: float = 0.2,
        image_size: int = OBJECT_IMAGE_SIZE,
        patch: int = 4,
    ):
        super().__init__()
        width = check_int("width", width, 1)
        self.patch = check_int("patch", patch, 1)
        max_channels = check_int("max_channels", max_channels, width)
        self.latent_dim = check_int("latent_dim", latent_dim, 1)
        fc_dim = check_int("fc_dim", fc_dim, 1)
        self.image_size = check_int("image_size", image_size, 64)
        inner_size = self.image_size // (self.patch * 2**N_BLOCKS)
        if inner_size * self.patch * 2**N_BLOCKS != self.image_size:
            raise ValueError(f"image_size must be a multiple of patch * {2**N_BLOCKS} = "
                             f"{self.patch * 2**N_BLOCKS}, got {image_size} (patch {patch})")
        if not 0 <= dropout < 1:
            raise ValueError(f"dropout must lie in [0, 1), got {dropout!r}")
        ch = block_channels(width, max_channels)
        self.inner_shape = (ch[-1], inner_size, inner_size)
        inner = math.prod(self.inner_shape)
        self.encoder = nn.Sequential(
            nn.PixelUnshuffle(self.patch),
            nn.Conv2d(self.patch**2, ch[0], 3, 1, 1, bias=False),
            nn.BatchNorm2d(ch[0]),
            nn.ReLU(inplace=True),
            *(ResBlock(ch[k], ch[k + 1], 0.5) for k in range(N_BLOCKS)),
            nn.Flatten(),
            nn.Linear(inner, fc_dim),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(fc_dim, 2 * self.latent_dim),
        )
        self.decoder_fc = nn.Sequential(
            nn.Linear(self.latent_dim, fc_dim),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(fc_dim, inner),
            nn.ReLU(inplace=True),
        )
        self.decoder = nn.Sequential(
            *(ResBlock(ch[k + 1], ch[k], 2.0) for k in reversed(range(N_BLOCKS))),
            nn.Conv2d(ch[0], self.patch**2, 3, 1, 1),
            nn.PixelShuffle(self.patch),
        )

    def check_images(self, x: torch.Tensor) -> None:
        """``ValueError`` unless ``x`` is ``(B, 1, S, S)`` floating point with ``B >= 1``."""
        expected = (1, self.image_size, self.image_size)
        if x.ndim != 4 or tuple(x.shape[1:]) != expected or x.shape[0] < 1:
            raise ValueError(f"images must have shape (B, {', '.join(map(str, expected))}), "
                             f"got {tuple(x.shape)}")
        if not x.is_floating_point():
            raise ValueError(f"images must be floating point, got {x.dtype}")

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mu, logvar)``, each ``(B, latent_dim)``, of images ``x`` ``(B, 1, S, S)``, [0, 1]."""
        self.check_images(x)
        mu, logvar = self.encoder(x).chunk(2, dim=1)
        return mu, logvar

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Pixel logits ``(B, 1, S, S)`` of codes ``z`` ``(B, latent_dim)``."""
        return self.decoder(self.decoder_fc(z).view(-1, *self.inner_shape))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(logits, mu, logvar)``: a reparameterised sample ``z = mu + sigma * eps`` decoded in
        training mode, ``z = mu`` in eval mode."""
        mu, logvar = self.encode(x)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if self.training else mu
        return self.decode(z), mu, logvar


def kl_per_dim(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, exp(logvar)) || N(0, 1)) of each latent dimension, ``(B, D)`` nats."""
    return 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)


def vae_loss(
    logits: torch.Tensor, x: torch.Tensor, mu: torch.Tensor, logvar: torch.Tensor, beta: float
) -> dict[str, torch.Tensor]:
    """``{"loss", "recon", "kl"}``, nats per image (batch means): ``recon`` the Bernoulli negative
    log-likelihood of ``x`` (BCE with ``logits``, summed over pixels), ``kl`` the KL to N(0, I)
    summed over dims, ``loss = recon + beta * kl``."""
    recon = F.binary_cross_entropy_with_logits(logits, x, reduction="none").flatten(1).sum(1)
    kl = kl_per_dim(mu, logvar).sum(1)
    return {"loss": (recon + beta * kl).mean(), "recon": recon.mean(), "kl": kl.mean()}


def image_grid(rows: list[torch.Tensor]) -> torch.Tensor:
    """``(1, R * S, N * S)`` image of ``R`` rows of ``N`` images ``(N, 1, S, S)`` each."""
    return torch.cat([torch.cat(list(row[:, 0]), dim=1) for row in rows], dim=0)[None]


def kl_per_dim_figure(kl: np.ndarray) -> Figure:
    """Bar chart of the mean KL (nats) of each latent dimension, largest first."""
    fig = Figure(figsize=(6, 2.6), layout="constrained")
    ax = fig.subplots()
    ax.bar(np.arange(kl.size), np.sort(kl)[::-1], width=1.0)
    ax.set(xlabel="latent dimension (sorted)", ylabel="KL (nats)", xlim=(-0.5, kl.size - 0.5))
    ax.grid(alpha=0.3, axis="y")
    return fig


class VAELitModule(L.LightningModule):
    """Training of :class:`VAE`; batches are images ``(B, 1, S, S)`` float32 in [0, 1].

    Logs ``{train,val,test}/loss``, ``/recon``, ``/kl`` (nats per image), ``/pixel_error``
    (fraction of pixels whose thresholded reconstruction differs from the thresholded input)
    and, on evaluation epochs, ``/active_dims``; TensorBoard also gets input / reconstruction
    grids, histograms of the posterior means and variances and the KL per dimension.

    Args:
        task: must be ``"vae"`` (lets :mod:`cagelearn.checkpoints` tell the checkpoint apart).
        width, max_channels, latent_dim, fc_dim, dropout, image_size, patch: see :class:`VAE`
            (the defaults are the CPU size; the paper size: width 32, max_channels 256, patch 1).
        beta: weight of the KL term (> 0; 1 is the plain ELBO).
        lr, weight_decay: Adam's learning rate and L2 weight decay.
    """

    def __init__(
        self,
        task: str = "vae",
        width: int = 8,
        max_channels: int = 64,
        latent_dim: int = LATENT_DIM,
        fc_dim: int = FC_DIM,
        dropout: float = 0.2,
        image_size: int = OBJECT_IMAGE_SIZE,
        patch: int = 4,
        beta: float = 1.0,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
    ):
        super().__init__()
        if task != "vae":
            raise ValueError(f"task must be 'vae', got {task!r}")
        for name, value in (("beta", beta), ("lr", lr)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not weight_decay >= 0:
            raise ValueError(f"weight_decay must be >= 0, got {weight_decay!r}")
        self.save_hyperparameters()
        self.net = VAE(width, max_channels, latent_dim, fc_dim, dropout, image_size, patch)
        self._eval: dict[str, list[torch.Tensor]] = {}
        self._grid: torch.Tensor | None = None

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(logits, mu, logvar)`` of :meth:`VAE.forward`."""
        return self.net(images)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr,
                                weight_decay=self.hparams.weight_decay)

    def on_train_start(self) -> None:
        self.log("model/params", float(count_parameters(self.net)))

    def _step(self, images: torch.Tensor, stage: str) -> tuple[torch.Tensor, ...]:
        logits, mu, logvar = self(images)
        terms = vae_loss(logits, images, mu, logvar, self.hparams.beta)
        terms["pixel_error"] = ((logits > 0) != (images > 0.5)).float().mean()
        for name, value in terms.items():
            self.log(f"{stage}/{name}", value, on_step=stage == "train", on_epoch=True,
                     prog_bar=name == "loss", batch_size=images.shape[0])
        return terms["loss"], logits, mu, logvar

    def training_step(self, batch: torch.Tensor, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")[0]

    def validation_step(self, batch: torch.Tensor, batch_idx: int) -> None:
        self._evaluation_step(batch, batch_idx, "val")

    def test_step(self, batch: torch.Tensor, batch_idx: int) -> None:
        self._evaluation_step(batch, batch_idx, "test")

    def _evaluation_step(self, images: torch.Tensor, batch_idx: int, stage: str) -> None:
        _, logits, mu, logvar = self._step(images, stage)
        store = self._eval.setdefault(stage, [])
        store.append(torch.stack([mu, logvar]).detach().cpu())
        if batch_idx == 0:
            n = RECON_GRID_SIZE
            self._grid = image_grid([images[:n].cpu(), torch.sigmoid(logits[:n]).cpu()])

    def on_validation_epoch_end(self) -> None:
        self._end_evaluation_epoch("val")

    def on_test_epoch_end(self) -> None:
        self._end_evaluation_epoch("test")

    def _end_evaluation_epoch(self, stage: str) -> None:
        stats = self._eval.pop(stage, None)
        if not stats:
            return
        mu, logvar = torch.cat(stats, dim=1)
        if mu.shape[0] > 1:
            active = (mu.var(dim=0) > ACTIVE_VARIANCE).sum()
            self.log(f"{stage}/active_dims", active.float())
        if self.trainer.sanity_checking:
            return
        kl = kl_per_dim(mu, logvar).mean(0)
        for writer in (lg.experiment for lg in self.loggers if isinstance(lg, TensorBoardLogger)):
            step = self.global_step
            writer.add_image(f"{stage}/reconstructions", self._grid, step)  # inputs over recons
            writer.add_histogram(f"{stage}/latent_mu", mu, step)
            writer.add_histogram(f"{stage}/latent_var", logvar.exp(), step)
            writer.add_histogram(f"{stage}/kl_per_dim", kl, step)
            writer.add_figure(f"{stage}/kl_per_dim_sorted", kl_per_dim_figure(kl.numpy()), step)
