"""Benchmarks of crb_stability: run ``python -m bench.run_all`` (``make bench``)."""
