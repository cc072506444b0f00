"""Experiments: sweep files expanded into runs, run on Dask, results in an SQLite store (sweep, store)."""
