"""A configuration's hold rate: the fraction of its shaking trials in which the object has not
escaped by ``t_max`` (the measure the caging literature uses), with the simulation's error."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cagelearn.simulation.params import ShakeParams
from cagelearn.simulation.trial import shake_trial


@dataclass(frozen=True)
class HoldRate:
    """Shaking trials of one configuration under one escape test.

    Attributes:
        rate: fraction of the trials run not escaped by ``t_max``.
        trials: trials run; held: of them, not escaped.
        planned: trials asked for; fewer ran when the shaking stopped early (``give_up_at``),
            once the rate could no longer exceed what was asked.
        mean_escape_s: mean escape time (s; ``t_max`` for a trial that held).
        deepest_relative_overlap: the deepest object-tool overlap of any trial, relative to the
            smaller radius of its pair (the simulation's error).
        unsound_trials: trials whose deepest overlap exceeded the tolerance (should be 0).
        escape_test, step, t_max, engine, seed: how it was measured (step in units, t_max s).
    """

    rate: float
    trials: int
    held: int
    mean_escape_s: float
    deepest_relative_overlap: float
    unsound_trials: int
    escape_test: str
    step: float
    t_max: float
    engine: str
    seed: int
    planned: int

    @property
    def upper(self) -> float:
        """The rate had every trial not run held (``rate`` when all ``planned`` ran)."""
        return (self.held + self.planned - self.trials) / self.planned

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "upper": self.upper}


def check_trials(trials: Any) -> int:
    """``trials`` as a positive int, or ValueError naming it."""
    if isinstance(trials, bool) or not isinstance(trials, int | np.integer) or trials < 1:
        raise ValueError(f"the number of shaking trials must be an int >= 1, got {trials!r}")
    return int(trials)


def hold_rate(object_disks: ArrayLike, tools: Sequence[ArrayLike], params: ShakeParams,
              trials: int, seed: int, give_up_at: float | None = None) -> HoldRate:
    """Shake ``tools`` (one ``(n_k, 3)`` disk array each) around the object (``(N, 3)`` disks)
    ``trials`` times under ``params.escape_test``, trial ``t`` drawing its steps from
    ``default_rng([seed, t])``; with ``give_up_at``, stop as soon as the rate can no longer
    exceed it (:attr:`HoldRate.upper` ``<= give_up_at``: the trials run are the first ones of
    the full run, so what they measured is unchanged)."""
    n = check_trials(trials)
    test = params.escape_test
    records = []
    held = 0
    for t in range(n):
        record = shake_trial(object_disks, tools, params, np.random.default_rng([seed, t]),
                             tests=(test,))
        records.append(record)
        held += int(record.escape_s[test] >= params.t_max)
        if give_up_at is not None and (held + n - t - 1) / n <= give_up_at:
            break
    escape = np.array([r.escape_s[test] for r in records])
    ran = len(records)
    return HoldRate(
        rate=held / ran, trials=ran, held=held, mean_escape_s=float(escape.mean()),
        deepest_relative_overlap=float(max(r.deepest_relative for r in records)),
        unsound_trials=sum(not r.sound for r in records), escape_test=test,
        step=params.step, t_max=params.t_max, engine=params.engine, seed=int(seed), planned=n,
    )
