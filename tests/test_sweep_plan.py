"""One rule for what a sweep runs: the programme's command, the verdict page's command and the
count of planned runs all come from the sweep's grid in conf/sweep/."""

from __future__ import annotations

from pathlib import Path

import pytest

from cagelearn.report.reproduction import sweep_command
from cagelearn.report.sweep_plan import (
    PAPER_SIZE_SCALE,
    planned_runs,
    sweep_argument_lists,
    sweep_arguments,
    sweep_grid,
)
from sweeps.programme import SWEEP_CONF, train_commands

SWEEPS = sorted(p.stem for p in SWEEP_CONF.glob("*.yaml"))


@pytest.mark.parametrize("scale", ["medium", PAPER_SIZE_SCALE])
@pytest.mark.parametrize("name", SWEEPS)
def test_the_page_gives_the_programmes_command_for_every_sweep(name, scale):
    programme = [c[2:] for c in train_commands(name, scale, "0,1,2", 2, [])]  # less train.py
    assert sweep_command(name, scale) == "<br>".join(
        f"`python train.py {' '.join(arguments)}`" for arguments in programme)


def test_the_object_count_sweeps_run_each_paper_size_dataset_at_its_own_counts():
    general, band = sweep_argument_lists("clearance_objects", PAPER_SIZE_SCALE, "0,1,2", 2,
                                         SWEEP_CONF)
    assert general[-2:] == ["data=pc_general", "data.n_objects=1000,null,100,10,1"]
    assert band[-2:] == ["data=pc_band", "data.n_objects=null,100,10,1"]  # 617 < 1000
    # (5 + 4) dataset-count cells x 2 archs x 3 seeds; at medium: 2 datasets x 4 counts
    assert planned_runs("clearance_objects", 3, SWEEP_CONF, PAPER_SIZE_SCALE) == 9 * 2 * 3
    assert planned_runs("clearance_objects", 3, SWEEP_CONF) == 2 * 4 * 2 * 3
    assert len(sweep_argument_lists("cage_ratio", PAPER_SIZE_SCALE, "0", 2, SWEEP_CONF)) == 1


def test_a_placeholder_seed_in_the_grid_is_replaced_by_the_seed_list():
    assert sweep_grid("clearance_intervals", SWEEP_CONF)["seed"] == "0"  # the placeholder
    assert "seed=0,1,2" in sweep_arguments("clearance_intervals", "medium", "0,1,2", 2,
                                           SWEEP_CONF)
    assert planned_runs("clearance_intervals", 3, SWEEP_CONF) == 3


def test_a_grid_with_seeds_of_its_own_keeps_them_and_runs_one_at_a_time():
    arguments = sweep_arguments("threads", "medium", "5,6", 2, SWEEP_CONF)
    assert not any(a.startswith("seed=") or "launcher" in a for a in arguments)
    assert planned_runs("threads", 2, SWEEP_CONF) == 2 * 3  # num_threads 1,2 x its seeds 0,1,2


def test_planned_runs_multiply_the_axes_of_a_grid(tmp_path: Path):
    (tmp_path / "grid.yaml").write_text(
        "hydra:\n  sweeper:\n    params:\n      a: 1,2,3\n      b: x,y\n      seed: 0\n")
    assert planned_runs("grid", 4, tmp_path) == 3 * 2 * 4
    assert planned_runs("absent", 4, tmp_path) is None
    with pytest.raises(ValueError, match=r"no sweep 'absent'.*\['grid'\]"):
        sweep_arguments("absent", "smoke", "0", 1, tmp_path)
