"""The ftmanip co-simulation master: system loader, FMU adapters, stepping algorithm and recorders."""

from ftmanip.master.adapters import FMUError
from ftmanip.master.algorithm import ALGORITHMS, GAUSS_SEIDEL, JACOBI, FixedStepAlgorithm, dependency_order
from ftmanip.master.overrides import Override, parse_set, read_set_file
from ftmanip.master.run import RunStopped, default_ssp, describe, simulate
from ftmanip.master.system import SystemError_, load_ssp

__all__ = ["ALGORITHMS", "GAUSS_SEIDEL", "JACOBI", "FixedStepAlgorithm", "FMUError", "dependency_order",
           "RunStopped", "default_ssp", "describe", "simulate", "Override", "parse_set", "read_set_file", "SystemError_", "load_ssp"]
