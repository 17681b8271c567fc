"""The analysis: metrics, studies, sweeps on Dask, tuning, sensitivity, comparison, the generated
reports, plots and the other masters.  May import every layer but the CLI."""
