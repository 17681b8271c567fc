"""The ftmanip co-simulation master: system loader, FMU adapters, stepping algorithm and recorders."""

from .adapters import FMUError
from .algorithm import ALGORITHMS, GAUSS_SEIDEL, JACOBI, FixedStepAlgorithm, dependency_order
from .overrides import Override, parse_set, read_set_file
from .run import RunStopped, default_ssp, describe, simulate
from .system import SystemError_, load_ssp

__all__ = ["ALGORITHMS", "GAUSS_SEIDEL", "JACOBI", "FixedStepAlgorithm", "FMUError", "dependency_order",
           "RunStopped", "default_ssp", "describe", "simulate", "Override", "parse_set", "read_set_file", "SystemError_", "load_ssp"]
