"""The cage planner on real labellers: known answers, certificates, determinism, robustness."""

import json
from pathlib import Path

import numpy as np
import pytest

from cagelearn.acquisition.known import known_set
from cagelearn.caging import label
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.geometry import clearance
from cagelearn.moves import valid_configurations
from cagelearn.planning import PlanBudget, TransferSource, plan_cages
from cagelearn.planning.inputs import read_query
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.robustness import object_poses, robustness
from cagelearn.sampling import Configurations, sample_configurations
from cagelearn.shapes import DEFAULT_CIRCUMRADIUS
from cagelearn.tools import ToolKind, default_tool_kinds

SMALL = PlanBudget(n_samples=400, n_verify=8, refine_rounds=1, refine_parents=2,
                   refine_children=8, refine_verify=4)
DISK_TOOL = ToolKind("disk", 1, 4.0)


def c_shape(inner: float = 5.0, width: float = 2.0, gap_deg: float = 40.0) -> np.ndarray:
    """A C of overlapping disks: centre-line radius ``inner + width / 2``, the opening (about
    +x) narrower than the 4-unit tool disk."""
    r = width / 2
    radius = inner + r
    half_gap = np.radians(gap_deg) / 2
    angles = np.linspace(half_gap, 2 * np.pi - half_gap, 40)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(40, r)])


def ring_of_tools(radius: float, n: int, r: float) -> np.ndarray:
    phi = np.arange(n) * 2 * np.pi / n
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n, r)])


def test_c_shape_has_a_complete_cage_with_one_disk_inside():
    """Known answer: a 4-unit disk inside a C whose opening is ~4.1 units wide at its centre
    line but narrower than the disk between the end disks cannot leave: Q_cl = 0."""
    obj = c_shape()
    gap = np.hypot(*(obj[0, :2] - obj[-1, :2])) - 2 * obj[0, 2]
    assert gap < DISK_TOOL.diameter  # the opening is narrower than the tool
    result = plan_cages(obj, tool_kinds=[DISK_TOOL], n_tools=(1,), budget=SMALL, seed=0)
    best = result.best
    assert best is not None and best.certificate.in_cage
    assert best.certificate.complete_cage and best.certificate.q_cl == 0.0
    assert np.hypot(*best.tool_poses[0, :2]) < 5.0  # the tool sits inside the C
    again = label(obj, best.tool_disks)
    assert again.q_cl == best.certificate.q_cl and again.eps_col == best.certificate.eps_col


@pytest.fixture(scope="module")
def shipped():
    store = DatasetStore.open(SHIPPED_DATASETS["pc_band"])
    test_objects = [r for r in store.objects if r.split == "test"]
    return store, test_objects, TransferSource(known_set(store, "train"), n_rotations=24)


def test_every_certificate_rechecks_and_the_order_is_verified_quality(shipped):
    store, objects, source = shipped
    rec = objects[0]
    options = store.manifest.params["labeller_options"]
    result = plan_cages(rec.disks, tool_kinds=store.tool_kinds, known=source, a_e=rec.a_e,
                        labeller_options=options, budget=SMALL, seed=3, n_proposals=5,
                        rank_by="quality")
    assert result.proposals, result.reason
    for p in result.proposals:
        again = label(rec.disks, p.tool_disks, **options)
        assert (again.q_cl, again.eps_col, again.in_cage) == (
            p.certificate.q_cl, p.certificate.eps_col, True)
        assert p.certificate.cells_per_radius == options["cells_per_radius"]
        assert len(p.tool_kinds) in (3, 4) and p.tool_poses.shape == (len(p.tool_kinds), 3)
    best = result.best.certificate
    assert all((best.q_cl, -best.margin) <= (p.certificate.q_cl, -p.certificate.margin)
               for p in result.proposals)
    stats = result.stats
    assert stats.n_sampled == 400 and stats.n_screened == stats.n_candidates
    assert stats.n_verified <= (SMALL.n_verify + SMALL.n_verify_formed + SMALL.n_verify_enclosed
                                + SMALL.refine_verify)
    assert stats.n_label_calls == (stats.n_screened + stats.n_verified
                                   + stats.n_robustness_labels)
    assert {p.provenance.kind for p in result.proposals} <= {"sampled", "transferred", "refined",
                                                             "formed", "enclosed"}


def test_same_seed_same_proposals_whatever_the_threads(shipped):
    store, objects, source = shipped
    rec = objects[3]

    def run(seed: int, threads: int):
        return plan_cages(rec.disks, tool_kinds=store.tool_kinds, known=source, a_e=rec.a_e,
                          budget=SMALL, seed=seed, n_threads=threads).to_dict()

    def strip(result: dict) -> dict:
        result.pop("stats")
        return result

    one, two = run(5, 1), run(5, 2)
    assert one["stats"]["n_label_calls"] == two["stats"]["n_label_calls"]
    assert strip(one) == strip(two)
    assert strip(run(6, 2))["proposals"] != one["proposals"]


def test_robustness_of_a_wide_complete_cage_is_total():
    """A disk of radius 2 in a closed ring of 24 tool disks (ring radius 9, gaps 0.35 wide):
    a complete cage with clearance ~4, far above the perturbation (±1 unit, ±5°) plus the
    labeller's tolerance."""
    obj = np.array([[0.0, 0.0, 2.0]])
    tools = ring_of_tools(9.0, 24, 1.0)
    with ThreadedLabeller(obj, n_threads=2) as labeller:
        base = labeller.labels([tools])[0]
        assert base.complete_cage and base.eps_col > 5.0
        poses = object_poses(8, 1.0, np.radians(5.0), np.random.default_rng(0))
        figure = robustness(labeller, tools, poses, 1.0, np.radians(5.0))
    assert (figure.n_poses, figure.n_in_cage, figure.n_collision) == (8, 8, 0)
    assert figure.fraction_in_cage == 1.0 and figure.worst_q_cl == 0.0


def test_robustness_counts_collisions_apart():
    """The same ring, shifted so the object touches a tool under every perturbation."""
    obj = np.array([[0.0, 0.0, 2.0]])
    tools = ring_of_tools(9.0, 24, 1.0)
    tools[:, 0] -= 7.5  # the right-hand tool disk (centre x = 1.5) overlaps the object
    with ThreadedLabeller(obj, n_threads=1) as labeller:
        poses = object_poses(8, 1.0, np.radians(5.0), np.random.default_rng(0))
        figure = robustness(labeller, tools, poses, 1.0, np.radians(5.0))
    assert figure.n_collision == 8 and figure.n_in_cage == 0 and figure.worst_q_cl is None
    assert figure.fraction_in_cage == 0.0  # a pose in collision is a failure


def test_no_cage_is_an_answer_not_an_error():
    """One disk tool cannot cage a convex object."""
    obj = np.array([[0.0, 0.0, 8.0]])
    result = plan_cages(obj, tool_kinds=[DISK_TOOL], n_tools=(1,), budget=SMALL, seed=0)
    assert result.proposals == [] and result.best is None
    assert result.reason and "cage" in result.reason
    assert result.stats.extra_sample_rounds == SMALL.extra_sample_rounds  # it kept looking
    assert result.stats.n_sampled == (1 + SMALL.extra_sample_rounds) * SMALL.n_samples
    assert all(not u.to_dict()["verified"] for u in result.unverified)


def test_time_limit_and_label_cap_stop_and_say_so(shipped):
    store, objects, _ = shipped
    rec = objects[1]
    hurried = plan_cages(rec.disks, tool_kinds=store.tool_kinds, budget=SMALL, seed=0,
                         time_limit_s=0.0)
    assert hurried.stats.stopped_by == "time_limit"
    capped = plan_cages(rec.disks, tool_kinds=store.tool_kinds, seed=0,
                        budget=PlanBudget(n_samples=400, max_label_calls=150))
    stats = capped.stats
    assert stats.stopped_by == "label_cap"
    assert stats.n_label_calls - stats.n_robustness_labels <= 150
    # the first screen keeps n_verify + n_verify_formed + n_verify_enclosed labels of the cap
    # for verification
    assert 150 - 40 <= stats.n_screened <= 150 - stats.n_verified
    assert 0 < stats.n_verified <= 40


@pytest.mark.parametrize(("field", "value"), [("n_samples", -1), ("n_verify", 0),
                                               ("refine_shift", 0.0), ("max_label_calls", 1.5),
                                               ("finer_grids", (1.5, 1.0))])
def test_bad_budget_is_named(field, value):
    with pytest.raises(ValueError, match=field):
        PlanBudget(**{field: value})


def test_bad_arguments_are_named():
    obj = c_shape()
    with pytest.raises(ValueError, match="screen"):
        plan_cages(obj, screen="magic")
    with pytest.raises(ValueError, match="needs a pipeline"):
        plan_cages(obj, screen="networks")
    with pytest.raises(ValueError, match="n_tools"):
        plan_cages(obj, n_tools=(5,))
    with pytest.raises(ValueError, match="not leave room"):
        plan_cages(np.array([[0.0, 0.0, 30.0]]))


def test_candidates_respect_the_samplers_rules():
    kinds = default_tool_kinds()
    obj = c_shape()
    configs = sample_configurations(obj, 50, mode="band", kinds=kinds,
                                    rng=np.random.default_rng(0))
    assert valid_configurations(obj, kinds, configs).all()
    poses = configs.poses.copy()
    poses[0, 0, :2] = obj[5, :2]  # into the object
    poses[1, 1, :2] = poses[1, 0, :2]  # onto another tool
    poses[2, 0, :2] = (31.5, 0.0)  # past the workspace border
    moved = Configurations(configs.kind_ids, poses)
    assert list(valid_configurations(obj, kinds, moved)[:4]) == [False, False, False, True]


def test_query_files_are_normalised_and_keep_their_frame(tmp_path: Path):
    square_with_notch = np.array([[0, 0], [40, 0], [40, 40], [25, 40], [25, 15], [15, 15],
                                  [15, 40], [0, 40]], dtype=float) + 100
    (tmp_path / "poly.json").write_text(json.dumps({"polygon": square_with_notch.tolist()}))
    np.save(tmp_path / "poly.npy", square_with_notch)
    disks = np.array([[10.0, 10.0, 3.0], [14.0, 10.0, 3.0]])
    np.save(tmp_path / "disks.npy", disks)
    for name in ("poly.json", "poly.npy"):
        q = read_query(tmp_path / name)
        assert q.kind == "polygon" and 0 <= q.a_e < 0.06
        radius = np.max(np.hypot(q.disks[:, 0], q.disks[:, 1]) + q.disks[:, 2])
        assert radius == pytest.approx(DEFAULT_CIRCUMRADIUS, abs=0.3)
        assert q.scale == pytest.approx(DEFAULT_CIRCUMRADIUS / np.hypot(20, 20 + 2.5), rel=0.05)
    q = read_query(tmp_path / "disks.npy")
    assert q.input_origin == pytest.approx((12.0, 10.0))
    assert q.scale == pytest.approx(DEFAULT_CIRCUMRADIUS / 5.0)
    expected = np.column_stack([disks[:, :2] - (12, 10), disks[:, 2]]) * q.scale
    np.testing.assert_allclose(q.disks, expected, atol=1e-9)
    kept = read_query(tmp_path / "disks.npy", keep_units=True)
    np.testing.assert_array_equal(kept.disks, disks)
    assert kept.scale == 1.0


@pytest.mark.parametrize(("content", "message"), [
    ({"nothing": 1}, "exactly one of the keys"),
    ({"polygon": [[0, 0], [1, 1], [1, 0], [0, 1]]}, "not a valid polygon"),
    ({"disks": [[0, 0, 1], [10, 0, 1]]}, "separate components"),
    ({"disks": [[0, 0, -1]]}, "radius"),
])
def test_bad_query_files_are_refused_by_name(tmp_path: Path, content, message):
    path = tmp_path / "query.json"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match=message):
        read_query(path)


def test_bad_npy_shape_and_unknown_suffix(tmp_path: Path):
    np.save(tmp_path / "q.npy", np.zeros((4, 5)))
    with pytest.raises(ValueError, match=r"shape \(4, 5\)"):
        read_query(tmp_path / "q.npy")
    (tmp_path / "q.txt").write_text("1 2 3")
    with pytest.raises(ValueError, match="unknown type"):
        read_query(tmp_path / "q.txt")
    with pytest.raises(ValueError, match="does not exist"):
        read_query(tmp_path / "missing.png")


def test_radial_moves_step_straight_away_from_and_towards_the_object():
    from cagelearn.geometry import clearance
    from cagelearn.planning.candidates import radial_moves

    kinds = default_tool_kinds()
    obj = np.array([[0.0, 0.0, 3.0]])
    ids = np.array([[0, 2, -1, -1]], dtype=np.int8)
    poses = np.zeros((1, 4, 3), np.float32)
    poses[0, 0] = (6.0, 0.0, 0.0)  # a disk tool right of the object
    poses[0, 1] = (0.0, -8.0, 0.0)  # a long bar below it, lying along x
    parent = Configurations(ids, poses)
    children = radial_moves(parent, obj, kinds, 0.5)
    assert len(children) == 4  # 2 tools x (away, towards)
    np.testing.assert_allclose(children.poses[0, 0], (6.5, 0.0, 0.0), atol=1e-6)
    np.testing.assert_allclose(children.poses[1, 0], (5.5, 0.0, 0.0), atol=1e-6)
    np.testing.assert_allclose(children.poses[2, 1], (0.0, -8.5, 0.0), atol=1e-6)
    base = clearance(obj, parent.tool_disks(0, kinds))
    assert clearance(obj, children.tool_disks(0, kinds)) == pytest.approx(base + 0.5)
    assert clearance(obj, children.tool_disks(1, kinds)) == pytest.approx(base - 0.5)


def one_open_gate() -> tuple[np.ndarray, Configurations]:
    """Known answer: a disk object (radius 5) and four disk tools 8.5 units from its centre at
    0, 135, 180 and 270 degrees. Three gaps are narrower than the object; the one between the
    0 and 135 degree tools is 15.71 - 4 = 11.71 units wide, so the object escapes there with a
    clearance of (11.71 - 10) / 2 = 0.85, below its collision offset 8.5 - 2 - 5 = 1.5: a
    partial cage with one open gate."""
    angles = np.radians([0.0, 135.0, 180.0, 270.0])
    poses = np.zeros((1, 4, 3), np.float32)
    poses[0, :, 0], poses[0, :, 1] = 8.5 * np.cos(angles), 8.5 * np.sin(angles)
    return np.array([[0.0, 0.0, 5.0]]), Configurations(np.zeros((1, 4), np.int8), poses)


def test_gate_moves_narrow_each_gate_by_the_shrink_and_close_the_open_one():
    from cagelearn.planning.candidates import gate_moves

    kinds = default_tool_kinds()
    obj, parent = one_open_gate()
    before = label(obj, parent.tool_disks(0, kinds))
    assert before.in_cage and not before.complete_cage and before.q_cl > 0.5
    shrink = 2 * before.q_cl + 0.3
    children = gate_moves(parent, np.zeros(2), kinds, [shrink])
    assert len(children) == 4 * 3  # 4 gates round the ring x (both move, one, the other)
    xy = parent.poses[0, :, :2].astype(np.float64)
    ring = [(3, 0), (0, 1), (1, 2), (2, 3)]  # adjacent pairs by angle: 270, 0, 135, 180
    for k in range(len(children)):
        moved = children.poses[k, :, :2].astype(np.float64)
        a, b = ring[k // 3]
        assert np.hypot(*(moved[a] - moved[b])) == pytest.approx(
            np.hypot(*(xy[a] - xy[b])) - shrink, abs=1e-5)
        others = [s for s in range(4) if s not in (a, b)]
        np.testing.assert_array_equal(moved[others], xy[others])
    closed = label(obj, children.tool_disks(3, kinds))  # the 0-135 gate, both tools moved
    assert closed.complete_cage and closed.in_cage and closed.q_cl == 0.0


@pytest.mark.parametrize("robust", [False, True], ids=["by_quality", "robust"])
def test_gate_closing_makes_complete_cages_of_partial_ones(robust):
    """The planner started from the one-gate partial cage alone (no samples, formations or
    transfers) finds no complete cage without gate closing and one with it; in the robust mode
    (the default ranking) the complete cage is measured under the perturbed poses too."""
    from cagelearn.planning import planner

    obj, parent = one_open_gate()
    budget = {"n_samples": 0, "n_formations": 0, "transfer_objects": 0, "refine_rounds": 0}
    poses = object_poses(8, 1.0, np.radians(5.0), np.random.default_rng(0)) if robust else None
    pose_args = (poses, 1.0, np.radians(5.0)) if robust else ()
    found = {}
    for rounds in (0, 1):
        search = planner._Search(obj, default_tool_kinds(), PlanBudget(gate_rounds=rounds,
                                                                      **budget),
                                 {}, "coarse", None, 1, None)
        try:
            start = [int(i) for i in search.add(parent, [planner.Provenance("sampled")])]
            search.score(np.asarray(start), reserve=1)
            search.verify(start)
            if robust:
                search.measure(start, *pose_args)
            search.close_gates(*pose_args)
            found[rounds] = [(search.certificates[i], search.figures.get(i))
                             for i in search.caged()]
        finally:
            search.close()
        assert search.stats.gate_rounds == rounds
    assert not any(c.complete_cage for c, _ in found[0])
    complete = [(c, f) for c, f in found[1] if c.complete_cage and c.in_cage]
    assert complete
    if robust:
        assert all(f is not None and f.n_poses == 8 for _, f in complete)


def test_network_screen_chooses_what_is_verified_and_predictions_are_attached(
        shipped, tiny_checkpoints):
    from cagelearn.pipeline import CagePipeline

    store, objects, source = shipped
    rec = objects[0]
    pipeline = CagePipeline.from_checkpoints(tiny_checkpoints["mask"],
                                             tiny_checkpoints["clearance"])
    result = plan_cages(rec.disks, tool_kinds=store.tool_kinds, known=source, a_e=rec.a_e,
                        budget=SMALL, seed=0, pipeline=pipeline, screen="networks")
    stats = result.stats
    assert result.screen == "networks" and result.resolution["screen_cells_per_radius"] is None
    assert stats.n_network_scored >= stats.n_candidates == stats.n_screened
    assert stats.n_label_calls == stats.n_verified + stats.n_robustness_labels  # no coarse labels
    for p in result.proposals:  # still verified by the labeller, with the networks' guess
        assert p.certificate.in_cage and 0.0 <= p.network.p_cage <= 1.0
        assert label(rec.disks, p.tool_disks).q_cl == p.certificate.q_cl


def thin_bar(length: float = 22.0, width: float = 2.0, knob: float = 1.6) -> np.ndarray:
    """A rod of overlapping disks along x (aspect ratio ~7) with a round knob at each end."""
    xs = np.linspace(-length / 2, length / 2, 45)
    rod = np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, width / 2)])
    return np.vstack([rod, [[-length / 2, 0.0, knob], [length / 2, 0.0, knob]]])


def test_formations_put_tools_at_the_ends_and_concavities():
    from cagelearn.planning.formations import features, formations

    bar = thin_bar()
    feats = features(bar)
    ends = np.abs(feats.points[:, 0]) >= 0.8 * np.abs(feats.points[:, 0]).max()
    assert feats.n_end == ends.sum() and ends[feats.points[:, 0] > 0].any()
    assert ends[feats.points[:, 0] < 0].any()
    assert feats.weights[ends].min() > feats.weights[~ends].max()  # ends drawn first
    assert features(c_shape()).n_concave > 0  # the inside of the C
    kinds = default_tool_kinds()
    configs = formations(bar, kinds, 200, np.random.default_rng(0), max_gap=1.5)
    valid = configs.subset(np.flatnonzero(valid_configurations(bar, kinds, configs)))
    assert len(valid) > 20
    for k in range(len(valid)):  # every tool hugs the bar
        tools = valid.tool_disks(k, kinds)
        gaps = (np.hypot(tools[:, None, 0] - bar[None, :, 0], tools[:, None, 1] - bar[None, :, 1])
                - tools[:, None, 2] - bar[None, :, 2]).min(axis=1)
        per_tool = [gaps[s].min() for s in np.split(np.arange(len(tools)), np.cumsum(
            [kinds[i].n_disks for i in valid.kind_ids[k] if i >= 0])[:-1])]
        assert min(per_tool) > 0.0 and max(per_tool) < 3.0  # the band reaches 14 units


def test_enclosures_box_the_bar_in_at_their_gaps():
    """Along x, the bar's extent ends at the knobs (x = ±12.6, |y| <= 1.6); an end tool across
    the axis at gap g touches a knob's tip at clearance g, and a side tool (long bar, its disks
    within |x| <= 7.2, over the rod of radius 1) at gap g' has clearance g' + 0.6 (up to 0.005,
    where its disks fall between the rod's): every enclosure's collision offset is
    min(g, g' + 0.6)."""
    from cagelearn.planning.formations import ENCLOSURE_GAPS, enclosures

    bar, kinds = thin_bar(), default_tool_kinds()
    configs = enclosures(bar, kinds)
    per_gaps = len(kinds) * 3  # end kinds x (centred, shifted, staggered)
    assert len(configs) == len(ENCLOSURE_GAPS) ** 2 * per_gaps
    assert np.all(configs.n_tools == 4) and len(enclosures(bar, kinds, n_tools=(3,))) == 0
    for k in range(len(configs)):
        end_gap = ENCLOSURE_GAPS[k // (len(ENCLOSURE_GAPS) * per_gaps)]
        side_gap = ENCLOSURE_GAPS[k // per_gaps % len(ENCLOSURE_GAPS)]
        offset = clearance(bar, configs.tool_disks(k, kinds))
        assert min(end_gap, side_gap + 0.6) - 1e-5 <= offset <= min(end_gap, side_gap + 0.6) + 5e-3


def test_enclosures_turn_and_move_with_the_object():
    from cagelearn.geometry import rotation_matrix
    from cagelearn.planning.formations import enclosures

    bar, kinds = thin_bar(), default_tool_kinds()
    bar = np.vstack([bar, [[-11.0, 2.0, 1.5]]])  # a hook at one end: the axis has a side
    turn, shift = np.radians(37.0), np.array([3.0, -2.0])
    moved = bar.copy()
    moved[:, :2] = bar[:, :2] @ rotation_matrix(turn).T + shift
    here, there = enclosures(bar, kinds), enclosures(moved, kinds)
    assert len(here) == len(there)

    def as_set(disks: np.ndarray) -> np.ndarray:  # a bar's disks in either order
        return disks[np.lexsort(np.round(disks.T, 3))]

    for k in range(len(here)):
        expected = here.tool_disks(k, kinds)
        expected[:, :2] = expected[:, :2] @ rotation_matrix(turn).T + shift
        np.testing.assert_allclose(as_set(there.tool_disks(k, kinds)), as_set(expected),
                                   atol=1e-4)


def test_a_long_thin_bar_gets_a_verified_robust_cage_that_label_rechecks():
    """By default an enclosure cages the bar under every perturbed pose; without enclosures
    the best cage survives fewer of them."""
    bar = thin_bar()
    result = plan_cages(bar, seed=0, n_proposals=3)
    best = result.best
    assert best is not None, result.reason
    again = label(bar, best.tool_disks, cells_per_radius=best.certificate.cells_per_radius,
                  n_theta=best.certificate.n_theta)
    assert again.in_cage and best.certificate.in_cage and not again.collision
    assert again.q_cl == best.certificate.q_cl and again.eps_col == best.certificate.eps_col
    assert best.provenance.kind == "enclosed" and result.stats.n_enclosed > 0
    assert best.robustness.fraction_in_cage == 1.0
    without = plan_cages(bar, seed=0, n_proposals=3, budget=PlanBudget(n_verify_enclosed=0))
    assert without.stats.n_enclosed == 0
    assert without.best.robustness.fraction_in_cage < 1.0


def test_rescue_rounds_refine_near_misses_when_no_cage_is_verified():
    """A sampling budget too small to verify a cage of the bar: without rescue rounds the plan
    ends with none; with them, refining the near misses finds one."""
    common = {"n_samples": 120, "n_formations": 0, "n_verify_enclosed": 0, "transfer_objects": 0,
              "n_verify": 4, "extra_sample_rounds": 0, "refine_rounds": 1}
    bar = thin_bar()
    without = plan_cages(bar, seed=1, budget=PlanBudget(rescue_rounds=0, **common),
                         robustness_poses=0)
    assert without.best is None and without.stats.rescue_rounds == 0
    rescued = plan_cages(bar, seed=1, budget=PlanBudget(**common), robustness_poses=0)
    assert rescued.stats.rescue_rounds >= 1 and rescued.best is not None, rescued.reason
    assert rescued.best.provenance.kind == "refined" and rescued.best.certificate.in_cage
    assert label(bar, rescued.best.tool_disks).q_cl == rescued.best.certificate.q_cl


def test_the_default_top1_is_at_least_as_robust_as_quality_order(shipped):
    store, objects, source = shipped
    rec = objects[2]
    common = {"tool_kinds": store.tool_kinds, "known": source, "a_e": rec.a_e,
              "budget": SMALL, "seed": 0}
    default = plan_cages(rec.disks, **common)
    quality = plan_cages(rec.disks, rank_by="quality", **common)
    assert default.ranked_by == "robust" and quality.ranked_by == "quality"
    assert default.best.robustness.fraction_in_cage >= quality.best.robustness.fraction_in_cage
    assert default.best.certificate.in_cage
    q = [p.certificate.q_cl for p in quality.proposals]
    assert q == sorted(q)  # quality keeps today's order


def test_robust_proposals_keep_the_best_complete_cages_in_their_order():
    from types import SimpleNamespace

    from cagelearn.planning.planner import COMPLETE_SLOTS, _with_complete_cages

    complete = {2, 7, 8, 9, 11}  # candidates whose certificate is a complete cage
    search = SimpleNamespace(certificates={
        i: SimpleNamespace(complete_cage=i in complete) for i in range(12)})
    ranked = list(range(12))  # robust order
    chosen = _with_complete_cages(search, ranked, 5)
    # the first 5, with the last partial ones giving way to the best complete cages
    assert chosen == [0, 1, 2, 7, 8] and COMPLETE_SLOTS == 3
    assert _with_complete_cages(search, ranked, 12) == ranked  # all fit
    assert _with_complete_cages(search, [7, 8, 9, 11, 2], 2) == [7, 8]  # only complete: kept


def test_a_finer_grid_proves_a_thin_near_miss_caged_and_label_rechecks_it():
    """The comb's near misses fall short of C_cage by less than the default grid's error bound;
    without finer grids the plan ends with none, with them a finer grid proves a cage (no
    enclosures, which cage the comb on the default grid)."""
    comb = read_query(Path("data/thin_parts/comb.json"), keep_units=True)
    without = plan_cages(comb.disks, a_e=comb.a_e, seed=0, robustness_poses=0,
                         budget=PlanBudget(finer_grids=(), n_verify_enclosed=0))
    assert without.best is None and without.stats.finer_grids == 0
    found = plan_cages(comb.disks, a_e=comb.a_e, seed=0, robustness_poses=0,
                       budget=PlanBudget(n_verify_enclosed=0))
    best = found.best
    assert best is not None and found.stats.finer_grids >= 1, found.reason
    cert = best.certificate
    assert cert.cells_per_radius == 48.0 == found.resolution["cells_per_radius"]
    again = label(comb.disks, best.tool_disks, cells_per_radius=cert.cells_per_radius,
                  n_theta=cert.n_theta)
    assert again.in_cage and again.q_cl == cert.q_cl and again.tolerance == cert.tolerance
