"""Experiments: one episode, sweeps (local or Dask), the results store, and reports."""
