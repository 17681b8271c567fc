"""What a run writes and where: the checks of --output and --plot before any work, the results
with their sidecar record (``<results>.json``) written together and atomically, the ``.partial``
file of a run stopped by a signal, and the convergence summary line."""

from __future__ import annotations

import contextlib
from pathlib import Path

from ftmanip.cli.errors import CliError
from ftmanip.core.extras import require


def check_outputs(a, inputs=(), sidecar=False):
    """Check --output (and the .partial file a signal would write instead, and with ``sidecar``
    their ``.json`` records) and --plot before any work: OutputError, one line, in well under a
    second, also for an output that is one of ``inputs``."""
    from ftmanip.core.files import check_output_dir, check_output_file

    out = check_output_file(a.output, inputs)
    for p in (out, partial_path(out)):
        check_output_file(p, inputs)
        if sidecar:
            check_output_file(sidecar_path(p), inputs)
    if a.plot:
        require("plot", what="--plot")
        check_output_dir(a.plot, what=f"--plot {a.plot}")
    return out


def partial_path(path) -> Path:
    """Where a run stopped by a signal keeps its rows: beside ``path``, which stays as it was."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix or '.csv'}")


def write_results(result, path, plot_dir, record=None, commit=None):
    """The figures (``plot_dir``), then the CSV and its sidecar ``record`` (``<path>.json``, if
    given) together: ``commit()`` may raise before either is in place (:func:`_write_record`)."""
    from ftmanip.core.results import write_csv

    path = Path(path)
    if plot_dir:
        from ftmanip.analysis.plot import plot_results

        for f in plot_results(result, plot_dir):
            print(f"wrote {f}")
    with write_record(path, record):
        write_csv(path, result, commit=commit)
    print(f"wrote {path} ({len(result)} rows)")


def print_summary(result):
    from ftmanip.analysis.metrics import THRESHOLDS, WINDOWS, summarize

    s = summarize(result)
    fmt = lambda v: "not reached" if v is None else f"{v:.3f} s"  # noqa: E731
    t0 = WINDOWS.tracking
    tail = (f"run shorter than {t0:g} s" if result["time"][-1] < t0 else
            f"max |x - xd| for t >= {t0:g} s: " + ", ".join(f"{e:.2e}" for e in s.tracking_max))
    print(f"converged (thresholds {THRESHOLDS}, held to the end): Ta {fmt(s.Ta)}, Tc {fmt(s.Tc)}, "
          f"Ttol {fmt(s.Ttol)}; {tail}")


@contextlib.contextmanager
def write_record(path, record: dict | None):
    """The sidecar ``<results>.json``: what ran (SSP, FMUs with GUIDs, parameters and their origins,
    the experiment), written atomically when the block (which writes the results) succeeds."""
    import json

    from ftmanip.core.files import atomic_path

    if record is None:
        yield None
        return
    side = sidecar_path(path)
    with atomic_path(side) as tmp:
        tmp.write_text(json.dumps(record, indent=1, default=str) + "\n")
        yield side


def sidecar_path(path) -> Path:
    """The record of what ran, beside the results ``path``: ``<path>.json``."""
    return Path(f"{path}.json")


def stopped(result, out, record, message, signum):
    """A run stopped by ``signum``: its rows (if any) into the .partial file, ``out`` untouched;
    raises the CliError with the signal's exit code."""
    from ftmanip.core.interrupt import Deferred, exit_code

    if result is not None and len(result):
        with Deferred():  # a second signal does not cut the .partial file short
            write_results(result, partial_path(out), None, record)
        message += f" in {partial_path(out)}; {out} is unchanged"
    raise CliError(message, exit_code(signum)) from None
