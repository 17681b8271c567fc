"""fmus/ClosedLoop.fmu: the corrected scenario's closed loop as one FMI 2.0 co-simulation FMU.

A container FMU built with fmu-manipulation-toolbox's ``FMUContainer`` API (see
docs/notes/container.md and fmus/ClosedLoop/readme.md) holding the three FMUs of fmus/:

* the 15 links are the connections of ``ftmanip.systems.SYSTEMS["Manipulator_corrected"]`` (the
  description that also writes the SSD);
* every parameter of that system is a start value of its embedded FMU (set before
  initialisation);
* every Real output of every FMU is exposed as ``component.variable`` (the master's CSV columns);
* :data:`EXPOSED_PARAMETERS` are also container parameters (settable by the host before
  initialisation, default = the scenario's value), plant.tau_ext[j] a container input;
* sequential (Gauss-Seidel) stepping in the order :data:`ORDER`, internal step = the scenario
  step, DefaultExperiment 0 .. stop_time with stepSize :data:`OUTPUT_STEP`.

The archive's zip comment holds the sha256 of the inputs (the three FMUs, the parameters, the
wiring and the settings here); :func:`build_container` rebuilds when it differs.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import tempfile
import zipfile
from pathlib import Path

from . import layout
from .layout import DIGEST_PREFIX, stored_digest
from .files import atomic_path

NAME = "ClosedLoop"
# Gauss-Seidel order of the container (each FMU: set inputs, doStep, get outputs, in this order).
ORDER = ("controller", "plant", "trajectory")
# Host communication step advertised in DefaultExperiment/stepSize (the internal step stays the
# scenario step); see readme.md.
OUTPUT_STEP = 1e-2
# Parameters exposed as container parameters (component, variable); all others are start values only.
EXPOSED_PARAMETERS = (
    ("controller", "t_switch"), ("controller", "filter_time"), ("controller", "k"), ("controller", "gamma"),
    ("controller", "epsilon"), ("controller", "varsigma"), ("controller", "beta0"), ("controller", "beta1"),
    ("plant", "dist_offset"), ("plant", "dist_amp"), ("plant", "dist_freq"), ("plant", "dist_pos_gain"),
    *(("plant", f"x0[{j}]") for j in (1, 2, 3)), *(("plant", f"v0[{j}]") for j in (1, 2, 3)),
)
# Unconnected inputs exposed as container inputs (component, variable).
EXPOSED_INPUTS = tuple(("plant", f"tau_ext[{j}]") for j in (1, 2, 3))
_FORMAT = 1  # bump when the container layout built here changes


SYSTEM = "Manipulator_corrected"


def container_path() -> Path:
    return layout.fmu_dir() / f"{NAME}.fmu"


def _system():
    from .systems import SYSTEMS

    return SYSTEMS[SYSTEM]


def _fmu_files(system) -> dict[str, str]:
    return {comp: f"{fmu}.fmu" for comp, fmu in system.fmus().items()}


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def _inputs_digest(system, fmu_dir: Path) -> str:
    h = hashlib.sha256()
    settings = {"format": _FORMAT, "order": ORDER, "output_step": OUTPUT_STEP, "step": system.step,
                "stop_time": system.stop_time, "connections": [list(c) for c in system.connections],
                "parameters": {c: {k: _value(v) for k, v in p.items()}
                               for c, p in system.parameters().items()},
                "exposed_parameters": EXPOSED_PARAMETERS, "exposed_inputs": EXPOSED_INPUTS}
    h.update(json.dumps(settings, sort_keys=True).encode())
    for comp, f in sorted(_fmu_files(system).items()):
        h.update(f"\0{comp}\0".encode() + hashlib.sha256((fmu_dir / f).read_bytes()).digest())
    return h.hexdigest()


def container_is_current(path=None, fmu_dir=None) -> bool:
    path = container_path() if path is None else Path(path)
    fmu_dir = layout.fmu_dir() if fmu_dir is None else Path(fmu_dir)
    return path.is_file() and stored_digest(path) == _inputs_digest(_system(), fmu_dir)


def _output_names(fmu: Path) -> list[str]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    return [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def make_container(dest, system=None, fmu_dir=None, order=ORDER, output_step=OUTPUT_STEP) -> Path:
    """Build the container FMU at ``dest`` of ``system`` (a ftmanip.systems.SystemDescription with
    the components of ORDER; default the corrected system) from the FMUs in ``fmu_dir`` (no
    staleness check)."""
    from fmu_manipulation_toolbox.container import FMUContainer

    system = _system() if system is None else system
    dest = Path(dest)
    fmu_dir = layout.fmu_dir() if fmu_dir is None else Path(fmu_dir)
    files = _fmu_files(system)
    params = system.parameters()
    exposed = set(EXPOSED_PARAMETERS)
    with tempfile.TemporaryDirectory(prefix="ftmanip-container-") as tmp:
        work = Path(tmp)
        for f in files.values():  # the toolbox writes its skeleton and the result next to the FMUs
            shutil.copyfile(fmu_dir / f, work / f)
        c = FMUContainer(NAME, work, fmi_version=2)
        for comp in order:  # configuration order == sequential step order
            c.get_fmu(files[comp])
        for a, va, b, vb in system.connections:
            c.add_link(files[a], va, files[b], vb)
        for comp in files:
            for v in _output_names(work / files[comp]):
                c.add_output(files[comp], v, f"{comp}.{v}")
        for comp, variables in params.items():
            for v, value in variables.items():
                c.add_start_value(files[comp], v, _value(value))
                if (comp, v) in exposed:
                    c.add_input(f"{comp}.{v}", files[comp], v)
        missing = exposed - {(comp, v) for comp, p in params.items() for v in p}
        if missing:
            raise ValueError(f"EXPOSED_PARAMETERS not in the scenario parameters: {sorted(missing)}")
        for comp, v in EXPOSED_INPUTS:
            c.add_input(f"{comp}.{v}", files[comp], v)
        c.add_implicit_rule(auto_input=False, auto_output=False, auto_link=False, auto_parameter=False,
                            auto_local=False)
        c.start_time, c.stop_time = 0.0, float(system.stop_time)
        # the toolbox logs INFO lines and two expected warnings (the controller-plant loop is cut at
        # initialisation; the order is not its topological one, on purpose): keep errors only
        log = logging.getLogger("fmu_manipulation_toolbox")
        level = log.level
        log.setLevel(logging.ERROR)
        try:
            c.make_fmu(f"{NAME}.fmu", step_size=float(system.step), sequential=True, mt=False)
        finally:
            log.setLevel(level)
        built = work / f"{NAME}.fmu"
        if output_step is not None:
            _set_output_step(built, output_step)
        digest = _inputs_digest(system, fmu_dir)
        _rezip(built, dest, DIGEST_PREFIX + digest.encode())
    return dest


def _set_output_step(fmu: Path, output_step: float):
    """DefaultExperiment/stepSize := output_step (the toolbox writes the internal step there)."""
    import re

    with zipfile.ZipFile(fmu) as z:
        md = z.read("modelDescription.xml").decode("utf-8")
    md, n = re.subn(r'(<DefaultExperiment\b[^>]*\bstepSize=")[^"]*(")', rf"\g<1>{output_step!r}\g<2>", md)
    if n != 1:
        raise RuntimeError(f"{fmu}: no DefaultExperiment stepSize in the modelDescription")
    _rezip(fmu, fmu, None, {"modelDescription.xml": md.encode("utf-8")})


def _rezip(src: Path, dest: Path, comment: bytes | None, replace: dict | None = None):
    replace = replace or {}
    with zipfile.ZipFile(src) as z:
        members = [(i, replace.get(i.filename, None) or z.read(i.filename)) for i in z.infolist()]
        old_comment = z.comment
    with atomic_path(dest) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in members:
            z.writestr(info, data, zipfile.ZIP_DEFLATED)
        z.comment = old_comment if comment is None else comment


def build_container(force: bool = False, fmu_dir=None):
    """(path, built): fmus/ClosedLoop.fmu, rebuilt when missing or stale (or ``force``)."""
    path = container_path()
    if not force and container_is_current(path, fmu_dir):
        return path, False
    return make_container(path, fmu_dir=fmu_dir), True
