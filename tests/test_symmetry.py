"""Test-time symmetrisation (cagelearn.models.symmetry): the mean over the square's symmetric
copies of an image is invariant under them, equals the mean of the single-view outputs, and
carries through the predictor, its frozen trace and a weights-only export."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cagelearn.checkpoints import export_weights, load_model
from cagelearn.models.lit import CageLitModule
from cagelearn.models.symmetry import SYMMETRY_VIEWS, square_views, symmetric_raw
from cagelearn.pipeline import frozen_copy


def _images(n: int = 6, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, 2, 64, 64, generator=g) > 0.9).float()


def _module(task: str, views: int) -> CageLitModule:
    torch.manual_seed(0)
    return CageLitModule(task=task, width=4, symmetry_views=views).eval()


def _distinct(copies: torch.Tensor) -> int:
    return len({c.numpy().tobytes() for c in copies})


@pytest.mark.parametrize("views", SYMMETRY_VIEWS)
def test_square_views_are_a_subgroup_closed_under_its_own_turns(views: int) -> None:
    """An asymmetric image has ``views`` distinct copies, the image first, and the copies of a
    quarter-turned image (views 4 and 8; a half turn for 2) are the same set."""
    image = torch.arange(2 * 5 * 5, dtype=torch.float32).reshape(1, 2, 5, 5)
    copies = square_views(image, views)
    assert copies.shape == (views, 2, 5, 5) and torch.equal(copies[0], image[0])
    assert _distinct(copies) == views
    if views > 1:
        turned = torch.rot90(image, 2 if views == 2 else 1, dims=(-2, -1))
        assert ({c.numpy().tobytes() for c in square_views(turned, views)}
                == {c.numpy().tobytes() for c in copies})


@pytest.mark.parametrize("task", ["mask", "clearance"])
def test_eight_views_make_a_network_invariant_under_turns_and_mirrors(task: str) -> None:
    """An untrained net is not invariant; its 8-view mean is, to float rounding, and equals
    the mean of the single-view raw outputs of the 8 copies."""
    single, symmetric = _module(task, 1), _module(task, 8)
    x = _images()
    turned, mirrored = torch.rot90(x, 1, dims=(-2, -1)), x.flip(-2)
    with torch.inference_mode():
        assert not torch.allclose(single(turned), single(x), atol=1e-4)
        base = symmetric(x)
        for other in (turned, mirrored):
            torch.testing.assert_close(symmetric(other), base, atol=1e-5, rtol=1e-5)
        copies = [single.raw(c) for c in square_views(x, 8).split(x.shape[0])]
        torch.testing.assert_close(symmetric.evaluation_raw(x), torch.stack(copies).mean(0))
        torch.testing.assert_close(symmetric.predictor()(x), base)
        torch.testing.assert_close(frozen_copy(symmetric, torch.device("cpu"))(x), base)


def test_symmetric_raw_calls_the_network_once_on_all_copies() -> None:
    calls: list[int] = []

    def raw(images: torch.Tensor) -> torch.Tensor:
        calls.append(images.shape[0])
        return images.sum((1, 2, 3))

    x = _images(3)
    out = symmetric_raw(raw, x, 4)
    assert calls == [12]
    torch.testing.assert_close(out, x.sum((1, 2, 3)))  # a sum is invariant: the mean is itself


def test_an_export_with_views_carries_them_and_training_stays_single_view(tmp_path) -> None:
    """``export_weights(..., hyperparameters=)`` sets the views of the loaded model; its
    training loss still sees one view per image."""
    module = _module("mask", 1)
    source = tmp_path / "single.ckpt"
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)},
               source)
    target = export_weights(source, tmp_path / "eight.pt", hyperparameters={"symmetry_views": 8})
    loaded = load_model(target, "mask")
    assert loaded.hparams.symmetry_views == 8
    x = _images()
    targets = {"in_cage": torch.ones(x.shape[0]), "q_cl": torch.zeros(x.shape[0])}
    with torch.inference_mode():
        _, raw = loaded.compute_loss((x, targets))
        torch.testing.assert_close(raw, module.raw(x))
        torch.testing.assert_close(loaded(x), _module("mask", 8)(x))


def test_the_views_can_be_overridden_at_load_time_but_not_for_a_vae(tmp_path) -> None:
    """``load_model`` / ``CagePipeline.from_checkpoints(symmetry_views=1)`` run an 8-copy
    network on one copy (the fast path), and a VAE is refused by name."""
    from cagelearn.pipeline import CagePipeline

    module = _module("mask", 8)
    path = tmp_path / "eight.ckpt"
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)},
               path)
    fast = load_model(path, "mask", symmetry_views=1)
    assert fast.hparams.symmetry_views == 1 and load_model(path, "mask").hparams.symmetry_views == 8
    x = _images()
    with torch.inference_mode():
        torch.testing.assert_close(fast(x), _module("mask", 1)(x))
    clearance = _module("clearance", 8)
    other = tmp_path / "clearance.ckpt"
    torch.save({"state_dict": clearance.state_dict(),
                "hyper_parameters": dict(clearance.hparams)}, other)
    pipe = CagePipeline.from_checkpoints(path, other, symmetry_views=2, calibrated=False)
    assert pipe.mask_model.hparams.symmetry_views == 2
    assert pipe.clearance_model.hparams.symmetry_views == 2
    with pytest.raises(ValueError, match=r"symmetry_views is for CageMaskNN.*holds a VAE"):
        load_model("pretrained", "vae", symmetry_views=1)


def test_a_symmetric_pipeline_gives_the_same_outputs_whatever_its_chunk_size(tmp_path) -> None:
    """The pipeline runs ``chunk_size // views`` configurations per call of an 8-copy network,
    so no call sees more than ``chunk_size`` images; the outputs do not depend on the
    chunking."""
    from cagelearn.pipeline import CagePipeline

    mask, clearance = _module("mask", 8), _module("clearance", 8)
    seen: list[int] = []
    mask.net.register_forward_pre_hook(lambda _, args: seen.append(args[0].shape[0]))
    x = _images(64).numpy()  # chunks above SMALL_BATCH configurations: the eager modules
    large = CagePipeline(mask, clearance, threshold=0.5, chunk_size=512).predict(x)
    assert seen == [512]  # all 64 configurations x 8 copies in one call
    seen.clear()
    small_pipe = CagePipeline(mask, clearance, threshold=0.5, chunk_size=256)
    assert small_pipe.views == 8
    small = small_pipe.predict(x)
    assert seen == [256, 256]  # 32 configurations x 8 copies per call
    for a, b in zip(small, large, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
