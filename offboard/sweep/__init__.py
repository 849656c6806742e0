"""`offboard sweep`: robustness maps of the controllers over scenarios, flown offline on Dask.

spec (config/sweep/*.yaml -> flights), runner (Dask workers, flights.csv), table (summary.json,
divergence table), plots (heat maps), cli (the command)."""
