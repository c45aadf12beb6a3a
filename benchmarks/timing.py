"""Timing helpers of the benchmarks (they live in :mod:`cagelearn.evaluation.timing`)."""

from cagelearn.evaluation.timing import median_seconds

__all__ = ["median_seconds"]
