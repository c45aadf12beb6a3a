"""The cage studio: a local web page to load an object, plan cages and play with them.

``python -m cagelearn.studio`` (or ``cagelearn-studio``) serves it on 127.0.0.1 (docs/studio.md).
The server (:mod:`.app`) is a thin layer over the library: objects are read by
:mod:`cagelearn.planning.inputs`, planned by :func:`cagelearn.planning.plan_cages`, labelled by
the grid labeller and scored by :class:`cagelearn.pipeline.CagePipeline`; each browser tab has
its own session (:mod:`.sessions`), and every file it writes lies in the run's folder under
``outputs/``.
"""
