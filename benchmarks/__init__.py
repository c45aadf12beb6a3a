"""On-demand benchmarks (``python -m benchmarks.<name>``); never part of the test suite."""
