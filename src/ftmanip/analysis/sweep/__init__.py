"""Robustness at scale: ``ftmanip sweep SPEC --output OUT.parquet``.

A sample is a set of overrides (ftmanip.master.overrides) of an SSP's parameters, and each
sample is a full co-simulation of the FMUs by our master, run on a Dask cluster: a
``dask.distributed.LocalCluster`` of worker processes (one per core) by default, or the scheduler
at ``--scheduler ADDRESS``.  Each worker unpacks the SSP once and runs its samples on copies of the
loaded system.  One row per sample (metrics, or the reason it failed) goes into a Parquet table
(pyarrow) with the spec and the FMUs' build ids as metadata, written atomically as rows arrive; a
rerun with the same output skips the finished samples.

The spec is a small TOML file::

    ssp = "Manipulator_corrected"           # default: the corrected system
    # a shipped system by name (its built SSP), or a path with a slash or .ssp, relative to this
    # file; or: systems = ["Manipulator_corrected", "my/Other.ssp"]: every sample runs on each
    # system, with the same draws (one row per system and sample, column "system")
    samples = 50                            # random draws (per grid point); default 1
    seed = 1
    stop_time = 10.0                        # default: the SSP's
    window = [8.5, 10.0]                    # tracking-error window (default [8.5, stop_time]:
                                            # ftmanip.analysis.metrics.WINDOWS.tracking)
    tolerance = 1e-2                        # success: max |x - xd| on the window <= tolerance
    method = "sobol"                        # optional: a global sensitivity design (or "morris"),
                                            # ftmanip.analysis.sensitivity; default: independent random draws

    [[factor]]                              # one column per factor
    name = "plant masses"                   # default: the first variable
    variables = ["plant.m1", "plant.m2", "plant.m3"]   # one draw, applied to each
    uniform = [0.9, 1.1]                    # or normal = [mean, sd], or grid = [v1, v2, ...]
    relative = true                         # multiply the SSP's value (else: the value itself)
    weights = [1.0, 1.0, 1.0]               # optional: variable i gets value x weights[i]
    powers = [2, 2, 2]                      # optional: variable i gets value^powers[i] (x weights[i])

``weights`` lets one factor (a "level") scale a vector of different sizes, e.g. friction levels
of a linear guide (N) and of revolute joints (N.m) together; ``powers`` lets one factor set gains
that a design rule ties to one number, e.g. kp = omega^2 and kd = 2 omega of a bandwidth omega
(variables ``[kp[j], kd[j]]``, powers ``[2, 1]``, weights ``[1, 2]``).

``step`` as a variable is the communication step.  The spec is checked whole before the first
sample runs: types, ranges, at most ``MAX_SAMPLES`` samples, every variable a parameter or input
of the systems' FMUs.  Grid factors span a cartesian product; the random factors are drawn
``samples`` times per grid point, from a generator seeded by the seed and the grid point and the
draw, so every sample is reproducible on its own, and a rerun with more draws adds samples to the
same sweep.

The modules, one concern each (this package exports their public names):

=============  ====================================================================================
``spec``       the spec: read, checked, against its systems (:func:`load_spec`, :func:`check_systems`)
``sampling``   the samples: grid, random draws, sensitivity designs (:func:`samples`)
``evaluation`` the metrics and diagnostics of one co-simulation (:func:`evaluate`)
``execution``  the samples on Dask, the worker's loaded systems (:func:`sweep`, :func:`run_sample`)
``storage``    the Parquet table, atomically written, and resuming it (:func:`write_table`)
``report``     the summary and the docs' Markdown tables (:func:`summary`, :func:`tables`)
=============  ====================================================================================
"""

from ftmanip.analysis.sweep.evaluation import COMMAND_FROM, diagnostics, evaluate
from ftmanip.analysis.sweep.execution import release, run_sample, sweep
from ftmanip.analysis.sweep.report import markdown, summary, tables
from ftmanip.analysis.sweep.sampling import base_values, design, samples
from ftmanip.analysis.sweep.spec import DEFAULT_SYSTEM, KINDS, MAX_SAMPLES, METHODS, Factor, ResumeError, Spec, SpecError, check_systems, load_spec, system_name, system_path
from ftmanip.analysis.sweep.storage import INPUTS_KEY, build_ids, check_outputs, csv_path, finished, inputs, read_table, write_table

__all__ = ["COMMAND_FROM", "DEFAULT_SYSTEM", "INPUTS_KEY", "KINDS", "MAX_SAMPLES", "METHODS", "Factor", "ResumeError",
           "Spec", "SpecError", "base_values", "build_ids", "check_outputs", "check_systems", "csv_path", "design",
           "diagnostics", "evaluate", "finished", "inputs", "load_spec", "markdown", "read_table", "release",
           "run_sample", "samples", "summary", "sweep", "system_name", "system_path", "tables", "write_table"]
