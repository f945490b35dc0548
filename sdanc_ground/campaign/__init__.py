"""Campaigns: Monte Carlo, sweeps and batch replay on Dask distributed (the only user of dask)."""
