"""Planning in the background for one session: the query CLI's planner call, with progress.

The settings are the CLI's (``python eval.py task=acquisition query=...``): the dataset's tool
kinds and verifying resolution, the training split's cages transferred by Hamming distance, 10
proposals, robust ranking, hold rates with :mod:`cagelearn.planning.holding`'s defaults (as the
CLI's); the page sets the budget, the hold trials, a time limit and the seed.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

from cagelearn.evaluation.proposals import plan_document
from cagelearn.planning import PlanBudget, plan_cages
from cagelearn.planning.holding import (
    DEFAULT_HOLD_BUDGET,
    DEFAULT_HOLD_TOP,
    DEFAULT_HOLD_TRIALS,
    HOLD_PARAMS,
)
from cagelearn.planning.inputs import ObjectQuery
from cagelearn.studio.objects import BadInput
from cagelearn.studio.resources import TRANSFER_METRIC, Resources

N_PROPOSALS = 10


@dataclass(frozen=True)
class PlanSettings:
    """What the page asks for: a budget, hold trials, a time cap (seconds) and the seed."""

    budget: PlanBudget
    hold_trials: int = DEFAULT_HOLD_TRIALS
    time_limit_s: float | None = None
    seed: int = 0


def parse_settings(body: Any) -> PlanSettings:
    """The settings of a request body ``{"budget": {PlanBudget fields}, "hold_trials": int,
    "time_limit_s": float | null, "seed": int}``; ``BadInput`` naming a bad field."""
    body = body if isinstance(body, dict) else {}
    budget = body.get("budget") or {}
    fields = set(PlanBudget.__dataclass_fields__)
    if not isinstance(budget, dict) or set(budget) - fields:
        raise BadInput(f"unknown budget field(s) {sorted(set(budget) - fields)}; PlanBudget has "
                       f"{sorted(fields)}")
    hold, limit, seed = body.get("hold_trials", DEFAULT_HOLD_TRIALS), body.get("time_limit_s"), \
        body.get("seed", 0)
    if isinstance(hold, bool) or not isinstance(hold, int) or not 0 <= hold <= 100:
        raise BadInput(f"hold_trials must be an integer in 0..100, got {hold!r}")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int | float)
                              or not limit > 0):
        raise BadInput(f"time_limit_s must be a number > 0 or null, got {limit!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BadInput(f"seed must be an integer >= 0, got {seed!r}")
    try:
        return PlanSettings(PlanBudget(**budget), hold, limit, seed)
    except (TypeError, ValueError) as error:
        raise BadInput(str(error)) from None


@dataclass
class PlanJob:
    """One planning run: its state (``running``, ``done``, ``failed``), the stage it is in,
    when each stage started (seconds after the start) and, when done, the document."""

    token: int
    settings: PlanSettings
    state: str = "running"
    stage: str | None = None
    stages: list[tuple[str, float]] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)
    seconds: float | None = None
    error: str | None = None
    document: dict[str, Any] | None = None

    def on_stage(self, name: str) -> None:
        self.stage = name
        self.stages.append((name, time.perf_counter() - self.started))

    def status(self) -> dict[str, Any]:
        """JSON-ready progress (the document once done)."""
        return {"state": self.state, "stage": self.stage, "stages": self.stages,
                "elapsed": (self.seconds if self.seconds is not None
                            else time.perf_counter() - self.started),
                "error": self.error, "document": self.document}


def cli_settings(settings: PlanSettings) -> dict[str, Any]:
    """``proposals.json``'s ``settings``, with the query CLI's keys."""
    return {"screen": "coarse", "rank_by": "robust", "robustness_poses": 8, "n_tools": [3, 4],
            "time_limit_s": settings.time_limit_s, "hold_trials": settings.hold_trials,
            "hold_top": DEFAULT_HOLD_TOP, "hold_budget": DEFAULT_HOLD_BUDGET,
            "hold_strength": {"step": HOLD_PARAMS.step, "t_max_s": HOLD_PARAMS.t_max,
                              "escape_test": HOLD_PARAMS.escape_test,
                              "engine": HOLD_PARAMS.engine},
            "budget": dict(settings.budget.__dict__), "transfer_metric": TRANSFER_METRIC,
            "seed": settings.seed, "made_by": "cagelearn.studio"}


def run_plan(job: PlanJob, resources: Resources, query: ObjectQuery) -> None:
    """Plan ``query`` with ``job``'s settings, filling in the job (never raises)."""
    s = job.settings
    try:
        transfer = s.budget.transfer_objects > 0 and s.budget.transfer_cages > 0
        result = plan_cages(query.disks, tool_kinds=resources.kinds, n_proposals=N_PROPOSALS,
                            budget=s.budget, seed=s.seed,
                            known=resources.transfer if transfer else None,
                            a_e=query.a_e, labeller_options=resources.labeller_options,
                            time_limit_s=s.time_limit_s, hold_trials=s.hold_trials,
                            hold_top=DEFAULT_HOLD_TOP, hold_budget=DEFAULT_HOLD_BUDGET,
                            on_stage=job.on_stage)
        job.document = plan_document(query, result, cli_settings(s))
        job.state = "done"
    except Exception as error:  # shown in the page; the server goes on
        job.error, job.state = f"{type(error).__name__}: {error}", "failed"
    finally:
        job.seconds = time.perf_counter() - job.started
        job.stage = None


def start_plan(job: PlanJob, resources: Resources, query: ObjectQuery) -> threading.Thread:
    """``run_plan`` on a daemon thread (started)."""
    thread = threading.Thread(target=run_plan, args=(job, resources, query), daemon=True,
                              name="studio-plan")
    thread.start()
    return thread
