"""Networks, blocks and the LightningModule of CageMaskNN / CageClearanceNN."""

import lightning as L
import pytest
import torch
from lightning.pytorch.loggers import TensorBoardLogger
from torch.utils.data import DataLoader, Dataset

from cagelearn.models import (
    CageLitModule,
    MultiResCageNet,
    SingleResCageNet,
    build_net,
    count_parameters,
)
from cagelearn.models.blocks import (
    FEATURE_SIZE,
    ConvStem,
    InceptionBlock,
    MLPHead,
    ResolutionBranch,
    channels_at,
)
from cagelearn.models.nets import HIDDEN_PER_WIDTH

torch.set_num_threads(1)  # tiny nets: threads only add overhead


def images(n: int, seed: int = 0) -> torch.Tensor:
    return torch.rand(n, 2, 64, 64, generator=torch.Generator().manual_seed(seed))


class TinyCageData(Dataset):
    """``n`` random images with both classes and clearance labels, as CageDataset items."""

    def __init__(self, n: int = 8, seed: int = 0):
        self.images = images(n, seed)
        self.in_cage = (torch.arange(n) % 2).float()
        self.q_cl = torch.linspace(0.0, 7.0, n)

    def __len__(self) -> int:
        return self.images.shape[0]

    def __getitem__(self, i: int):
        return self.images[i], {
            "in_cage": self.in_cage[i],
            "q_cl": self.q_cl[i],
            "eps_col": self.q_cl[i] + 1,
            "object_index": torch.tensor(i),
        }


def tiny_loader(n: int = 8) -> DataLoader:
    return DataLoader(TinyCageData(n), batch_size=4)


def tiny_trainer(tmp_path, **kwargs) -> L.Trainer:
    options = dict(max_epochs=1, limit_train_batches=2, limit_val_batches=1, accelerator="cpu",
                   enable_progress_bar=False, enable_model_summary=False, logger=False,
                   enable_checkpointing=False, default_root_dir=tmp_path, log_every_n_steps=1)
    return L.Trainer(**{**options, **kwargs})


# ---- blocks --------------------------------------------------------------------------------


def test_block_shapes():
    x = torch.rand(3, 5, 32, 32)
    assert ConvStem(5, 7, stride=2)(x).shape == (3, 7, 16, 16)
    assert ConvStem(5, 7)(x).shape == (3, 7, 32, 32)
    block = InceptionBlock(5, 9)
    assert block(x).shape == (3, 9, 16, 16)
    assert (block.conv.out_channels, block.pool[1].out_channels) == (5, 4)
    assert MLPHead(11, 6)(torch.rand(3, 11)).shape == (3,)
    assert [channels_at(s, 8) for s in (64, 32, 16, 8, 4)] == [8, 8, 16, 32, 32]


def _support(branch, x: torch.Tensor) -> tuple[int, int, int, int]:
    """Rows and columns (min, max) of the input pixels that output pixel (4, 4) depends on."""
    (grad,) = torch.autograd.grad(branch(x)[0, 0, 4, 4], x)
    rows, cols = torch.nonzero(grad[0, 0], as_tuple=True)
    return rows.min().item(), rows.max().item(), cols.min().item(), cols.max().item()


def test_inception_branches_see_3x3_and_6x6_neighbourhoods():
    block = InceptionBlock(1, 2, norm=False)
    x = torch.zeros(1, 1, 16, 16, requires_grad=True)
    assert _support(block.conv, x) == (7, 9, 7, 9)
    assert _support(block.pool, x) == (6, 11, 6, 11)


def test_branches_end_at_the_same_feature_size():
    for r in (64, 32, 16):
        branch = ResolutionBranch(r, width=3)
        out = branch(torch.rand(2, 2, r, r))
        assert out.shape == (2, channels_at(FEATURE_SIZE, 3) * FEATURE_SIZE**2)
        assert branch.out_features == out.shape[1]


def test_block_arguments_are_checked():
    with pytest.raises(ValueError, match="out_channels"):
        InceptionBlock(4, 1)
    with pytest.raises(ValueError, match="resolution"):
        ResolutionBranch(48, 4)
    with pytest.raises(ValueError, match="dropout"):
        MLPHead(4, 4, dropout=1.0)


# ---- nets ----------------------------------------------------------------------------------


@pytest.mark.parametrize("arch", ["multires", "singleres"])
def test_net_output_shape(arch):
    net = build_net(arch, width=4)
    assert net(images(3)).shape == (3,)
    net.eval()
    assert net(images(1)).shape == (1,)


def test_build_net_and_input_errors():
    with pytest.raises(ValueError, match="unknown arch 'resnet'"):
        build_net("resnet")
    with pytest.raises(ValueError, match="width"):
        build_net("multires", width=0)
    with pytest.raises(ValueError, match="width"):
        build_net("singleres", width=2.5)
    with pytest.raises(ValueError, match="dropout"):
        build_net("multires", dropout=-0.1)
    with pytest.raises(TypeError):
        build_net("multires", depth=3)
    with pytest.raises(ValueError, match=r"shape \(B, 2, 64, 64\)"):
        MultiResCageNet(width=2)(torch.rand(2, 2, 32, 32))


def test_singleres_is_multires_without_the_32_and_16_branches():
    width = 4
    multi, single = MultiResCageNet(width), SingleResCageNet(width)
    assert multi.resolutions == (64, 32, 16) and single.resolutions == (64,)
    assert len(single.branches) == 1
    branch_64 = count_parameters(single.branches[0])
    assert count_parameters(multi.branches[0]) == branch_64
    low_res = sum(count_parameters(b) for b in multi.branches[1:])
    extra_features = 2 * multi.branches[0].out_features
    head_delta = extra_features * (HIDDEN_PER_WIDTH * width + 2)  # Linear weights, LayerNorm
    assert count_parameters(multi) == count_parameters(single) + low_res + head_delta
    assert count_parameters(multi) > count_parameters(single)


def test_low_resolution_branches_see_the_average_pooled_image():
    """Shuffling pixels inside each 4x4 cell changes only what the 64 and 32 branches see."""
    net = MultiResCageNet(width=2).eval()
    x = images(2)
    cells = x.reshape(2, 2, 16, 4, 16, 4)
    shuffled = cells.flip(3).flip(5).reshape(2, 2, 64, 64)
    feature = net.branches[2]
    pooled = torch.nn.functional.avg_pool2d
    torch.testing.assert_close(feature(pooled(x, 4)), feature(pooled(shuffled, 4)))
    assert not torch.allclose(net(x), net(shuffled))


def test_count_parameters_ignores_frozen():
    net = SingleResCageNet(width=2)
    n = count_parameters(net)
    assert n == sum(p.numel() for p in net.parameters())
    net.head.requires_grad_(False)
    assert count_parameters(net) == n - sum(p.numel() for p in net.head.parameters())


# ---- LightningModule -----------------------------------------------------------------------


def test_lit_module_arguments_are_checked():
    with pytest.raises(ValueError, match="task"):
        CageLitModule(task="grasp")
    with pytest.raises(ValueError, match="arch"):
        CageLitModule(arch="unet")
    with pytest.raises(ValueError, match="loss 'bce'"):
        CageLitModule(task="clearance", loss="bce")
    with pytest.raises(ValueError, match="lr"):
        CageLitModule(lr=0.0)
    with pytest.raises(ValueError, match="q_scale"):
        CageLitModule(q_scale=-1.0)
    with pytest.raises(ValueError, match="weight_decay"):
        CageLitModule(weight_decay=-1e-3)
    with pytest.raises(ValueError, match="unknown lr_schedule 'linear'"):
        CageLitModule(lr_schedule="linear")
    with pytest.raises(ValueError, match=r"symmetry_views must be one of \(1, 2, 4, 8\), got 3"):
        CageLitModule(symmetry_views=3)


def test_hyperparameters_are_plain_types():
    module = CageLitModule(task="clearance", arch="singleres", width=4)
    assert set(module.hparams) == {"task", "arch", "width", "dropout", "loss", "lr",
                                   "weight_decay", "lr_schedule", "q_scale", "channels_last",
                                   "compile", "symmetry_views"}
    assert all(type(v) in (str, int, float, bool) for v in module.hparams.values())


@pytest.mark.parametrize(("task", "loss"), [("mask", "mse"), ("mask", "bce"), ("clearance", "mse")])
def test_loss_decreases_when_overfitting_a_tiny_batch(task, loss):
    torch.manual_seed(0)
    module = CageLitModule(task=task, loss=loss, width=4, lr=3e-3)
    data = TinyCageData(8)
    batch = (data.images, {"in_cage": data.in_cage, "q_cl": data.q_cl})
    optimizer = module.configure_optimizers()
    losses = []
    for _ in range(40):
        loss_value, _ = module.compute_loss(batch)
        optimizer.zero_grad()
        loss_value.backward()
        optimizer.step()
        losses.append(loss_value.item())
    assert losses[-1] < 0.3 * losses[0]


def test_mask_output_is_a_probability():
    module = CageLitModule(task="mask", width=4).eval()
    with torch.no_grad():
        p = module(100 * images(4) - 50)
    assert p.shape == (4,)
    assert bool(((p >= 0) & (p <= 1)).all())


def test_clearance_forward_undoes_the_label_scale():
    a = CageLitModule(task="clearance", width=4, q_scale=0.1).eval()
    b = CageLitModule(task="clearance", width=4, q_scale=0.5).eval()
    b.load_state_dict(a.state_dict())
    x = images(3)
    with torch.no_grad():
        torch.testing.assert_close(a(x), a.raw(x) / 0.1)
        torch.testing.assert_close(a(x), 5 * b(x))
    targets = {"q_cl": torch.full((3,), 10.0)}
    with torch.no_grad():
        expected = torch.mean((a.raw(x) - 1.0) ** 2)  # 10 workspace units * 0.1
        torch.testing.assert_close(a.loss_from_raw(a.raw(x), targets), expected)


@pytest.mark.parametrize("channels_last", [False, True])
def test_checkpoint_from_trainer_reloads_with_weights_only(tmp_path, channels_last):
    module = CageLitModule(task="mask", width=4, channels_last=channels_last)
    trainer = tiny_trainer(tmp_path)
    trainer.fit(module, train_dataloaders=tiny_loader(), val_dataloaders=tiny_loader())
    path = tmp_path / "last.ckpt"
    trainer.save_checkpoint(path)
    loaded = CageLitModule.load_from_checkpoint(path, weights_only=True)
    assert dict(loaded.hparams) == dict(module.hparams)
    module.eval()
    loaded.eval()
    x = images(5, seed=1)
    with torch.no_grad():
        torch.testing.assert_close(loaded(x), module(x), rtol=0, atol=0)


@pytest.mark.parametrize("task", ["mask", "clearance"])
def test_trainer_logs_metrics_and_tensorboard_figures(tmp_path, task):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logger = TensorBoardLogger(tmp_path, name="tb", version=0)
    module = CageLitModule(task=task, width=4)
    trainer = tiny_trainer(tmp_path, logger=logger, num_sanity_val_steps=0)
    trainer.fit(module, train_dataloaders=tiny_loader(), val_dataloaders=tiny_loader())
    expected = {"mask": ("auroc", "ap", "f1", "acc", "mse"), "clearance": ("mse", "mae")}[task]
    for name in ("loss", *expected):
        assert f"val/{name}" in trainer.callback_metrics
    assert trainer.callback_metrics["model/params"] == count_parameters(module.net)
    results = trainer.test(module, dataloaders=tiny_loader(), verbose=False)[0]
    for name in ("loss", *expected):
        assert f"test/{name}" in results
    if task == "clearance":
        assert any(k.startswith("test/mse_q") for k in results)
    events = EventAccumulator(str(tmp_path / "tb" / "version_0")).Reload()
    tags = set(events.Tags()["images"])
    figures = {"mask": ["threshold_curves"], "clearance": ["scatter", "interval_mse"]}[task]
    for stage in ("val", "test"):
        for name in [*figures, "samples"]:
            assert f"{stage}/{name}" in tags


def test_predict_step_returns_outputs():
    module = CageLitModule(task="clearance", width=4).eval()
    x = images(2)
    batch = (x, {"q_cl": torch.zeros(2)})
    with torch.no_grad():
        torch.testing.assert_close(module.predict_step(batch, 0), module(x))
        torch.testing.assert_close(module.predict_step(x, 0), module(x))
