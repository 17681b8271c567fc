"""Our FMUs in the layout of the FMI Cross-Check rules: ``ftmanip export-cross-check DIR``.

The rules (FMI Cross-Check 4.1, as FMPy's ``fmpy.cross_check.validate_vendor_repo`` checks them)
want, per exported FMU, a folder ``fmus/2.0/cs/linux64/<Tool>/<Version>/<Model>/`` with

* ``<Model>.fmu`` (at most 10 MB),
* ``<Model>_ref.opt``: ``StartTime``, ``StopTime``, ``StepSize`` (the communication step for a
  co-simulation FMU), ``RelTol``, one ``name, value`` pair a line,
* ``<Model>_ref.csv``: the exporting tool's own result over [StartTime, StopTime], at most 10
  important variables recommended,
* ``<Model>_in.csv`` when the FMU has inputs (linearly interpolated between its rows; FMPy's
  cross-check skips an FMU with inputs and no input file),

every file but the FMU at most 1 MB (10^6 bytes), CSV with a quoted header and C float literals,
time first and non-decreasing.  An importer's result passes when at most 10 % of its samples lie
outside a band around the reference (:func:`band_check`).

That band is drawn from the reference resampled at 1000 points over [StartTime, StopTime] and
widened by +-10 of those points in time and 10 % of the variable's range: a reference finer than
(StopTime - StartTime) / 1000 adds nothing to it, a much coarser one loses what the band resolves
(every tenth row of a 16 ms run of the plant, 0.16 s apart, failed on its v[2]).  The references
here have 501 rows (``ref_rows`` of :class:`Experiment`), half the band's resolution, which passes
with margin (still with every 8th of these rows) and stays under the 1000 rows above which FMPy's
cross-check report marks a file as large; ClosedLoop's has 1001, as its 10 s hold the observers'
start-up transients of a few ms.

The experiments and the reason for each choice are :data:`EXPERIMENTS`.  The input signals are
recorded from the closed loops of ``ftmanip.systems.catalogue`` (in process, ``ftmanip.systems.inprocess``), and
each reference is the FMU simulated by fmpy with the input file as written, so it is the FMU's
own behaviour under exactly the inputs an importer reads.

The same files are committed as ``fmus/<Model>/<Model>_ref.csv`` and ``<Model>_in.csv``
(``python -m ftmanip.build.readme --references`` rewrites them; the tests check they are current).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np

from ftmanip.build import crosscheck_experiments
from ftmanip.core.names import base as vector_name
from ftmanip.build.crosscheck_experiments import CrossCheck as Experiment

TOOL = "ftmanip"
FMI_VERSION, FMI_TYPE, PLATFORM = "2.0", "cs", "linux64"
MAX_FILE_BYTES = 1_000_000        # validate_test_fmu: every file but the FMU
MAX_FMU_BYTES = 10_000_000
BAND_POINTS = 1000                # fmpy.cross_check.validate_result resamples the reference on these

def _experiments() -> dict:
    """{FMU: its cross-check experiment}, in build order: the one ftmanip.build.crosscheck_experiments
    declares, else the one it derives from the first system that uses the FMU."""
    from ftmanip.models.registry import KINDS
    from ftmanip.systems.catalogue import FMU_NAMES, SYSTEMS

    declared = crosscheck_experiments.EXPERIMENTS

    def experiment(name):
        if name in declared:
            return declared[name]
        system = next(s for s in SYSTEMS.values() if any(c.fmu == name for c in s.components))
        return crosscheck_experiments.derived(KINDS[name], system)

    return {n: experiment(n) for n in (*FMU_NAMES, "ClosedLoop")}


EXPERIMENTS = _experiments()


def model_dir(root, name: str, version: str | None = None) -> Path:
    """``root/fmus/2.0/cs/linux64/ftmanip/<version>/<name>``."""
    return tool_dir(root, version) / name


def tool_dir(root, version: str | None = None, fmi_version: str = FMI_VERSION) -> Path:
    """Our tool-version folder of a cross-check repository ``root``: what an export replaces
    (``fmi_version`` "3.0": the FMI 3.0 editions' folder, ``fmus/3.0/cs/linux64/ftmanip/<version>``)."""
    from ftmanip import __version__

    return Path(root) / "fmus" / fmi_version / FMI_TYPE / PLATFORM / TOOL / (version or __version__)


# --- the FMI 3.0 editions: the same experiments, joint vectors as arrays --------------------------
FMI3_VERSION = "3.0"


def _base(name: str) -> str:
    return name.split("[", 1)[0] if name.endswith("]") else name


def fmi3_columns(name: str) -> tuple:
    """The reference variables of ``name``'s FMI 3.0 edition: the FMI 2.0 columns' variables (an
    element ``x[j]`` stands for its array ``x``)."""
    return tuple(dict.fromkeys(_base(c) for c in EXPERIMENTS[name].columns))


def fmi3_table(table: np.ndarray) -> np.ndarray:
    """A structured array of FMI 2.0 columns (``x[1]``, ``x[2]``, ``x[3]``, ...) with each run of
    elements as one array field ``x`` of shape (n,), as fmpy reads and writes FMI 3.0 CSVs."""
    groups: dict = {}
    for n in table.dtype.names:
        groups.setdefault(_base(n), []).append(n)
    dtype = [(b, np.float64) if len(ns) == 1 and ns[0] == b else (b, np.float64, (len(ns),))
             for b, ns in groups.items()]
    out = np.zeros(len(table), dtype=dtype)
    for b, ns in groups.items():
        out[b] = table[ns[0]] if len(ns) == 1 and ns[0] == b else np.stack([table[n] for n in ns], axis=1)
    return out


def write_csv3(path, table: np.ndarray):
    """An FMI 3.0 cross-check CSV: as :func:`write_csv`, an array's elements in one cell separated by
    spaces (as fmusim3 and fmpy write them)."""
    from ftmanip.core.files import atomic_path

    names = table.dtype.names
    lines = [",".join(f'"{n}"' for n in names)]
    for row in table:
        cells = []
        for n in names:
            v = row[n]
            cells.append(" ".join(map(_literal, np.ravel(v))) if np.ndim(v) else _literal(v))
        lines.append(",".join(cells))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------------- files
def _literal(v: float) -> str:
    if not math.isfinite(v):
        raise ValueError(f"{v!r} cannot be written: the cross-check CSV rules allow only finite numbers")
    return repr(float(v))


def write_csv(path, table: np.ndarray):
    """A structured array as a cross-check CSV (quoted header, shortest round-trip literals),
    atomically (:func:`ftmanip.core.files.atomic_path`)."""
    from ftmanip.core.files import atomic_path

    names = table.dtype.names
    lines = [",".join(f'"{n}"' for n in names)]
    cols = [table[n].tolist() for n in names]
    lines += [",".join(map(_literal, row)) for row in zip(*cols)]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


def read_csv(path) -> np.ndarray:
    """A cross-check CSV as a structured array (fmpy's reader, as importers use it)."""
    from fmpy.util import read_csv as _read

    return _read(str(path))


def opt_text(exp: Experiment) -> str:
    """The ``_ref.opt`` of an experiment."""
    return (f"StartTime, 0.0\nStopTime, {exp.stop!r}\nStepSize, {exp.step!r}\nRelTol, {exp.rel_tol!r}\n"
            f"OutputIntervalLength, {exp.ref_interval!r}\n")


# ------------------------------------------------------------------------------ the signals
def input_signal(name: str, recordings: dict | None = None) -> np.ndarray | None:
    """The input table of ``name``'s experiment (None for an FMU without inputs): recorded from the
    closed loop of its ``source``, or zero at the start and the end.

    Parameters
    ----------
    name : str
        An FMU of :data:`EXPERIMENTS`.
    recordings : dict, optional
        Closed-loop runs by (system, stop time), filled and reused: one export records each loop
        once (the corrected one feeds the plant and the finite-time controller).
    """
    exp = EXPERIMENTS[name]
    if not exp.inputs:
        return None
    dtype = [("time", float)] + [(n, float) for n in exp.inputs]
    if exp.source is None:
        table = np.zeros(2, dtype=dtype)
        table["time"] = [0.0, exp.stop]
        return table
    from ftmanip.systems import inprocess, catalogue as systems

    system = systems.get(exp.source)
    recordings = {} if recordings is None else recordings
    key = (exp.source, exp.stop)
    if key not in recordings:  # every step; each FMU takes the rows it needs
        recordings[key] = inprocess.simulate(system, stop_time=exp.stop, output_interval=system.step)
    every = round(exp.input_interval / system.step)
    rec = recordings[key][::every]
    table = np.zeros(len(rec), dtype=dtype)
    # k h as recorded; rounded, a grid time is always written as its short literal (0.3)
    table["time"] = np.round(rec["time"], 12)
    for fmu_name, column in exp.inputs.items():
        if column is not None:
            table[fmu_name] = rec[column]
    return table


def simulate(fmu, name: str, inputs: np.ndarray | None = None, columns=None) -> np.ndarray:
    """``fmu`` run by fmpy per its experiment: StartTime to StopTime, one communication step of
    StepSize per output row, RelTol, the inputs (as read from ``_in.csv``); the variables of the
    reference only.  This is both how the references are made and what the tests do as importer."""
    import tempfile

    from fmpy import extract, simulate_fmu

    from ftmanip.core.interrupt import Deferred

    exp = EXPERIMENTS[name]
    # unpacked by us, so the folder goes however the run ends; a stop signal ends the run at the
    # next step (raised inside the FMU's Python code it would be an fmi2Fatal), then is raised
    with Deferred() as signals, tempfile.TemporaryDirectory(prefix="ftmanip-xc-") as unzipped:
        extract(str(fmu), unzipped)
        result = simulate_fmu(unzipped, start_time=0.0, stop_time=exp.stop, output_interval=exp.step,
                              relative_tolerance=exp.rel_tol, input=inputs,
                              output=list(exp.columns if columns is None else columns),
                              step_finished=lambda t, recorder: signals.signum is None)
    signals.raise_pending()
    return result


def thin(result: np.ndarray, name: str) -> np.ndarray:
    """The reference rows of a run: every ``ref_every``-th communication point, the last included."""
    exp = EXPERIMENTS[name]
    every = exp.ref_every
    if len(result) != (exp.ref_rows - 1) * every + 1:
        raise ValueError(f"{name}: {len(result)} result rows do not thin to {exp.ref_rows} rows")
    return result[::every]


def reference_result(fmu, name: str, inputs: np.ndarray | None = None, columns=None) -> np.ndarray:
    """The ``_ref.csv`` table of ``name``: its FMU simulated per the experiment, thinned."""
    return thin(simulate(fmu, name, inputs, columns), name)


def band_check(result: np.ndarray, reference: np.ndarray, name: str) -> str | None:
    """FMPy's cross-check comparison (``fmpy.cross_check.validate_result``) over the experiment of
    ``name``: None if ``result`` passes, else the reason."""
    import warnings

    from fmpy.cross_check import validate_result

    with warnings.catch_warnings():  # fmpy imports scipy.ndimage.filters, deprecated in SciPy 1.x
        warnings.simplefilter("ignore", DeprecationWarning)
        return validate_result(result=result, reference=reference, t_start=0.0, t_stop=EXPERIMENTS[name].stop)


# ------------------------------------------------------------------------------------ export
def readme_text(name: str, md) -> str:
    """``ReadMe.txt`` of a model folder: what the FMU is, the experiment and why, how to reproduce."""
    import textwrap

    from ftmanip import __version__

    exp = EXPERIMENTS[name]
    if exp.source is not None:
        zero = [n for n, c in exp.inputs.items() if c is None]
        origin = (f"{name}_in.csv: {', '.join(n for n in exp.inputs if n not in zero)} recorded every "
                  f"{exp.input_interval:g} s from the closed loop Manipulator_{exp.source} of ftmanip (its "
                  "in-process reference loop, equal to ftmanip run)"
                  + (f"; {', '.join(zero)} held at zero." if zero else "."))
    elif exp.inputs:
        origin = f"{name}_in.csv: {', '.join(exp.inputs)} held at zero."
    else:
        origin = "No inputs."
    in_opt = f" --input-file {name}_in.csv" if exp.inputs else ""
    paragraphs = [
        f"{name}: FMI {md.fmiVersion} co-simulation FMU exported by ftmanip {__version__} (pythonfmu 0.7.0). "
        + (md.description or "").rstrip(".") + ".",
        "Part of ftmanip: the finite-time trajectory tracking controller of Chen, Yang, Zhang and Liu, "
        '"Finite-time trajectory tracking control for rigid 3-DOF manipulators with disturbances", IEEE Access 6 '
        "(2018), doi:10.1109/ACCESS.2018.2859435, as FMI 2.0 co-simulation FMUs.  License: BSD-2-Clause.",
        "Requirements (linux64): a CPython >= 3.8 shared library (libpython3.N.so.1.0) installed; the FMU loads "
        "it itself when the host has no Python, and needs nothing else.",
        f"Experiment ({name}_ref.opt): 0 to {exp.stop:g} s, communication step {exp.step:g} s.",
        origin,
        f"{name}_ref.csv: {', '.join(exp.columns)}, every {exp.ref_interval:g} s ({exp.ref_rows} rows; the "
        f"cross-check band has {BAND_POINTS} points), from fmpy simulating this FMU with these options and inputs.",
        f"Why: {exp.why}",
    ]
    text = "\n\n".join(textwrap.fill(p, 96) for p in paragraphs)
    rows = "the output is" if exp.ref_every == 1 else f"every {exp.ref_every}th row of the output is"
    return (f"{text}\n\nReproduce with FMPy ({rows} the reference):\n\n"
            f"  fmpy simulate {name}.fmu --stop-time {exp.stop:g} --output-interval {exp.step:g}{in_opt} "
            f"--output-file {name}_out.csv\n")


def _write_model(folder: Path, name: str, fmu: Path, recordings: dict):
    from fmpy import read_model_description

    from ftmanip.core.files import atomic_path

    folder.mkdir()
    with atomic_path(folder / f"{name}.fmu") as tmp:
        shutil.copyfile(fmu, tmp)
    with atomic_path(folder / f"{name}_ref.opt") as tmp:
        tmp.write_text(opt_text(EXPERIMENTS[name]))
    inputs = input_signal(name, recordings)
    if inputs is not None:
        write_csv(folder / f"{name}_in.csv", inputs)
        inputs = read_csv(folder / f"{name}_in.csv")  # the reference sees what an importer reads
    write_csv(folder / f"{name}_ref.csv", reference_result(fmu, name, inputs))
    with atomic_path(folder / "ReadMe.txt") as tmp:
        tmp.write_text(readme_text(name, read_model_description(str(fmu), validate=False)))


def _write_model3(folder: Path, name: str, fmu3: Path, fmi2_folder: Path):
    """The FMI 3.0 edition's model folder: the same experiment and inputs as the FMI 2.0 one
    (``fmi2_folder``), arrays for the joint vectors; its reference is the FMI 3.0 edition's own run."""
    from fmpy import read_model_description

    from ftmanip.core.files import atomic_path

    folder.mkdir()
    with atomic_path(folder / f"{name}.fmu") as tmp:
        shutil.copyfile(fmu3, tmp)
    with atomic_path(folder / f"{name}_ref.opt") as tmp:
        tmp.write_text(opt_text(EXPERIMENTS[name]))
    inputs = None
    if (fmi2_folder / f"{name}_in.csv").is_file():
        write_csv3(folder / f"{name}_in.csv", fmi3_table(read_csv(fmi2_folder / f"{name}_in.csv")))
        inputs = read_csv(folder / f"{name}_in.csv")
    write_csv3(folder / f"{name}_ref.csv", reference_result(fmu3, name, inputs, fmi3_columns(name)))
    with atomic_path(folder / "ReadMe.txt") as tmp:
        tmp.write_text(readme_text(name, read_model_description(str(fmu3), validate=False)))


def check_model_dir(folder) -> list[str]:
    """Problems of one model folder by the rules: FMPy's ``validate_test_fmu``, and the sizes it
    checks with paths made relative (its messages name absolute paths)."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    folder = Path(folder)
    return [p.replace(str(folder) + os.sep, "") for p in validate_test_fmu(str(folder))]


def check_destination_dir(root, dest: Path) -> Path:
    from ftmanip.core.files import OutputError, check_output_dir

    check_output_dir(dest.parent, what=f"cross-check folder {root}")
    if dest.exists() and not dest.is_dir():
        raise OutputError(f"cross-check folder {root}: {dest} exists and is not a folder")
    return dest


def check_destination(root) -> Path:
    """Our tool-version folder under ``root``, checked before any work: its parent exists (created)
    and is writable, and it is a folder if it exists.  Raises :class:`ftmanip.core.files.OutputError`."""
    from ftmanip.core.files import OutputError, check_output_dir

    dest = tool_dir(root)
    check_output_dir(dest.parent, what=f"cross-check folder {root}")
    if dest.exists() and not dest.is_dir():
        raise OutputError(f"cross-check folder {root}: {dest} exists and is not a folder")
    return dest


def export(root, progress=None) -> Path:
    """Write the cross-check layout of every FMU of :data:`EXPERIMENTS` under ``root`` and return
    our tool-version folder.

    Parameters
    ----------
    root : path
        The cross-check repository (or any folder): the FMUs go to
        ``root/fmus/2.0/cs/linux64/ftmanip/<version>/<Model>/``.
    progress : callable, optional
        Called as ``progress(name, folder)`` when a model's (still staged) folder is complete.

    The whole tool-version folder is built beside its destination and replaces an existing one only
    when every model is written and passes FMPy's ``validate_test_fmu``; other tools' and versions'
    folders under ``root`` are not touched.  Raises :class:`ftmanip.core.files.OutputError` for a
    destination that cannot be written (before any work), ValueError for a layout that breaks
    the rules (then nothing is replaced).
    """
    from ftmanip.build.project import build_fmus, fmu_path
    from ftmanip.core.files import atomic_dir

    from ftmanip.native import libraries as native
    from ftmanip.core.layout import fmu3_path

    dest = check_destination(root)
    dest3 = tool_dir(root, fmi_version=FMI3_VERSION) if native.supported() else None
    if dest3 is not None:
        check_destination_dir(root, dest3)
    list(build_fmus())  # stale FMUs are rebuilt: the export is of the checkout as it is
    recordings = {}
    with atomic_dir(dest) as tmp:
        for name in EXPERIMENTS:
            folder = tmp / name
            _write_model(folder, name, fmu_path(name), recordings)
            problems = check_model_dir(folder)
            if problems:
                raise ValueError(f"{name}: the exported folder breaks the cross-check rules: {problems[0]}")
            if progress is not None:
                progress(name, folder)
        if dest3 is not None:  # the FMI 3.0 editions, with the FMI 2.0 folders' experiments and inputs
            with atomic_dir(dest3) as tmp3:
                for name in EXPERIMENTS:
                    folder = tmp3 / name
                    _write_model3(folder, name, fmu3_path(name), tmp / name)
                    problems = check_model_dir(folder)
                    if problems:
                        raise ValueError(f"{name} (FMI 3.0): the exported folder breaks the cross-check rules: "
                                         f"{problems[0]}")
                    if progress is not None:
                        progress(name, folder)
    return dest


def markdown(root) -> str:
    """The experiments of :data:`EXPERIMENTS` as a Markdown table, with the sizes of the committed
    files under ``root/fmus/<Model>/`` (docs/fmus.md; a generated block of ftmanip.analysis.report)."""
    root = Path(root)
    lines = ["| FMU | StopTime, StepSize | `_in.csv` | `_ref.csv` variables | reference rows | files (kB): in, ref |",
             "|---|---|---|---|---|---|"]
    for name, exp in EXPERIMENTS.items():
        folder = root / "fmus" / name
        size = lambda suffix: (f"{(folder / f'{name}{suffix}').stat().st_size / 1e3:.0f}"  # noqa: E731
                               if (folder / f"{name}{suffix}").is_file() else "-")
        if not exp.inputs:
            inputs = "(no inputs)"
        elif exp.source is None:
            inputs = ", ".join(exp.inputs) + f" = 0 at 0 and {exp.stop:g} s"
        else:
            recorded = sorted({vector_name(n) for n, c in exp.inputs.items() if c is not None})
            zero = sorted({vector_name(n) for n, c in exp.inputs.items() if c is None})
            inputs = (f"{', '.join(recorded)} of the {exp.source} loop every {exp.input_interval * 1e3:g} ms"
                      + (f"; {', '.join(zero)} = 0" if zero else ""))
        bases = [vector_name(c) for c in exp.columns]
        names = sorted(set(bases), key=bases.index)
        lines.append(f"| `{name}` | {exp.stop:g} s, {exp.step * 1e3:g} ms | {inputs} | {', '.join(names)} "
                     f"({len(exp.columns)}) | {exp.ref_rows} | {size('_in.csv')}, {size('_ref.csv')} |")
    return "\n".join(lines)
