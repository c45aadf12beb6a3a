"""Hold rates of the planner's proposals: shaken, re-ranked by holding, weak cages said."""

import dataclasses

import numpy as np
import pytest

from cagelearn.evaluation.scenes import named_objects
from cagelearn.planning import plan_cages
from cagelearn.planning.holding import (
    HOLD_PARAMS,
    is_weak,
    proposal_tools,
    robust_hold,
    weak_reason,
    with_hold_rates,
)
from cagelearn.simulation import HoldRate, hold_rate
from cagelearn.tools import default_tool_kinds


@pytest.fixture(scope="module")
def shaken():
    hook = named_objects(["hook"], seed=0)[0]
    return hook, plan_cages(hook.disks, a_e=hook.a_e, n_proposals=4, seed=1, hold_trials=3,
                            hold_top=3)


def test_the_best_proposals_carry_a_seeded_hold_rate_and_are_ranked_by_it(shaken):
    hook, plan = shaken
    first = plan.proposals[0]
    assert first.hold.trials == first.hold.planned == 3  # the winner is always shaken in full
    assert plan.proposals[3].hold is None  # beyond hold_top
    scores = [robust_hold(p) for p in plan.proposals[:3]]
    assert scores == sorted(scores, reverse=True)
    assert [p.rank for p in plan.proposals] == [1, 2, 3, 4]
    assert first.hold.unsound_trials == 0 and first.hold.deepest_relative_overlap < 0.05
    assert first.hold.escape_test == HOLD_PARAMS.escape_test == "separated"
    assert "hold" in plan.stats.seconds
    # the same seed and trials again: the same figure
    again = hold_rate(hook.disks, proposal_tools(first, default_tool_kinds()), HOLD_PARAMS,
                      3, first.hold.seed)
    assert again == first.hold
    entry = plan.to_dict()["proposals"][0]
    assert entry["hold_rate"]["trials"] == 3 and entry["weak"] == is_weak(first)


def test_the_race_picks_what_shaking_every_proposal_in_full_picks(shaken):
    hook, plan = shaken
    kinds = default_tool_kinds()
    unshaken = sorted((dataclasses.replace(p, hold=None) for p in plan.proposals),
                      key=lambda p: p.candidate)  # any order: the race must not depend on luck
    raced = with_hold_rates(hook.disks, unshaken, kinds, trials=4, seed=5, top=4)
    full = [dataclasses.replace(p, hold=hold_rate(hook.disks, proposal_tools(p, kinds),
                                                  HOLD_PARAMS, 4, seed=5 * 1_000_003
                                                  + p.candidate)) for p in unshaken]
    best = max(range(4), key=lambda i: (robust_hold(full[i]), -i))
    assert raced[0].candidate == full[best].candidate and raced[0].hold == full[best].hold
    for p in raced[1:]:  # the others: skipped, stopped early, or in full; never above the best
        assert p.hold is None or robust_hold(p) <= robust_hold(raced[0])
        if p.hold is not None and p.hold.trials < p.hold.planned:
            assert _fraction_of(p) * p.hold.upper <= robust_hold(raced[0])


def _fraction_of(p):
    return 1.0 if p.robustness is None else p.robustness.fraction_in_cage


def test_a_shaking_that_cannot_beat_the_best_stops_early():
    params = dataclasses.replace(HOLD_PARAMS, t_max=1.0)
    open_side = [np.array([[6.0, y, 1.0] for y in (-2.0, 0.0, 2.0)])]  # one wall: escapes
    disk = np.array([[0.0, 0.0, 3.0]])
    hold = hold_rate(disk, open_side, params, trials=6, seed=0, give_up_at=0.5)
    assert hold.planned == 6 and hold.trials == 3 and hold.held == 0 and hold.upper == 0.5
    full = hold_rate(disk, open_side, params, trials=6, seed=0)
    assert full.trials == full.planned == 6 and full.upper == full.rate == 0.0


def test_a_weak_best_cage_is_flagged_and_said(shaken):
    _, plan = shaken
    weak = dataclasses.replace(plan.proposals[0], hold=HoldRate(
        rate=0.2, trials=10, held=2, mean_escape_s=1.5, deepest_relative_overlap=0.01,
        unsound_trials=0, escape_test="separated", step=2.0, t_max=5.0, engine="box2d",
        seed=0, planned=10))
    assert is_weak(weak) and weak.to_dict()["weak"] is True
    assert "holds the object in only 2 of 10 shaking trials" in weak_reason(weak)
    assert not is_weak(dataclasses.replace(weak, hold=None))


@pytest.mark.parametrize("trials", [-1, 1.5, "3"])
def test_a_bad_hold_trial_count_is_refused(trials):
    with pytest.raises(ValueError, match="number of shaking trials"):
        plan_cages(np.array([[0.0, 0.0, 3.0]]), hold_trials=trials)
