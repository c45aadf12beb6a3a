"""Config keys added to ``conf/`` after runs were archived, with the value that reproduces those
runs: a run recorded without such a key is the same config as one that sets it to that value
(``train.py``'s resume check, :mod:`cagelearn.report.seeds`' grouping of runs)."""

from __future__ import annotations

from typing import Any

ADDED_KEYS: dict[str, Any] = {
    "init_from": None,
    "model.lr_schedule": "constant",
    "model.symmetry_views": 1,
}
"""Flattened key (``a.b``) -> the value every run recorded before the key existed had."""


def with_added_keys(flat: dict[str, Any]) -> dict[str, Any]:
    """A flattened config (``{"a.b": value}``) with each missing :data:`ADDED_KEYS` entry set
    to its value (for comparing configs only: applied to both sides, a key that does not apply
    to a config, e.g. the VAE's, changes no comparison)."""
    return {**ADDED_KEYS, **flat}
