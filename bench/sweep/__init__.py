"""Sweeps: families of independent lock-step simulated runs of one procedure (a grid over
config keys, random samples, seeds) run on Dask distributed, their results in one table."""
