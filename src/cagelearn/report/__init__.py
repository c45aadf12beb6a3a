"""Reports of ablation sweeps: ``python -m cagelearn.report outputs/multirun/<sweep>/<scale>``.

Reads the ``metrics.json`` (and ``test_curves.json``) of every job of a Hydra multirun of
``train.py`` and writes a Markdown table (one row per configuration, mean and 95 % t interval
over its seeds, the paper's numbers beside ours, the findings and their verdicts), a CSV (one
row per run), a PNG figure with error bars and the findings as JSON (docs/sweeps.md).
"""
