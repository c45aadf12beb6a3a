"""Seed aggregation: known means and intervals, refusals on mixed configs and repeated seeds."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from scipy import stats

from cagelearn.report.runs import Run
from cagelearn.report.seeds import (
    check_seed_list,
    differing_keys,
    group_by_config,
    resolve,
    summarize,
    t_interval,
)


def run(seed: int, value: float, **config) -> Run:
    base = {"seed": seed, "model": {"arch": "multires"}, "data": {"cage_ratio": 0.1},
            "num_threads": 2}
    for key, v in config.items():
        section, name = key.split("__")
        base[section] = {**base[section], name: v}
    return Run(job_dir=Path(f"job{seed}"), sweep_name="cage_ratio", choices={}, config=base,
               metrics={"test/mse": value}, curves=None)


def test_t_interval_of_a_known_sample() -> None:
    mean, sd, low, high = t_interval([1.0, 2.0, 3.0])
    assert mean == 2.0 and sd == 1.0
    half = stats.t.ppf(0.975, 2) / math.sqrt(3)  # 4.303 / 1.732
    assert low == pytest.approx(2.0 - half) and high == pytest.approx(2.0 + half)
    assert half == pytest.approx(2.484, abs=1e-3)
    one = t_interval([5.0])
    assert one[0] == 5.0 and math.isnan(one[2])


def test_summary_over_seeds_and_resolution() -> None:
    a = summarize([run(s, v) for s, v in zip((2, 0, 1), (0.30, 0.10, 0.20), strict=True)],
                  "test/mse")
    assert a.seeds == (0, 1, 2) and a.values == (0.10, 0.20, 0.30)
    assert a.mean == pytest.approx(0.2) and a.n == 3
    b = summarize([run(s, 1.0 + 0.01 * s) for s in range(3)], "test/mse")
    assert resolve(a, b) == "a < b" and resolve(b, a) == "a > b"
    close = summarize([run(s, 0.2 + 0.05 * (s - 1)) for s in range(3)], "test/mse")
    assert resolve(a, close) == "unresolved"
    assert "± " in a.text() and "(n=3)" in a.text()


def test_mixed_configs_are_refused_naming_the_keys() -> None:
    runs = [run(0, 0.1), run(1, 0.2, model__arch="singleres"),
            run(2, 0.3, data__cage_ratio=0.2)]
    with pytest.raises(ValueError, match=r"data\.cage_ratio, model\.arch"):
        summarize(runs, "test/mse")
    assert differing_keys(runs) == ["data.cage_ratio", "model.arch"]
    assert [len(g) for g in group_by_config([*runs, run(3, 0.4)])] == [2, 1, 1]


def test_runs_of_other_config_group_choices_are_other_configurations() -> None:
    """The written config keeps ``data.root: ...${hydra:runtime.choices.data}...``: the same
    text for PC-general and PC-band; the choices tell them apart."""
    general = [replace(run(s, 0.1), choices={"data": "pc_general"}) for s in range(2)]
    band = [replace(run(s, 0.2), choices={"data": "pc_band"}) for s in range(2)]
    assert [len(g) for g in group_by_config([*general, *band])] == [2, 2]
    with pytest.raises(ValueError, match=r"choices\.data"):
        summarize([general[0], band[1]], "test/mse")


def test_repeated_seeds_are_refused() -> None:
    with pytest.raises(ValueError, match=r"seed\(s\) \[1\]"):
        summarize([run(1, 0.1), run(1, 0.2)], "test/mse")
    with pytest.raises(ValueError, match=r"bad seed list \[0, 1, 1\]"):
        check_seed_list([0, 1, 1])
    assert check_seed_list([0, 1, 2]) == [0, 1, 2]


def test_runs_recorded_before_keys_were_added_group_with_runs_at_their_old_values() -> None:
    """An archived run's config lacks ``model.lr_schedule``; a new run at ``constant`` is the
    same configuration, one at ``cosine`` is not."""
    old = run(0, 1.0)
    new = run(1, 2.0, model__lr_schedule="constant")
    other = run(2, 3.0, model__lr_schedule="cosine")
    assert [len(g) for g in group_by_config([old, new, other])] == [2, 1]
    assert differing_keys([old, other]) == ["model.lr_schedule"]
    assert summarize([old, new], "test/mse").n == 2
