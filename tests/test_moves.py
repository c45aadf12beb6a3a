"""One-tool moves of configurations (:mod:`cagelearn.moves`)."""

from __future__ import annotations

import numpy as np
import pytest

from cagelearn.moves import normalize_theta, perturbed
from cagelearn.sampling import Configurations, sample_configurations
from cagelearn.tools import default_tool_kinds


def _parents() -> Configurations:
    obj = np.array([[0.0, 0.0, 5.0]])
    return sample_configurations(obj, 2, mode="band", kinds=default_tool_kinds(),
                                 rng=np.random.default_rng(4), n_tools=(3, 4))


def test_children_follow_their_parents_in_order_with_exactly_one_tool_moved() -> None:
    parents = _parents()
    children = perturbed(parents, 5, 1.0, 0.2, np.random.default_rng(0))
    assert len(children) == 10
    for i in range(10):
        parent = i // 5
        assert np.array_equal(children.kind_ids[i], parents.kind_ids[parent])
        moved = np.any(children.poses[i] != parents.poses[parent], axis=1)
        assert moved.sum() == 1 and parents.kind_ids[parent, np.argmax(moved)] >= 0
    assert np.all((children.poses[..., 2] >= 0) & (children.poses[..., 2] < np.pi))


def test_one_parent_keeps_the_planners_random_draws() -> None:
    """For one parent the draws are those of the planner's former one-parent version: the tool
    from ``integers(n_tools)``, then the steps, then the turns."""
    parents = _parents()
    one = perturbed(parents.subset([1]), 4, 1.0, 0.2, np.random.default_rng(7))
    rng = np.random.default_rng(7)
    tool = rng.integers(int(parents.n_tools[1]), size=4)
    step = rng.normal(0.0, 1.0, size=(4, 2))
    turn = rng.normal(0.0, 0.2, size=4)
    moved = np.repeat(parents.poses[1].astype(np.float64)[None], 4, axis=0)
    moved[np.arange(4), tool, :2] += step
    moved[np.arange(4), tool, 2] += turn
    assert np.array_equal(one.poses, normalize_theta(moved.astype(np.float32)))


@pytest.mark.parametrize("bad", [0, -2, 1.5, True])
def test_bad_child_count_is_refused_naming_it(bad: object) -> None:
    with pytest.raises(ValueError, match="n_children"):
        perturbed(_parents(), bad, 1.0, 0.2, np.random.default_rng(0))  # type: ignore[arg-type]
