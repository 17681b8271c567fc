"""Robustness at scale: ``ftmanip sweep SPEC --output OUT.parquet``.

A sample is a set of overrides (ftmanip.master.overrides) of an SSP's parameters, run as a full
co-simulation of the FMUs by our master on a Dask cluster (local by default, or ``--scheduler
ADDRESS``).  One row per sample (metrics, or why it failed) goes into a Parquet table, written
atomically as rows arrive; a rerun with the same output skips the finished samples.  The spec is a
small TOML file; its format: docs/notes/sweep-spec.md.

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
