"""One rule for what a sweep runs: the programme's command, the verdict page's command and the
count of planned runs all come from the sweep's grid in conf/sweep/."""

from __future__ import annotations

from pathlib import Path

import pytest

from cagelearn.report.reproduction import sweep_command
from cagelearn.report.sweep_plan import planned_runs, sweep_arguments, sweep_grid
from sweeps.programme import SWEEP_CONF, train_command

SWEEPS = sorted(p.stem for p in SWEEP_CONF.glob("*.yaml"))


@pytest.mark.parametrize("name", SWEEPS)
def test_the_page_gives_the_programmes_command_for_every_sweep(name):
    programme = train_command(name, "medium", "0,1,2", 2, [])[2:]  # less python and train.py
    assert sweep_command(name, "medium") == f"`python train.py {' '.join(programme)}`"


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
