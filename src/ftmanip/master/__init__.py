"""Our co-simulation master on fmpy: the SSP loader, the FMU adapters (FMI 2.0 and 3.0), the
stepping algorithm (Gauss-Seidel, Jacobi, its C loop), overrides and recorders; it runs any FMU."""

from ftmanip.master.adapters import FMUError
from ftmanip.master.algorithm import ALGORITHMS, GAUSS_SEIDEL, JACOBI, FixedStepAlgorithm, dependency_order
from ftmanip.master.overrides import Override, parse_set, read_set_file
from ftmanip.master.run import RunStopped, default_ssp, describe, simulate
from ftmanip.master.system import SystemError_, load_ssp

__all__ = ["ALGORITHMS", "GAUSS_SEIDEL", "JACOBI", "FixedStepAlgorithm", "FMUError", "dependency_order",
           "RunStopped", "default_ssp", "describe", "simulate", "Override", "parse_set", "read_set_file", "SystemError_", "load_ssp"]
