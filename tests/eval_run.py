"""Running ``python eval.py`` in a subprocess for the pipeline-task tests."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_eval(task: str, out: Path, checkpoints: dict[str, Path] | None, *overrides: str) -> dict:
    """Run ``eval.py task=TASK`` into ``out`` (one torch thread, ``checkpoints`` as the models)
    and return its ``results.json``; a failed run fails the test with its log."""
    models = [] if checkpoints is None else [
        f"models.mask={checkpoints['mask']}", f"models.clearance={checkpoints['clearance']}"]
    run = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), f"task={task}", f"hydra.run.dir={out}",
         "num_threads=1", *models, *overrides],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    return json.loads((out / "results.json").read_text())
