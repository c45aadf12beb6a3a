"""Bootstrap over query objects for Table 2: known samples, seeding, paired differences, the
per-query ratios behind summarize() and the written tables."""

import csv
import math

import numpy as np
import pytest

from cagelearn.acquisition.bootstrap import (
    Interval,
    bootstrap_ratio,
    paired_difference,
    paired_table,
    ratio,
    resample_indices,
    table_intervals,
)
from cagelearn.acquisition.scoring import RATIO_COLUMNS, QueryScores, per_query, summarize
from cagelearn.acquisition.tables import (
    PARTIAL_NOTE,
    read_per_query,
    write_paired,
    write_per_query,
    write_table2,
)
from cagelearn.acquisition.transfer import CageOutcome


def test_a_constant_sample_has_a_zero_width_interval_at_the_constant():
    values = np.full(40, 0.7)
    iv = bootstrap_ratio(values, None, resample_indices(40, seed=3))
    assert iv.low == iv.high == pytest.approx(0.7, abs=1e-12)
    assert iv.value == pytest.approx(0.7, abs=1e-12) and iv.undefined == 0
    assert iv.n_resamples == 2000 and iv.resolved  # excludes 0


def test_bernoulli_interval_covers_p_with_the_normal_width():
    n, p = 4000, 0.3
    sample = (np.random.default_rng(11).random(n) < p).astype(float)
    iv = bootstrap_ratio(sample, None, resample_indices(n, seed=0))
    assert iv.low < p < iv.high
    assert iv.value == pytest.approx(sample.mean())
    expected = 2 * 1.96 * math.sqrt(p * (1 - p) / n)
    assert iv.high - iv.low == pytest.approx(expected, rel=0.1)


def test_same_seed_same_interval_and_another_seed_differs():
    sample = np.random.default_rng(5).exponential(size=25)
    first = bootstrap_ratio(sample, None, resample_indices(25, seed=[7, 1]))
    again = bootstrap_ratio(sample, None, resample_indices(25, seed=[7, 1]))
    other = bootstrap_ratio(sample, None, resample_indices(25, seed=[8, 1]))
    assert first == again and (other.low, other.high) != (first.low, first.high)


def test_global_rng_is_untouched():
    before = np.random.get_state()[1].copy()  # noqa: NPY002 (the legacy global state)
    resample_indices(10, seed=0, n_resamples=50)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002


def test_ratio_pools_sums_and_undefined_resamples_are_left_out():
    num = np.array([2.0, 0.0, 0.0])
    den = np.array([1.0, 0.0, 0.0])  # only the first query has a value to average
    assert ratio(num, den) == 2.0 and math.isnan(ratio(np.zeros(2), np.zeros(2)))
    indices = resample_indices(3, seed=0, n_resamples=500)
    iv = bootstrap_ratio(num, den, indices)
    missing = int((indices != 0).all(axis=1).sum())  # resamples without query 0
    assert iv.undefined == missing > 0 and iv.low == iv.high == 2.0


def test_paired_differences_of_identical_rows_are_exactly_zero():
    rng = np.random.default_rng(2)
    num, den = rng.random(30), rng.integers(1, 5, 30).astype(float)
    iv = paired_difference((num, den), (num.copy(), den.copy()), resample_indices(30, seed=0))
    assert iv.value == 0.0 and iv.low == 0.0 and iv.high == 0.0 and not iv.resolved


def test_paired_difference_resolves_a_consistent_shift_unpaired_noise_would_hide():
    rng = np.random.default_rng(4)
    base = rng.normal(0, 5, 40)  # large spread across queries, shared by both rows
    a, b = base + 0.5 + rng.normal(0, 0.1, 40), base
    indices = resample_indices(40, seed=1)
    diff = paired_difference((a, None), (b, None), indices)
    assert diff.resolved and diff.low > 0 and diff.value == pytest.approx(ratio(a) - ratio(b))
    row_a, row_b = bootstrap_ratio(a, None, indices), bootstrap_ratio(b, None, indices)
    assert row_a.low < row_b.high  # each row's own interval overlaps the other's


def _scores(rng: np.random.Generator, n: int, cf: bool = True) -> list[QueryScores]:
    out = []
    for _ in range(n):
        k = int(rng.integers(1, 26))
        q = rng.exponential(1, k)
        q[rng.random(k) < 0.2] = np.nan  # not proposed (planner padding)
        in_cage = (rng.random(k) < 0.4) & np.isfinite(q)
        top25 = CageOutcome(in_cage, rng.random(k) < 0.2, q, rng.random(k))
        frac = float(rng.random()) if cf else float("nan")
        out.append(QueryScores(frac, frac, top25.take(slice(0, 1)), top25, None))
    return out


def test_per_query_ratios_are_the_summarized_row():
    rng = np.random.default_rng(9)
    for n in (1, 7, 30):
        scores = _scores(rng, n, cf=n != 7)
        row, per = summarize(scores), per_query(scores)
        assert set(per) == set(RATIO_COLUMNS)
        for key, (num, den) in per.items():
            assert num.shape == den.shape == (n,)
            assert ratio(num, den) == row[key] or (math.isnan(row[key])
                                                   and math.isnan(ratio(num, den)))
        top1 = np.array([s.top1.in_cage[0] for s in scores], float)
        assert row["cage_top1"] == pytest.approx(100 * top1.mean())


def test_written_tables_carry_intervals_and_paired_text(tmp_path):
    rng = np.random.default_rng(0)
    rows = {"vae": _scores(rng, 12), "hamming": _scores(rng, 12), "rerank": _scores(rng, 12,
                                                                                    cf=False)}
    per = {name: per_query(s) for name, s in rows.items()}
    indices = resample_indices(12, seed=0)
    intervals = table_intervals(per, indices)
    table = {name: summarize(s) for name, s in rows.items()}
    md, csv_path = write_table2(table, tmp_path / "t2", intervals, note="Cells: value [low, high].")
    text = md.read_text()
    iv = intervals["vae"]["cage_top1"]
    assert f"| {iv.value:.1f} [{iv.low:.1f}, {iv.high:.1f}] |" in text
    assert "| rerank | — | — |" in text and "\nCells: value [low, high]." in text
    with csv_path.open() as f:
        header, *lines = list(csv.reader(f))
    assert header[:4] == ["method", "cf_top1", "cf_top1_low", "cf_top1_high"]
    assert "qcl_cage_top1_median" in header and "qcl_cage_top1_median_low" not in header
    assert len(lines) == 3 and float(lines[0][header.index("cage_top1_low")]) == iv.low

    pairs = paired_table(per, ["cage_top1", "qcl_top1"], indices)
    assert [(p.a, p.b) for p in pairs[::2]] == [("vae", "hamming"), ("vae", "rerank"),
                                                ("hamming", "rerank")]
    first = pairs[0].as_dict(1)
    assert first["difference"] == pytest.approx(table["vae"]["cage_top1"]
                                                - table["hamming"]["cage_top1"])
    assert first["text"].endswith("resolved") and first["resolved"] == pairs[0].difference.resolved
    md, _ = write_paired(pairs, tmp_path / "paired")
    assert "| vae − hamming |" in md.read_text() and pairs[1].text(2) in md.read_text()


def test_cells_that_left_out_resamples_are_marked(tmp_path):
    row = {"cage_top1": 50.0, "qcl_cage_top1": 1.5, "n_queries": 4}
    intervals = {"x": {"cage_top1": Interval(50.0, 25.0, 75.0, 0, 2000),
                       "qcl_cage_top1": Interval(1.5, 1.5, 1.5, 120, 2000)}}
    md, _ = write_table2({"x": row}, tmp_path / "t2", intervals, note="Cells: intervals.")
    text = md.read_text()
    assert "| 50.0 [25.0, 75.0] |" in text and "| 1.50 [1.50, 1.50]† |" in text
    assert text.rstrip().endswith(PARTIAL_NOTE)


def test_per_query_sums_round_trip_exactly(tmp_path):
    rng = np.random.default_rng(4)
    per = {"vae": per_query(_scores(rng, 5)), "rerank": per_query(_scores(rng, 5, cf=False))}
    ids = [f"q{i}" for i in range(5)]
    queries, back = read_per_query(write_per_query(per, ids, tmp_path / "per_query.csv"))
    assert queries == ids and list(back) == ["vae", "rerank"]
    for name, columns in per.items():
        assert list(back[name]) == list(columns) and set(columns) == set(RATIO_COLUMNS)
        for key, (num, den) in columns.items():
            np.testing.assert_array_equal(back[name][key][0], num)  # NaN where no cf
            np.testing.assert_array_equal(back[name][key][1], den)
