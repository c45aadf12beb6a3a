"""The planner and the query command line load no network stack: Lightning and torch start in
seconds, and only the networks need them (each import runs in a fresh interpreter)."""

import subprocess
import sys

import pytest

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
