"""Benchmark scripts; each writes JSON results under benchmarks/results/."""
