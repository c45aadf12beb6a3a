"""The planner and the query command line load no network stack: Lightning and torch start in
seconds, and only the networks need them (each import runs in a fresh interpreter)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_eval_acquisition import SMALL_BUDGET

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "lightning", "torchmetrics")


@pytest.mark.parametrize("module", [
    "cagelearn.planning",
    "cagelearn.planning.inputs",
    "cagelearn.evaluation.acquisition",  # eval.py's task=acquisition query=PATH
])
def test_planning_imports_no_torch_or_lightning(module):
    code = (f"import sys, {module}; "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "[]", f"{module} imports {run.stdout.strip()}"


def test_the_query_command_line_never_imports_torch_or_matplotlib(tmp_path):
    """``python eval.py task=acquisition query=PHOTO``, traced by ``-X importtime``: no torch,
    and no matplotlib either (``proposals.png`` is drawn with OpenCV)."""
    run = subprocess.run(
        [sys.executable, "-X", "importtime", str(ROOT / "eval.py"), "task=acquisition",
         f"query={ROOT / 'tests' / 'data' / 'drill_photo.jpg'}", f"hydra.run.dir={tmp_path}",
         "task.n_rotations=24", "task.n_proposals=2", SMALL_BUDGET],
        capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    imported = {line.rsplit("|", 1)[1].strip().split(".")[0]
                for line in run.stderr.splitlines() if line.startswith("import time:")}
    heavy = {*HEAVY, "matplotlib"}
    assert "cagelearn" in imported and imported.isdisjoint(heavy), imported & heavy
    assert (tmp_path / "proposals.json").is_file()
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["run/num_threads"] is None  # no torch threads to set
