"""Benchmarks: each prints its numbers; run with `make bench`."""
