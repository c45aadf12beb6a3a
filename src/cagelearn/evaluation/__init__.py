"""The evaluation tasks of ``python eval.py task=NAME`` (see docs/evaluation.md).

Each task is a small class built from its config (``conf/eval/task/NAME.yaml``, plain
arguments) with one method, ``run(context) -> dict``: it writes its figures and tables into
``context.out_dir`` and returns the results that ``eval.py`` saves as ``results.json``.
"""
