"""The library from a wheel: ``pip install .`` (not editable) into a fresh venv outside the
repository, then the labeller, the shipped networks and the planner's search-and-verify path.

Slow (it installs every dependency): ``pytest -m slow tests/test_wheel.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent("""
    import json
    import numpy as np
    import cagelearn
    from cagelearn.caging import label
    from cagelearn.pipeline import CagePipeline
    from cagelearn.planning import PlanBudget, plan_cages

    assert "site-packages" in cagelearn.__file__, cagelearn.__file__
    ring = np.array([[9.0 * np.cos(a), 9.0 * np.sin(a), 2.0]
                     for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)])
    obj = np.array([[0.0, 0.0, 5.0]])
    caged = label(obj, ring)
    pipe = CagePipeline.from_pretrained()
    p_cage, q_cl = pipe.evaluate_batch(obj, [ring])
    plan = plan_cages(np.array([[0.0, 0.0, 6.0], [5.0, 0.0, 4.0]]),
                      budget=PlanBudget(n_samples=300, n_verify=6, refine_rounds=1), seed=0,
                      robustness_poses=2)
    print(json.dumps({"in_cage": bool(caged.in_cage), "p_cage": float(p_cage[0]),
                      "threshold": pipe.threshold, "proposals": len(plan.proposals)}))
""")


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_wheel_install_runs_the_library_outside_the_checkout(tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, "torch==2.13.0"], check=True, cwd=tmp_path)
    subprocess.run([*pip, str(ROOT)], check=True, cwd=tmp_path)
    run = subprocess.run([str(venv / "bin" / "python"), "-c", SCRIPT], cwd=tmp_path,
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["in_cage"] is True
    assert 0 <= result["p_cage"] <= 1 and 0 < result["threshold"] < 1
    assert result["proposals"] >= 1
