"""CagePipeline (mask then clearance, paper Fig. 14) and safe checkpoint loading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

import cagelearn.pipeline as pipeline_module
from cagelearn.checkpoints import load_model, read_checkpoint
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.pipeline import NOT_CAGED, SMALL_BATCH, CagePipeline, PipelineResult
from cagelearn.render import render_scene
from cagelearn.tools import tools_to_disks

PC_BAND = SHIPPED_DATASETS["pc_band"]


@pytest.fixture(scope="module")
def checkpoints(tiny_checkpoints) -> dict[str, Path]:
    return tiny_checkpoints


@pytest.fixture(scope="module")
def scene() -> tuple[np.ndarray, list[np.ndarray]]:
    """One shipped test object and 24 of its tool sets."""
    store = DatasetStore.open(PC_BAND)
    shard = store.load_all()
    obj = next(rec for rec in store.objects if rec.split == "test")
    rows = np.flatnonzero(shard.object_index == obj.index)[:24]
    configs = shard.configs
    tools = [tools_to_disks(store.tool_kinds, configs.kind_ids[r], configs.poses[r]) for r in rows]
    return obj.disks, tools


@pytest.fixture(scope="module")
def pipeline(checkpoints) -> CagePipeline:
    return CagePipeline.from_checkpoints(checkpoints["mask"], checkpoints["clearance"])


def test_loaded_models_match_the_checkpoint(checkpoints, scene):
    content = read_checkpoint(checkpoints["mask"], task="mask")
    model = load_model(checkpoints["mask"], task="mask")
    assert not model.training and content["hyper_parameters"]["width"] == 2
    state = model.state_dict()
    assert state.keys() == content["state_dict"].keys()
    assert all(torch.equal(state[k], v) for k, v in content["state_dict"].items())


def test_render_equals_render_scene(pipeline, scene):
    obj, tools = scene
    images = pipeline.render(obj, tools)
    expected = np.stack([render_scene(obj, t) for t in tools])
    assert images.shape == (len(tools), 2, 64, 64) and images.dtype == np.float32
    np.testing.assert_array_equal(images, expected)


def test_object_channel_is_rendered_once_per_object(pipeline, scene, monkeypatch):
    obj, tools = scene
    calls = []
    original = pipeline_module.render_disks
    monkeypatch.setattr(pipeline_module, "render_disks", lambda d: calls.append(1) or original(d))
    pipeline.object_image(obj + np.array([1.0, 0.0, 0.0]))  # another object: rendered
    for t in tools[:3]:
        pipeline.evaluate(obj, t)  # back to obj: rendered once, then reused
    pipeline.evaluate_batch(obj, tools)
    assert len(calls) == 2


def test_batch_shapes_threshold_and_agreement_with_the_networks(pipeline, scene):
    obj, tools = scene
    images = torch.from_numpy(pipeline.render(obj, tools))
    with torch.inference_mode():
        p_net = pipeline.mask_model(images).double().numpy()
        q_net = pipeline.clearance_model(images).double().numpy()
    threshold = float(np.median(p_net))  # half the configurations on each side
    pipe = CagePipeline(pipeline.mask_model, pipeline.clearance_model, threshold=threshold)
    p_cage, q_cl = pipe.evaluate_batch(obj, tools)
    assert p_cage.shape == q_cl.shape == (len(tools),)
    assert np.all((p_cage >= 0) & (p_cage <= 1))
    np.testing.assert_allclose(p_cage, p_net, rtol=0, atol=1e-6)
    caged = p_cage >= threshold
    assert 0 < caged.sum() < len(tools)
    assert np.all(q_cl[~caged] == NOT_CAGED)
    np.testing.assert_allclose(q_cl[caged], q_net[caged], rtol=0, atol=1e-5)


@pytest.mark.parametrize("chunk_size", [1, 5, 1000])
def test_chunks_give_the_results_of_one_call(pipeline, scene, chunk_size):
    obj, tools = scene
    images = torch.from_numpy(pipeline.render(obj, tools))
    assert images.is_contiguous(memory_format=torch.channels_last)
    p_sorted = np.sort(pipeline.predict(images)[0])
    middle = len(tools) // 2
    threshold = float(p_sorted[middle - 1 : middle + 1].mean())  # caged and uncaged, no ties
    whole = CagePipeline(pipeline.mask_model, pipeline.clearance_model, threshold=threshold,
                         chunk_size=len(tools))
    chunked = CagePipeline(pipeline.mask_model, pipeline.clearance_model, threshold=threshold,
                           chunk_size=chunk_size)
    for expected, got in zip(whole.evaluate_batch(obj, tools), chunked.evaluate_batch(obj, tools),
                             strict=True):
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)  # batch-size kernels


def test_small_chunks_run_frozen_copies_with_the_same_outputs(pipeline, scene):
    obj, tools = scene
    images = torch.from_numpy(pipeline.render(obj, tools[:5]))
    small_mask, small_clearance = pipeline._models_for(5)
    assert isinstance(small_mask, torch.jit.ScriptModule)
    assert pipeline._models_for(5)[0] is small_mask  # traced once
    assert pipeline._models_for(SMALL_BATCH + 1) == (pipeline.mask_model, pipeline.clearance_model)
    with torch.inference_mode():
        for frozen, eager in ((small_mask, pipeline.mask_model),
                              (small_clearance, pipeline.clearance_model)):
            torch.testing.assert_close(frozen(images), eager(images), rtol=1e-5, atol=1e-6)


def test_single_evaluations_equal_the_batch(pipeline, scene):
    obj, tools = scene
    p_cage, q_cl = pipeline.evaluate_batch(obj, tools)
    for b, t in enumerate(tools):
        result = pipeline.evaluate(obj, t)
        assert isinstance(result, PipelineResult)
        assert result.p_cage == pytest.approx(p_cage[b], abs=1e-6)
        assert result.q_cl == pytest.approx(q_cl[b], abs=1e-5)


def test_bad_arguments_are_rejected(pipeline, scene):
    obj, tools = scene
    with pytest.raises(ValueError, match="threshold"):
        CagePipeline(pipeline.mask_model, pipeline.clearance_model, threshold=1.0)
    with pytest.raises(ValueError, match="chunk_size must be a positive int, got 0"):
        CagePipeline(pipeline.mask_model, pipeline.clearance_model, chunk_size=0)
    with pytest.raises(ValueError, match="tool_disks_list is empty"):
        pipeline.evaluate_batch(obj, [])
    with pytest.raises(ValueError, match=r"tool_disks_list\[1\]"):
        pipeline.evaluate_batch(obj, [tools[0], np.zeros((2, 2))])
    with pytest.raises(ValueError, match="images must have shape"):
        pipeline.predict(np.zeros((3, 1, 64, 64), np.float32))


# --- checkpoints ----------------------------------------------------------------------------


def test_truncated_checkpoint_is_a_value_error_naming_the_file(checkpoints, tmp_path):
    bad = tmp_path / "truncated.ckpt"
    data = checkpoints["mask"].read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"truncated.ckpt.*cannot be read"):
        read_checkpoint(bad)


def test_non_checkpoint_files_are_value_errors_naming_the_file(tmp_path):
    text = tmp_path / "notes.ckpt"
    text.write_text("not a checkpoint\n")
    with pytest.raises(ValueError, match=r"notes.ckpt.*cannot be read"):
        read_checkpoint(text)
    tensor = tmp_path / "tensor.pt"
    torch.save(torch.zeros(3), tensor)
    with pytest.raises(ValueError, match=r"tensor.pt.*not a Lightning checkpoint"):
        read_checkpoint(tensor)
    with pytest.raises(FileNotFoundError, match=r"missing.ckpt"):
        read_checkpoint(tmp_path / "missing.ckpt")


def test_arbitrary_pickled_objects_are_refused(tmp_path):
    """weights_only=True: a checkpoint that would run code on unpickling is not loaded."""
    evil = tmp_path / "evil.ckpt"
    torch.save({"state_dict": {}, "hyper_parameters": {"task": "mask", "arch": "multires",
                                                         "x": Path("/")}}, evil)
    with pytest.raises(ValueError, match=r"evil.ckpt.*cannot be read"):
        read_checkpoint(evil)


def test_checkpoints_of_another_kind_are_value_errors_naming_the_file(checkpoints, tmp_path):
    with pytest.raises(ValueError, match=r"mask.ckpt.*holds a 'mask' model, expected 'clearance'"):
        read_checkpoint(checkpoints["mask"], task="clearance")
    with pytest.raises(ValueError, match=r"clearance.ckpt.*expected 'mask'"):
        CagePipeline.from_checkpoints(mask=checkpoints["clearance"], clearance=checkpoints["mask"])
    other = tmp_path / "other_module.ckpt"
    torch.save({"state_dict": {"w": torch.zeros(1)}, "hyper_parameters": {"latent_dim": 8}}, other)
    with pytest.raises(ValueError, match=r"other_module.ckpt.*does not hold a CageLitModule"):
        read_checkpoint(other)
    with pytest.raises(ValueError, match="task"):
        read_checkpoint(other, task="vae")
