"""Benchmarks of omni-toolbox. Run all of them with ``python -m benchmarks``."""
