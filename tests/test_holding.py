"""Hold rates of the planner's proposals: shaken, re-ranked by holding, weak cages said."""

import dataclasses

import numpy as np
import pytest

from cagelearn.evaluation.scenes import named_objects
from cagelearn.planning import plan_cages
from cagelearn.planning.holding import HOLD_PARAMS, is_weak, proposal_tools, weak_reason
from cagelearn.simulation import HoldRate, hold_rate
from cagelearn.tools import default_tool_kinds


@pytest.fixture(scope="module")
def shaken():
    hook = named_objects(["hook"], seed=0)[0]
    return hook, plan_cages(hook.disks, a_e=hook.a_e, n_proposals=4, seed=1, hold_trials=3,
                            hold_top=2)


def test_the_best_proposals_carry_a_seeded_hold_rate_and_are_ranked_by_it(shaken):
    hook, plan = shaken
    first, second, *rest = plan.proposals
    assert first.hold.trials == second.hold.trials == 3 and all(p.hold is None for p in rest)
    assert first.hold.rate >= second.hold.rate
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


def test_a_weak_best_cage_is_flagged_and_said(shaken):
    _, plan = shaken
    weak = dataclasses.replace(plan.proposals[0], hold=HoldRate(
        rate=0.2, trials=10, held=2, mean_escape_s=1.5, deepest_relative_overlap=0.01,
        unsound_trials=0, escape_test="separated", step=2.0, t_max=5.0, engine="box2d",
        seed=0))
    assert is_weak(weak) and weak.to_dict()["weak"] is True
    assert "holds the object in only 2 of 10 shaking trials" in weak_reason(weak)
    assert not is_weak(dataclasses.replace(weak, hold=None))


@pytest.mark.parametrize("trials", [-1, 1.5, "3"])
def test_a_bad_hold_trial_count_is_refused(trials):
    with pytest.raises(ValueError, match="number of shaking trials"):
        plan_cages(np.array([[0.0, 0.0, 3.0]]), hold_trials=trials)
