"""``python -m sweeps.pretrained --task mask|clearance|vae``: (re)train a shipped network and
rewrite its weights, model card and manifest entry in ``src/cagelearn/pretrained/``.

Trains with ``train.py`` into ``outputs/pretrained/<task>``: the mask and clearance networks on
the paper-size PC-band dataset (``python -m data_gen dataset=pc_band preset=paper``: 772
objects, half of them mesh silhouettes), the VAE on the cpu preset's 300 (``preset=cpu``;
:data:`DATASETS`); the mask network then anneals in ``outputs/pretrained/mask_anneal``
(:data:`ANNEAL`). A rerun of a finished run skips training; an unfinished one resumes from its
``last.ckpt``. Then
it scores the best checkpoint on the unseen test objects per shape source, exports it
weights-only (float16 when that changes no reported metric by more than 1e-4) and writes the
card (``<task>.md``) and the manifest entry (sha256, size, metrics, and the check the test
suite repeats on the shipped data).

``--dataset`` trains on another dataset, and ``--out`` writes the
weights, card and manifest entry into another folder, so a candidate can be compared with the
shipped network (``python -m sweeps.compare_pretrained``) before it replaces it.
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm import tqdm

from cagelearn.checkpoints import (
    PRETRAINED_DIR,
    export_weights,
    load_model,
    resolve_checkpoint,
    sha256_of,
    store_calibration,
)
from cagelearn.data.datamodule import CageDataModule
from cagelearn.data.store import DatasetStore
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import Disks
from cagelearn.models.calibrate import calibrate_mask
from cagelearn.models.scores import scores_of, split_scores
from cagelearn.models.symmetry import SYMMETRY_VIEWS

CPU_BAND = "outputs/datasets/pc_band-cpu"
PAPER_BAND = "outputs/datasets/pc_band-paper"
DATASETS = {"mask": PAPER_BAND, "clearance": PAPER_BAND, "vae": CPU_BAND}
"""The dataset each shipped network trains on (``--dataset`` overrides it): the paper-size
PC-band for both networks (the mask network since 2026-12-24, when it scored better on every
held-out table and, with the fitted placement rule, as well on placement; docs/pretrained.md),
the cpu preset for the VAE."""
SHIPPED = "data/pc_band"
"""The fixed subset the test suite re-scores: the shipped data's test split (its objects are
test objects of the cpu and paper presets too: the split is prefix-stable)."""

STEPS = {"mask": 48_000, "clearance": 24_000}
"""Training steps of the mask and clearance networks (early stopping may end them sooner):
both still gained more than their val noise from 6,000 to 12,000 steps, and the mask network
on the paper-size PC-band from 24,000 to its early stop at 44,500 (val AUROC 0.9903 -> 0.9918)."""


class Anneal(NamedTuple):
    """A second training stage: warm-started (``init_from``) from the first stage's best
    checkpoint, Adam from ``lr`` decaying per step along a half cosine to 0 over ``steps``,
    on the training ``loss`` (``model.loss``)."""

    steps: int
    lr: float
    loss: str


ANNEAL = {"mask": Anneal(16_000, 5e-4, "bce")}
"""The tasks whose shipped network is annealed after its constant-lr stage plateaus (the mask
network's val AUROC gained < 0.002 over its last 20,000 constant-lr steps). The mask anneal
trains on BCE: chosen over the MSE of stage 1 by the natural val AP (0.6254 against 0.6203;
the stage 1 network 0.5475; docs/pretrained.md)."""

SHIPPED_VIEWS = {"mask": 8, "clearance": 8}
"""The symmetric copies each shipped network averages its raw output over when it evaluates
(``symmetry_views``, :mod:`cagelearn.models.symmetry`; set on the trained weights, the mask
network then recalibrated). 8 (all turns and mirrors) was chosen over 1 / 2 / 4 on the paper
PC-band's val split: natural AP 0.625 / 0.655 / 0.665 / 0.682 (mask), MSE 0.00191 / 0.00190 /
0.00173 / 0.00149 (clearance; docs/pretrained.md)."""

VAE_EPOCHS = 40
HALF_TOLERANCE = 1e-4

TITLES = {"mask": "CageMaskNN (multires)", "clearance": "CageClearanceNN (multires)",
          "vae": "shape VAE"}
KEY_METRIC = {"mask": "auroc", "clearance": "mse", "vae": "recon"}


def train_overrides(task: str, dataset: str, run_dir: Path, steps: int) -> list[str]:
    """The ``train.py`` overrides of the shipped network of ``task``."""
    common = [f"data.root={dataset}", "seed=0", "num_threads=2",
              "callbacks.rich_progress_bar=null", f"hydra.run.dir={run_dir}"]
    if task == "vae":
        return ["model=vae", f"trainer.max_epochs={VAE_EPOCHS}",
                "callbacks.early_stopping.patience=8", *common]
    return [f"task={task}", "model=multires", "trainer.max_epochs=-1",
            f"++trainer.max_steps={steps}", "++trainer.val_check_interval=500",
            "trainer.check_val_every_n_epoch=null", "trainer.limit_train_batches=null",
            "callbacks.early_stopping.patience=10", *common]


def anneal_overrides(task: str, dataset: str, run_dir: Path, start: Path,
                     anneal: Anneal) -> list[str]:
    """The ``train.py`` overrides of the anneal stage (:class:`Anneal`) of ``task``, starting
    from the network of the run directory ``start``; it runs all its steps (no early stopping:
    the best val checkpoint is kept)."""
    first = train_overrides(task, dataset, run_dir, anneal.steps)
    return [*[o for o in first if not o.startswith("callbacks.early_stopping")],
            "callbacks.early_stopping=null", f"init_from={start}", "model.lr_schedule=cosine",
            f"model.lr={anneal.lr}", f"model.loss={anneal.loss}"]


def run_training(overrides: list[str], run_dir: Path, steps: int | None) -> float:
    """Run ``train.py`` unless ``run_dir`` holds a run finished at ``steps`` or more (None: any
    finished run); resume an unfinished or shorter one from its ``last.ckpt``. Returns the wall
    time in seconds of all attempts (stored in ``run_dir/wall_time.json``)."""
    timing = run_dir / "wall_time.json"
    spent = json.loads(timing.read_text())["seconds"] if timing.is_file() else 0.0
    metrics = run_dir / "metrics.json"
    if metrics.is_file():
        done = json.loads(metrics.read_text())
        if steps is None or done["global_step"] >= steps or done.get("early_stopped"):
            return spent
    last = run_dir / "checkpoints" / "last.ckpt"
    resume = [f"ckpt_path={last}"] if last.is_file() else []
    start = time.perf_counter()
    try:
        subprocess.run([sys.executable, "train.py", *overrides, *resume], check=True)
    finally:
        run_dir.mkdir(parents=True, exist_ok=True)
        spent += time.perf_counter() - start
        timing.write_text(json.dumps({"seconds": spent}) + "\n")
    return spent


HELD_OUT_CONFIGS = 2000
"""PC-band configurations labelled per held-out real mesh for the cards."""


def held_out_scores(task: str, model: Any, dataset: str) -> dict[str, dict[str, float]]:
    """Scores of a mask / clearance network on the held-out real meshes (duck, teddy, bunny,
    mug, lego, torus; no training mix draws them): ``HELD_OUT_CONFIGS`` seeded PC-band
    configurations each, labelled by the grid labeller at ``dataset``'s resolution; mask: at the
    natural prevalence and on a balanced subset; clearance: on the C_cage ones."""
    from cagelearn.caging import label_batch
    from cagelearn.evaluation.acquisition import labeller_options
    from cagelearn.sampling import sample_configurations
    from cagelearn.shapes.meshes import HELD_OUT_MESHES, held_out_mesh_shape
    from cagelearn.tools import default_tool_kinds

    kinds = default_tool_kinds()
    options = labeller_options(DatasetStore.open(dataset))
    outputs, cage, q_cl = [], [], []
    for k, name in enumerate(sorted(HELD_OUT_MESHES)):
        approx = approximate_by_disks(held_out_mesh_shape(name).polygon)
        configs = sample_configurations(approx.disks, HELD_OUT_CONFIGS, mode="band",
                                        kinds=kinds, rng=np.random.default_rng([7, k]),
                                        a_e=approx.a_e)
        tools = [configs.tool_disks(i, kinds) for i in range(len(configs.kind_ids))]
        labels = label_batch(approx.disks, tools, **options)
        outputs.append(raw_outputs(model, approx.disks, tools))
        cage += [lab.in_cage for lab in labels]
        q_cl += [lab.q_cl for lab in labels]
    out, y = np.concatenate(outputs), np.array(cage)
    targets = {"in_cage": y.astype(np.float64), "q_cl": np.array(q_cl)}
    if task == "clearance":
        return {"cage": scores_of(model, out[y], {k: v[y] for k, v in targets.items()})}
    rng = np.random.default_rng(0)
    balanced = np.concatenate([np.flatnonzero(y), rng.choice(np.flatnonzero(~y), int(y.sum()),
                                                             replace=False)])
    return {"natural": scores_of(model, out, targets),
            "balanced": scores_of(model, out[balanced],
                                  {k: v[balanced] for k, v in targets.items()})}


def raw_outputs(model: Any, object_disks: Disks, tools: list[Disks]) -> NDArray[np.float64]:
    """A mask / clearance network's raw outputs ``(B,)`` on one object among ``B`` tool sets."""
    from cagelearn.pipeline import CagePipeline

    with torch.inference_mode():
        images = torch.from_numpy(CagePipeline(model, model).render(object_disks, tools))
        return model.predictor()(images).double().numpy()


NEAR_BOUNDARY_CHILDREN = 2
"""Near-boundary configurations made per C_cage test configuration for the cards."""
NEAR_BOUNDARY_SEED = 11
"""First seed word of each test object's near-boundary moves (``[11, object index]``)."""


class NearBoundaryObject(NamedTuple):
    """One test object's near-boundary configurations (:func:`near_boundary_set`), ``(B,)``
    arrays over its ``B`` moves."""

    disks: Disks
    tools: list[Disks]
    in_cage: NDArray[np.bool_]
    q_cl: NDArray[np.float64]
    depth: NDArray[np.float64]
    """``(eps_col - q_cl) / tolerance``: how far the clearance must shrink before the object
    gets out, in the labeller's error bounds; in C_cage iff > 1."""


@functools.cache
def near_boundary_set(dataset: str) -> list[NearBoundaryObject]:
    """Per test object of ``dataset`` with a C_cage configuration: ``NEAR_BOUNDARY_CHILDREN``
    near-boundary moves of each of its C_cage configurations
    (:func:`cagelearn.moves.near_boundary`: one tool moved about a tool radius) and their grid
    labels at the dataset's resolution. Made once per process: both networks of a comparison
    are scored on the same set."""
    from cagelearn.caging import label_batch
    from cagelearn.evaluation.acquisition import labeller_options
    from cagelearn.moves import near_boundary

    store = DatasetStore.open(dataset)
    shard = store.load_all()
    options = labeller_options(store)
    out = []
    for record in tqdm([r for r in store.objects if r.split == "test"],
                       desc="labelling the near-boundary test set", unit="object"):
        rows = np.flatnonzero((shard.object_index == record.index) & shard.labels.in_cage)
        if rows.size == 0:
            continue
        children = near_boundary(record.disks, shard.configs.subset(rows), store.tool_kinds,
                                 NEAR_BOUNDARY_CHILDREN,
                                 np.random.default_rng([NEAR_BOUNDARY_SEED, record.index]))
        tools = children.all_tool_disks(store.tool_kinds)
        labels = label_batch(record.disks, tools, **options)
        out.append(NearBoundaryObject(
            record.disks, tools, np.array([lab.in_cage for lab in labels]),
            np.array([lab.q_cl for lab in labels]),
            np.array([(lab.eps_col - lab.q_cl) / lab.tolerance for lab in labels])))
    return out


def near_boundary_outputs(model: Any, dataset: str) -> tuple[NDArray[np.float64],
                                                             dict[str, NDArray[np.float64]]]:
    """A network's raw outputs ``(N,)`` on :func:`near_boundary_set` and the targets
    (``in_cage``, ``q_cl``, ``depth``; ``(N,)`` each)."""
    items = near_boundary_set(dataset)
    out = np.concatenate([raw_outputs(model, item.disks, item.tools) for item in items])
    targets = {"in_cage": np.concatenate([item.in_cage for item in items]).astype(np.float64),
               "q_cl": np.concatenate([item.q_cl for item in items]),
               "depth": np.concatenate([item.depth for item in items])}
    return out, targets


def near_boundary_scores(task: str, model: Any, dataset: str) -> dict[str, dict[str, float]]:
    """Scores of a mask / clearance network on :func:`near_boundary_set` (mask: AUROC / AP at
    the set's own C_cage fraction; clearance: on its C_cage configurations): where a tool's
    small move decides C_cage, as at the edge of a placement region."""
    out, targets = near_boundary_outputs(model, dataset)
    if task == "clearance":
        y = targets["in_cage"] > 0.5
        return {"cage": scores_of(model, out[y], {k: v[y] for k, v in targets.items()})}
    return {"all": scores_of(model, out, targets)}


def val_curve(run_dir: Path, monitor: str) -> list[tuple[int, float]]:
    """``(step, value)`` of the monitored val metric from the run's TensorBoard events."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    if monitor not in events.Tags()["scalars"]:
        return []
    return [(int(e.step), float(e.value)) for e in events.Scalars(monitor)]


def at_doublings(curve: list[tuple[int, float]], better: str) -> list[tuple[int, float]]:
    """Best value so far at each doubling of the step count (from the first val step)."""
    if not curve:
        return []
    pick = max if better == "max" else min
    out, step = [], curve[0][0]
    last = curve[-1][0]
    while True:
        seen = [v for s, v in curve if s <= step]
        out.append((step, pick(seen)))
        if step >= last:
            return out
        step = min(2 * step, last)


def symmetrise(task: str, best: Path, views: int, dataset: str, out_dir: Path) -> Path:
    """``out_dir/<task>.ckpt``: the weights of checkpoint ``best`` evaluating over ``views``
    symmetric copies, and for the mask task ``out_dir/metrics.json`` and ``calibration.json``
    of its calibration, refit on ``dataset``'s natural val split and stored in the file
    (:func:`cagelearn.models.calibrate.calibrate_mask`). A finished folder is reused."""
    target = out_dir / f"{task}.ckpt"
    done = out_dir / "metrics.json"
    if (target.is_file() and done.is_file()
            and json.loads(done.read_text()).get("source") == str(best)):
        return target
    export_weights(best, target, hyperparameters={"symmetry_views": views})
    metrics: dict[str, Any] = {"source": str(best), "symmetry_views": views}
    if task == "mask":
        outcome = calibrate_mask(load_model(target, task),
                                 CageDataModule(root=dataset, task=task, seed=0))
        store_calibration(target, outcome.calibration)
        (out_dir / "calibration.json").write_text(json.dumps(
            outcome.calibration.to_dict(), indent=2, sort_keys=True) + "\n")
        metrics.update(outcome.metrics)
    done.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    return target


def export(task: str, best: Path, shipped_scores: dict[str, float], out_dir: Path
           ) -> tuple[Path, str, dict[str, float]]:
    """Write ``out_dir/<task>.pt`` (float16 if it changes the shipped-subset scores by <= 1e-4);
    return its path, dtype and the shipped-subset scores of the written file."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{task}.pt"
    export_weights(best, target, half=True)
    half_scores = split_scores(task, load_model(target, task), SHIPPED)["all"]
    key = KEY_METRIC[task]
    if abs(half_scores[key] - shipped_scores[key]) <= HALF_TOLERANCE * max(1.0, abs(
            shipped_scores[key])):
        return target, "float16", half_scores
    export_weights(best, target, half=False)
    return target, "float32", shipped_scores


def write_card(task: str, entry: dict[str, Any], out_dir: Path) -> Path:
    """Write the model card ``out_dir/<task>.md`` of a manifest entry."""
    lines = [f"# Pretrained {TITLES[task]}: `{task}`", "",
             f"Weights `{entry['file']}` ({entry['bytes'] / 1e6:.2f} MB, {entry['dtype']}), "
             f"sha256 `{entry['sha256']}`.", "",
             "## Data", "",
             f"`{entry['dataset']['root']}`: {entry['dataset']['description']}.", "",
             "## Training", "",
             f"- command: `{entry['command']}`"]
    stages = entry.get("stages") or [entry]
    for number, stage in enumerate(stages, 1):
        name = (("constant lr" if number == 1 else "cosine anneal from the stage before's "
                 "best checkpoint") + ": " if len(stages) > 1 else "")
        lines += [f"- {f'stage {number}, ' if len(stages) > 1 else ''}{name}equivalent to "
                  f"`python train.py {' '.join(stage['overrides'])}`",
                  f"  - steps: {stage['global_step']}"
                  + (" (early stopping: no val gain in its patience)"
                     if stage.get("early_stopped") else "")
                  + f"; best {stage['monitor']} {stage['best_value']:.4f} (checkpoint "
                  f"`{Path(stage['best_checkpoint']).name}`)"]
    lines += [f"- wall time: {entry['wall_time_s'] / 60:.1f} min on {entry['machine']}"]
    if entry.get("symmetry_views", 1) > 1:
        lines.append(f"- evaluation: the mean raw output over {entry['symmetry_views']} "
                     "symmetric copies of each image (`symmetry_views`: the square's quarter "
                     "turns" + (" and mirrors" if entry["symmetry_views"] == 8 else "")
                     + "; `cagelearn.models.symmetry`), set on the trained weights"
                     + (" and calibrated after" if task == "mask" else ""))
    lines.append("")
    if entry["val_at_doublings"]:
        lines += ["Best val value at each doubling of the steps"
                  + (" of stage 1" if len(stages) > 1 else "")
                  + " (training stops being worth it when a doubling gains less than the "
                  "noise):", "",
                  "| step | " + entry["monitor"] + " |", "|---|---|"]
        lines += [f"| {s} | {v:.4f} |" for s, v in entry["val_at_doublings"]]
        lines.append("")
    lines += ["## Test metrics on unseen objects", "",
              "The dataset's test split (objects never trained or validated on)"
              + (", balanced set (50 % C_cage)" if task == "mask" else "") + ":", ""]
    lines += _table(entry["test"], "objects")
    if entry.get("held_out_meshes"):
        lines += ["", f"Held-out real meshes (duck, teddy, bunny, mug, lego, torus: no training "
                  f"mix draws them), {HELD_OUT_CONFIGS} labelled PC-band configurations each:",
                  "", *_table(entry["held_out_meshes"], "configurations")]
    if entry.get("near_boundary"):
        lines += ["", f"Near the boundary of C_cage: {NEAR_BOUNDARY_CHILDREN} copies of each "
                  "C_cage test configuration with one tool moved about a tool radius "
                  "(`cagelearn.moves.near_boundary`), the collision-free ones, labelled:", "",
                  *_table(entry["near_boundary"], "configurations")]
    if entry.get("calibration"):
        cal = entry["calibration"]
        nat = entry["natural"]
        lines += ["", "## Calibration (natural prevalence)", "",
                  f"Platt scaling fitted on the val split at its natural C_cage rate: "
                  f"`p_cal = sigmoid({cal['scale']:.4f} * logit(p) {cal['bias']:+.4f})`, "
                  f"prevalence {cal['prevalence']:.4f}, threshold {cal['threshold']:.4f} "
                  "(best IoU of the predicted and true C_cage sets on val).", "",
                  "| test split | ECE | Brier |", "|---|---|---|"]
        for name, ece, brier in (
            ("natural, raw", "test/natural_ece_raw", "test/natural_brier_raw"),
            ("natural, prior-corrected", "test/natural_ece_prior", "test/natural_brier_prior"),
            ("natural, calibrated", "test/natural_ece_calibrated",
             "test/natural_brier_calibrated"),
            ("balanced, raw", "test/balanced_ece_raw", "test/balanced_brier_raw"),
            ("balanced, calibrated + prior shift to 50 %", "test/balanced_ece_shifted",
             "test/balanced_brier_shifted"),
        ):
            lines.append(f"| {name} | {nat[ece]:.4f} | {nat[brier]:.4f} |")
        lines += ["", f"Natural prevalence {nat['test/natural_prevalence']:.4f}: AP "
                  f"{nat['test/natural_ap']:.4f}, AUROC {nat['test/natural_auroc']:.4f}."]
    check = entry["check"]
    lines += ["", "## Reproduction check", "",
              f"On `{check['root']}` (test split), {check['metric']} = {check['value']:.6f}; "
              "`tests/test_pretrained.py` recomputes it from the shipped weights.", ""]
    path = out_dir / f"{task}.md"
    path.write_text("\n".join(lines))
    return path


def _table(rows: dict[str, dict[str, Any]], first: str) -> list[str]:
    """Markdown lines of ``{row name: {metric: value}}``, ``n`` last."""
    keys = [k for k in next(iter(rows.values())) if k != "n"] + ["n"]
    lines = [f"| {first} | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    lines += [f"| {name} | " + " | ".join(_fmt(values.get(k)) for k in keys) + " |"
              for name, values in rows.items()]
    return lines


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4f}"
    return str(value)


def describe(root: str) -> str:
    """One line on the dataset at ``root``: objects, mesh share, split, configurations."""
    store = DatasetStore.open(root)
    params = store.manifest.params
    counts = {s: sum(r.split == s for r in store.objects) for s in ("train", "val", "test")}
    meshes = sum(r.family == "mesh" for r in store.objects)
    return (f"{params['n_objects']} objects ({meshes} mesh silhouettes, "
            f"mesh_fraction {params.get('mesh_fraction', 0)}; train/val/test "
            f"{counts['train']}/{counts['val']}/{counts['test']}) x "
            f"{params['configs_per_object']} PC-band configurations, seed {params['seed']}"
            + (f", plus {params['boundary_children']} near-boundary moves of each C_cage "
               f"configuration of the training objects ({len(store):,} configurations in all)"
               if params.get("boundary_children") else "")
            + f", objects sha256 {store.manifest.objects_sha256[:12]}")


def stage_record(overrides: list[str], run_dir: Path, wall: float) -> dict[str, Any]:
    """A finished training stage for the manifest: its overrides (less the run directory),
    steps, early stop, best checkpoint and value, and wall time in seconds."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    monitor = metrics["monitor"]
    return {"overrides": [o for o in overrides if not o.startswith("hydra.run.dir")],
            "global_step": metrics["global_step"],
            "early_stopped": bool(metrics.get("early_stopped")),
            "best_checkpoint": Path(metrics["best_model_path"]).name,
            "monitor": monitor, "best_value": metrics[f"best/{monitor}"], "wall_time_s": wall}


def build(task: str, dataset: str, steps: int | None, runs: Path,
          out_dir: Path = PRETRAINED_DIR, anneal_steps: int | None = None,
          views: int | None = None) -> dict[str, Any]:
    """Train (or reuse) in ``runs/<task>`` (and, for a task of :data:`ANNEAL`, anneal in
    ``runs/<task>_anneal``), set the evaluation views (:func:`symmetrise`, into
    ``runs/<task>_views<views>``), score, export and document the network of ``task`` in
    ``out_dir`` (default: the shipped weights' folder). ``anneal_steps``: the anneal stage's
    steps (None: :data:`ANNEAL`'s; 0: no anneal stage); ``views``: None:
    :data:`SHIPPED_VIEWS`' (1 for the VAE), 1: the trained weights as they are."""
    run_dir = runs / task
    steps = None if task == "vae" else steps or STEPS[task]
    overrides = train_overrides(task, dataset, run_dir, steps or 0)
    wall = run_training(overrides, run_dir, steps)
    stages = [stage_record(overrides, run_dir, wall)]
    anneal = ANNEAL.get(task) if anneal_steps is None else (
        ANNEAL[task]._replace(steps=anneal_steps) if anneal_steps else None)
    if anneal is not None:
        start, run_dir = run_dir, runs / f"{task}_anneal"
        overrides = anneal_overrides(task, dataset, run_dir, start, anneal)
        stages.append(stage_record(overrides, run_dir,
                                   run_training(overrides, run_dir, anneal.steps)))
        wall += stages[-1]["wall_time_s"]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    best = resolve_checkpoint(run_dir)
    views = SHIPPED_VIEWS.get(task, 1) if views is None else views
    calibration_dir = run_dir
    if views > 1:
        calibration_dir = runs / f"{task}_views{views}"
        best = symmetrise(task, best, views, dataset, calibration_dir)
    model = load_model(best, task)
    shipped = split_scores(task, model, SHIPPED)["all"]
    target, dtype, exported = export(task, best, shipped, out_dir)
    monitor = metrics["monitor"]
    better = "min" if task != "mask" else "max"
    entry: dict[str, Any] = {
        "task": task,
        "file": target.name,
        "sha256": sha256_of(target),
        "bytes": target.stat().st_size,
        "dtype": dtype,
        "card": f"{task}.md",
        "command": f"python -m sweeps.pretrained --task {task}"
                   + (f" --dataset {dataset}" if dataset != DATASETS[task] else "")
                   + (f" --steps {steps}" if task != "vae" and steps != STEPS[task] else "")
                   + (f" --anneal-steps {anneal_steps}" if anneal_steps is not None
                      and anneal_steps != (ANNEAL[task].steps if task in ANNEAL else 0)
                      else "")
                   + (f" --views {views}" if views != SHIPPED_VIEWS.get(task, 1) else ""),
        "overrides": stages[-1]["overrides"],
        "stages": stages,
        "symmetry_views": views,
        "dataset": {"root": dataset, "description": describe(dataset)},
        "global_step": metrics["global_step"],
        "early_stopped": bool(metrics.get("early_stopped")),
        "best_checkpoint": Path(metrics["best_model_path"]).name,
        "monitor": monitor,
        "best_value": metrics[f"best/{monitor}"],
        "wall_time_s": wall,
        "machine": f"{platform.machine()} CPU, {torch.get_num_threads()} threads, "
                   f"torch {torch.__version__}",
        "val_at_doublings": at_doublings(val_curve(runs / task, monitor), better),
        "test": split_scores(task, model, dataset),
        "check": {"root": SHIPPED, "split": "test", "metric": KEY_METRIC[task],
                  "value": exported[KEY_METRIC[task]]},
    }
    if task != "vae":
        entry["held_out_meshes"] = held_out_scores(task, model, dataset)
        entry["near_boundary"] = near_boundary_scores(task, model, dataset)
    if task == "mask":
        entry["calibration"] = json.loads((calibration_dir / "calibration.json").read_text())
        natural = json.loads((calibration_dir / "metrics.json").read_text())
        entry["natural"] = {k: v for k, v in natural.items()
                            if k.startswith(("test/natural", "test/balanced"))}
    write_card(task, entry, out_dir)
    manifest_path = out_dir / "manifest.json"
    manifest = (json.loads(manifest_path.read_text()) if manifest_path.is_file()
                else {"format": 1, "files": {}})
    manifest["files"][task] = entry
    manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True,
                                              default=_plain) + "\n")
    return entry


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=["mask", "clearance", "vae"], required=True)
    parser.add_argument("--dataset", default=None,
                        help=f"the training dataset (default per task: {DATASETS})")
    parser.add_argument("--steps", type=int, default=None,
                        help=f"training steps (default {STEPS}; the VAE runs by epochs)")
    parser.add_argument("--anneal-steps", type=int, default=None,
                        help=f"steps of the cosine anneal stage after the first (default "
                             f"{ {k: a.steps for k, a in ANNEAL.items()} }; 0: none)")
    parser.add_argument("--views", type=int, default=None, choices=SYMMETRY_VIEWS,
                        help=f"symmetric copies the network evaluates over (default "
                             f"{SHIPPED_VIEWS}; 1: none)")
    parser.add_argument("--runs", type=Path, default=Path("outputs/pretrained"),
                        help="where the training runs go (one folder per task)")
    parser.add_argument("--out", type=Path, default=PRETRAINED_DIR,
                        help="where the weights, card and manifest go (default: the shipped "
                             "weights' folder)")
    args = parser.parse_args()
    if args.anneal_steps and args.task not in ANNEAL:
        parser.error(f"--anneal-steps: task {args.task!r} has no anneal stage "
                     f"(tasks with one: {sorted(ANNEAL)})")
    if args.views not in (None, 1) and args.task == "vae":
        parser.error("--views: the VAE has no symmetric evaluation")
    entry = build(args.task, args.dataset or DATASETS[args.task], args.steps, args.runs,
                  args.out, args.anneal_steps, args.views)
    print(json.dumps({k: entry[k] for k in ("file", "sha256", "bytes", "dtype", "test")},
                     indent=1, default=_plain))


if __name__ == "__main__":
    main()
