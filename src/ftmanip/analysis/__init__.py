"""Working on results: metrics, studies, robustness sweeps, tuning, sensitivity, comparison, plots,
the generated reports and the other masters (fmpy, libcosim, Ecos)."""
