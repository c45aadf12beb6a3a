"""``python -m sweeps.programme NAME... [--scale S] [--seeds L] [--jobs J] [-- OVERRIDE...]``.

The reproduction programme's sweeps one after another, each restored from the archive, run and
archived again (docs/sweeps.md).

For each sweep ``NAME`` (``conf/sweep/<NAME>.yaml``), from the repository root:

1. ``python -m sweeps.archive`` restores its archived runs into
   ``<log dir>/multirun/sweep_<NAME>/<S>``, so that finished runs are skipped;
2. ``python train.py -m +sweep=<NAME> scale=<S> seed=<seeds> hydra/launcher=joblib
   hydra.launcher.n_jobs=<jobs> [OVERRIDE ...]`` trains the rest (a killed run resumes exactly;
   at ``--scale medium_paper`` the object-count sweeps run one such multirun per dataset, with
   its own object counts);
3. the archive keeps every run that finished, also when the sweep failed or was stopped.

The sweep runs in a process group of its own, and stopping the programme (Ctrl-C, SIGTERM, the
end of a session) stops the whole group: joblib's workers outlive a parent killed alone and go
on training beside whatever runs next. A failing sweep stops the programme. Each sweep's output
goes to ``<log dir>/logs/programme/<NAME>.log``. Which sweeps take the seed list and which
run one run at a time (those that sweep ``num_threads``) is :mod:`cagelearn.report.sweep_plan`'s
rule, the one the verdict page's commands follow.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from cagelearn.report.sweep_plan import sweep_argument_lists, sweep_grid
from sweeps.archive import ARCHIVE_ROOT
from sweeps.archive import main as archive_main

ROOT = Path(__file__).resolve().parent.parent
SWEEP_CONF = ROOT / "conf" / "sweep"
DEFAULT_LOG_DIR = ROOT / "outputs"
"""``paths.log_dir`` of conf/paths/default.yaml."""
STOP_GRACE_S = 30.0
"""How long a stopped sweep gets to exit before its group is killed."""


class Stopped(Exception):
    """The programme was told to stop (SIGTERM)."""


def train_commands(name: str, scale: str, seeds: str, jobs: int, overrides: list[str]
                   ) -> list[list[str]]:
    """The ``train.py`` multiruns of one sweep (``cagelearn.report.sweep_plan``: one per dataset
    for the object-count sweeps on the paper-size datasets, else one)."""
    return [[sys.executable, str(ROOT / "train.py"), *arguments, *overrides]
            for arguments in sweep_argument_lists(name, scale, seeds, jobs, SWEEP_CONF)]


def run_group(command: list[str], log: Path) -> int:
    """Run ``command`` from the repository root in a process group of its own, its output
    appended to ``log``; stopping (KeyboardInterrupt, :class:`Stopped`) stops the group
    (SIGTERM, then SIGKILL after :data:`STOP_GRACE_S`) and re-raises."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a") as out:
        out.write(f"$ {' '.join(command)}\n")
        out.flush()
        proc = subprocess.Popen(command, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            return proc.wait()
        except BaseException:
            stop_group(proc)
            raise


def stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM ``proc``'s process group; SIGKILL what is left of it after the grace period or
    once the leader exited (its workers may outlive it)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE_S
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _raise_stopped(signum: int, frame: object) -> None:
    raise Stopped(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    overrides = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+", help="sweeps of conf/sweep/, in order")
    parser.add_argument("--scale", default="medium")
    parser.add_argument("--seeds", default="0,1,2", help="the seed list of each sweep")
    parser.add_argument("--jobs", type=int, default=2, help="runs side by side (joblib)")
    parser.add_argument("--log-dir", type=Path, default=None,
                        help="another paths.log_dir for the sweep directories and logs "
                             "(default: the config's, outputs/)")
    parser.add_argument("--archive-root", type=Path, default=ARCHIVE_ROOT,
                        help="the archive (docs/results/runs)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    for name in args.names:
        try:
            sweep_grid(name, SWEEP_CONF)
        except ValueError as error:
            parser.error(str(error))
    signal.signal(signal.SIGTERM, _raise_stopped)
    log_dir = (args.log_dir or DEFAULT_LOG_DIR).resolve()
    # paths.log_dir only when given: it is part of every run's recorded config
    overrides = [*([f"paths.log_dir={log_dir}"] if args.log_dir else []), *overrides]
    for name in args.names:
        sweep_dir = log_dir / "multirun" / f"sweep_{name}" / args.scale
        archive = args.archive_root / f"sweep_{name}" / args.scale
        if archive.is_dir():
            archive_main([str(sweep_dir), "--archive", str(archive)])
        log = log_dir / "logs" / "programme" / f"{name}.log"
        print(f"=== sweep {name} ({time.strftime('%H:%M:%S')}): log {log}", flush=True)
        status = 0
        for command in train_commands(name, args.scale, args.seeds, args.jobs, overrides):
            try:
                status = run_group(command, log)
            finally:
                if sweep_dir.is_dir():
                    archive_main([str(sweep_dir), "--archive", str(archive)])
            if status != 0:
                break
        print(f"=== sweep {name}: exit {status} ({time.strftime('%H:%M:%S')})", flush=True)
        if status != 0:
            return status
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (KeyboardInterrupt, Stopped) as stop:
        print(f"stopped ({stop or 'interrupt'}): the sweep's process group was stopped; the "
              "same command resumes", file=sys.stderr)
        sys.exit(130)
