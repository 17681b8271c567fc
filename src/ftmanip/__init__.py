"""ftmanip: finite-time trajectory tracking of a rigid 3-DOF P-R-R manipulator.

Z. Chen, X. Yang, X. Zhang, P. X. Liu, "Finite-time trajectory tracking control for rigid
3-DOF manipulators with disturbances", IEEE Access 6, 2018, doi:10.1109/ACCESS.2018.2859435.
Equation numbers in docstrings are the paper's.
"""

__version__ = "0.1.0"

# The layer folders, lowest first: a module may import its own layer and the layers below it
# (benchmarks/bench_layering.py checks it; the README's layout section is generated from it).
LAYERS = ("core", "models", "fmi", "native", "master", "systems", "build", "analysis", "cli")
