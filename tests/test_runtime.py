"""Thread settings of the entry points (cagelearn.runtime)."""

import os

import pytest

from cagelearn.runtime import idle_cores, resolve_num_threads


def test_explicit_and_default_settings_pass_through():
    assert resolve_num_threads(None) is None
    assert resolve_num_threads(3) == 3


def test_auto_picks_between_one_and_the_usable_cores():
    chosen = resolve_num_threads("auto")
    assert 1 <= chosen <= len(os.sched_getaffinity(0))


def test_idle_cores_lies_between_zero_and_the_core_count():
    idle = idle_cores(interval=0.05)
    assert idle is None or 0 <= idle <= os.cpu_count()


@pytest.mark.parametrize("bad", [0, -2, "two", 1.5, True])
def test_bad_settings_name_the_value(bad):
    with pytest.raises(ValueError, match="num_threads"):
        resolve_num_threads(bad)
