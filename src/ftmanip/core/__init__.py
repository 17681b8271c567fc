"""Base pieces that know no domain: files and atomic writes, checks of numbers, interrupts,
optional dependencies, where the checkout or workspace is, result tables and CSV files, progress
lines, the dependency order, element names and result columns."""
