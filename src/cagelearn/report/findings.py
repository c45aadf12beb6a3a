"""The comparisons a sweep tests, each against the paper's claim, with a verdict over seeds.

A :class:`Finding` sets two :class:`~cagelearn.report.seeds.SeedSummary` side by side (``a``
and ``b``), with the direction the paper reports (``expected``: ``"a < b"`` or ``"a > b"``) and
what the 95 % interval of ``a - b`` says (``observed``): the paired t interval of the per-seed
differences where the two share seeds, else the bounds of their own t intervals
(:func:`~cagelearn.report.differences.difference`; both are kept, :attr:`Finding.paired` and
:attr:`Finding.unpaired`). The verdict is :data:`HOLDS` where that interval excludes 0 in the
paper's direction, :data:`DOES_NOT_HOLD` where it excludes 0 the other way and
:data:`INCONCLUSIVE` where it holds 0 (or a side has one seed); an inconclusive finding still
bounds the effect (:meth:`Finding.bound`). :func:`best_of` tests a claim that one of several
values is the smallest (largest): it holds only where that value separates from every other.
Findings go to Markdown (:func:`markdown_lines`) and to JSON (:func:`write_findings`,
:func:`read_findings`) for pages that gather the verdicts of several sweeps.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cagelearn.report.differences import (
    Difference,
    difference,
    excluded_text,
    paired_difference,
    unpaired_difference,
)
from cagelearn.report.seeds import SeedSummary

HOLDS = "holds"
DOES_NOT_HOLD = "does not hold"
INCONCLUSIVE = "inconclusive"
DIRECTIONS = ("a < b", "a > b")
INTERVAL = ("95 % Student-t interval of a - b: of the per-seed differences where the two share "
            "seeds (paired), else the bounds of the two 95 % Student-t intervals of the means "
            "over seeds (unpaired)")
"""The interval every verdict rests on (written into the JSON)."""


@dataclass(frozen=True)
class Finding:
    """One comparison of a sweep.

    Attributes:
        sweep: the sweep's name (``cage_ratio`` ...).
        claim: the paper's claim in a few words, with where it is made (``"... (Sec. 7.1)"``).
        context: what the two values share (``"cage ratio 10%"``, ``"pc_band"``).
        metric: the metric compared (``"test/mse"``).
        a, b: what the two values are (``"multires"``, ``"singleres"``).
        a_value, b_value: the two values over seeds.
        expected: the paper's direction, ``"a < b"`` or ``"a > b"``.
        observed: ``difference(a_value, b_value).direction``: ``"a < b"``, ``"a > b"`` or
            ``"unresolved"``.
        verdict: :data:`HOLDS`, :data:`DOES_NOT_HOLD` or :data:`INCONCLUSIVE`.
        note: how the comparison was made, where it is not a plain pair.
    """

    sweep: str
    claim: str
    context: str
    metric: str
    a: str
    b: str
    a_value: SeedSummary
    b_value: SeedSummary
    expected: str
    observed: str
    verdict: str
    note: str = ""

    @property
    def paired(self) -> Difference | None:
        """``a - b`` paired by seed; None where the two share fewer than two seeds."""
        return paired_difference(self.a_value, self.b_value)

    @property
    def unpaired(self) -> Difference:
        """``a - b`` from the two intervals of the means."""
        return unpaired_difference(self.a_value, self.b_value)

    @property
    def difference(self) -> Difference:
        """The ``a - b`` the verdict rests on: :attr:`paired` where there is one."""
        return difference(self.a_value, self.b_value)

    def bound(self) -> str:
        """What an inconclusive finding excludes (``"no difference larger than X (..% of
        singleres)"``, the percentage of the value with the larger mean size); empty for a
        resolved one."""
        if self.verdict != INCONCLUSIVE:
            return ""
        d = self.difference
        larger = max((self.a, self.a_value.mean), (self.b, self.b_value.mean),
                     key=lambda item: abs(item[1]))
        return excluded_text(d.low, d.high, larger)

    def to_dict(self) -> dict[str, Any]:
        """The finding as JSON-ready data (NaN bounds of one-seed values as None), with its
        paired (None where there is none) and unpaired differences."""
        data = asdict(self)
        for key in ("a_value", "b_value"):
            data[key] = {k: None if isinstance(v, float) and math.isnan(v) else v
                         for k, v in data[key].items()}
        paired = self.paired
        data["paired"] = None if paired is None else paired.to_dict()
        data["unpaired"] = self.unpaired.to_dict()
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Finding:
        """The inverse of :meth:`to_dict`."""
        def summary(d: Mapping[str, Any]) -> SeedSummary:
            nan = {k: math.nan if d[k] is None else float(d[k]) for k in ("sd", "low", "high")}
            return SeedSummary(int(d["n"]), float(d["mean"]), nan["sd"], nan["low"],
                               nan["high"], tuple(d["seeds"]), tuple(d["values"]))
        fields = {k: v for k, v in data.items() if k not in ("paired", "unpaired")}
        fields.update(a_value=summary(data["a_value"]), b_value=summary(data["b_value"]))
        return cls(**fields)


def verdict(expected: str, observed: str) -> str:
    """:data:`HOLDS` if ``observed`` is ``expected``, :data:`DOES_NOT_HOLD` if it is the other
    direction, else :data:`INCONCLUSIVE`."""
    if expected not in DIRECTIONS:
        raise ValueError(f"expected must be one of {DIRECTIONS}, not {expected!r}")
    if observed == expected:
        return HOLDS
    return DOES_NOT_HOLD if observed in DIRECTIONS else INCONCLUSIVE


def compare(sweep: str, claim: str, context: str, metric: str, a: tuple[str, SeedSummary],
            b: tuple[str, SeedSummary], expected: str, note: str = "") -> Finding:
    """The finding of value ``a`` against ``b`` (``(label, summary)`` each)."""
    observed = difference(a[1], b[1]).direction
    return Finding(sweep, claim, context, metric, a[0], b[0], a[1], b[1], expected, observed,
                   verdict(expected, observed), note)


def best_of(sweep: str, claim: str, context: str, metric: str,
            values: Mapping[str, SeedSummary], claimed: str, expected: str) -> Finding | None:
    """The finding that ``values[claimed]`` is below (``expected="a < b"``) or above
    (``"a > b"``) every other value; None without ``claimed`` or without another value.

    It holds where ``claimed`` separates from every other value, does not hold where some
    other value separates from it the other way, and is inconclusive otherwise; ``b`` is the
    other value with the most extreme mean among those that decide the verdict. The note names
    the value with the most extreme mean of all and whether it separates from every other.
    """
    if claimed not in values or len(values) < 2:
        return None
    sign = 1.0 if expected == "a < b" else -1.0
    others = {k: v for k, v in values.items() if k != claimed}
    pairs = {k: verdict(expected, difference(values[claimed], v).direction)
             for k, v in others.items()}
    if DOES_NOT_HOLD in pairs.values():
        overall = DOES_NOT_HOLD
    else:
        overall = HOLDS if set(pairs.values()) == {HOLDS} else INCONCLUSIVE
    rival = min((k for k, v in pairs.items() if v == overall), key=lambda k: sign * others[k].mean)
    best = min(values, key=lambda k: sign * values[k].mean)
    separated = all(difference(values[best], v).direction == expected
                    for k, v in values.items() if k != best)
    note = (f"best by mean: {best}, {'' if separated else 'not '}separated from every other "
            f"value ({len(values)} values)")
    return compare(sweep, claim, context, metric, (claimed, values[claimed]),
                   (rival, values[rival]), expected, note)


def interval_text(value: SeedSummary) -> str:
    """``mean [low, high] (n=..)``, or ``mean (n=1)``."""
    if value.n < 2:
        return f"{value.mean:.4g} (n=1)"
    return f"{value.mean:.4g} [{value.low:.4g}, {value.high:.4g}] (n={value.n})"


def difference_text(finding: Finding, sep: str = "; ") -> str:
    """``"a − b paired +0.01 [..] (n=3); unpaired +0.01 [..] (n=3/3)"``: the paired difference
    first (the one the verdict rests on), ``"none (no two shared seeds)"`` without one."""
    paired = finding.paired
    return (f"a − b paired {'none (no two shared seeds)' if paired is None else paired.text()}"
            f"{sep}unpaired {finding.unpaired.text()}")


def markdown_lines(findings: Sequence[Finding]) -> list[str]:
    """A ``## Findings`` section: one row per finding (empty for none)."""
    if not findings:
        return []
    lines = ["## Findings", "",
             "Each row sets two values side by side: mean [95 % Student-t interval of the mean "
             "over seeds] (n seeds), and their difference a − b with its 95 % interval, paired "
             "by seed (the t interval of the per-seed differences) where the two share seeds and "
             "unpaired (the values the two intervals allow). The verdict rests on the paired "
             "interval where there is one: **holds** where it excludes 0 in the paper's "
             "direction, **does not hold** where it excludes 0 the other way, **inconclusive** "
             "where it holds 0 (or one seed); an inconclusive row states the smallest "
             "difference its interval excludes.", "",
             "| paper's claim | where | metric | a | b | a − b | paper | ours | verdict | note |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for f in findings:
        bound = f.bound()
        verdict_cell = f"**{f.verdict}**" + (f": {bound}" if bound else "")
        lines.append(f"| {f.claim} | {f.context} | {f.metric} | {f.a}: {interval_text(f.a_value)}"
                     f" | {f.b}: {interval_text(f.b_value)} | {difference_text(f, '<br>')} | "
                     f"{_named(f, f.expected)} | {_named(f, f.observed)} | {verdict_cell} | "
                     f"{f.note} |")
    return lines


def _named(finding: Finding, direction: str) -> str:
    """``"multires < singleres"`` of ``"a < b"``; ``"0 inside"`` of ``"unresolved"``."""
    if direction not in DIRECTIONS:
        return "0 inside"
    return f"{finding.a} {direction[2]} {finding.b}"


def write_findings(findings: Sequence[Finding], sweep: str, path: str | Path) -> Path:
    """Write ``{"sweep", "interval", "findings": [...]}`` as JSON to ``path``."""
    data = {"sweep": sweep, "interval": INTERVAL, "findings": [f.to_dict() for f in findings]}
    out = Path(path)
    out.write_text(json.dumps(data, indent=2) + "\n")
    return out


def read_findings(path: str | Path) -> list[Finding]:
    """The findings of a JSON file of :func:`write_findings`."""
    return [Finding.from_dict(d) for d in json.loads(Path(path).read_text())["findings"]]
