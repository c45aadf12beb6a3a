"""Reports of ablation sweeps: ``python -m cagelearn.report outputs/multirun/<sweep>/<date>``.

Reads the ``metrics.json`` (and ``test_curves.json``) of every job of a Hydra multirun of
``train.py`` and writes a Markdown and a CSV table and a PNG figure, with the paper's numbers
beside ours (docs/sweeps.md).
"""
