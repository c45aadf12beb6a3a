"""Thread settings of the entry points (cagelearn.runtime): ``auto`` depends on the machine only."""

import os
import subprocess
import sys
import time

import pytest

from cagelearn import runtime
from cagelearn.runtime import cgroup_cpu_quota, resolve_num_threads, usable_cores


def test_explicit_and_default_settings_pass_through():
    assert resolve_num_threads(None) is None
    assert resolve_num_threads(3) == 3


def test_auto_is_the_usable_cores():
    chosen = resolve_num_threads("auto")
    assert chosen == usable_cores()
    assert 1 <= chosen <= len(os.sched_getaffinity(0))


def test_auto_does_not_change_when_the_machine_is_busy():
    idle = resolve_num_threads("auto")
    busy = [subprocess.Popen([sys.executable, "-c", "import time\nt = time.time()\n"
                              "while time.time() - t < 5: pass"])
            for _ in range(len(os.sched_getaffinity(0)))]  # every core kept busy
    try:
        time.sleep(0.3)
        assert resolve_num_threads("auto") == idle
    finally:
        for process in busy:
            process.kill()
            process.wait()


def test_auto_follows_the_affinity_and_the_cgroup_quota(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    quota = tmp_path / "cpu.max"
    assert usable_cores(quota) == 4  # no quota file
    for text, cores in (("max 100000\n", 4), ("150000 100000\n", 2), ("50000 100000\n", 1),
                        ("800000 100000\n", 4)):
        quota.write_text(text)
        assert usable_cores(quota) == cores, text
    quota.write_text("garbage")
    assert cgroup_cpu_quota(quota) is None and usable_cores(quota) == 4
    quota.write_text("150000 100000\n")
    monkeypatch.setattr(runtime, "CGROUP_CPU_MAX", quota)  # as in a container of 1.5 CPUs
    assert resolve_num_threads("auto") == 2


@pytest.mark.parametrize("bad", [0, -2, "two", 1.5, True])
def test_bad_settings_name_the_value(bad):
    with pytest.raises(ValueError, match="num_threads"):
        resolve_num_threads(bad)
