"""Benchmarks of shipcolav: run them all with ``python -m benchmarks`` (see benchmarks/README)."""
