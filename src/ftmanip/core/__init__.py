"""The base layer: what every layer needs and that knows no domain (files and atomic writes, checks
of numbers, interrupts, optional dependencies, where the checkout is, result tables, progress
lines, the dependency order, element names).  Imports nothing of ftmanip."""
