"""fmus/ClosedLoop.fmu, the corrected system as one FMU: it steps like ftmanip run, honours its
parameters in every call order FMI 2.0 allows, and refuses a host step it cannot take."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.util import read_csv

from ftmanip.core import layout
from ftmanip.master import simulate
from ftmanip.systems.catalogue import SYSTEMS
from hosts import require

FMU = layout.fmu_dir() / "ClosedLoop.fmu"
SYSTEM = SYSTEMS["Manipulator_corrected"]
BIN = Path(sys.executable).parent
FMUSIM = Path(__file__).resolve().parents[2].parent / "shared" / "hosts" / "bin" / "fmusim"


def same_times(a, b):
    """Row indices of a and b at the same time points."""
    ib = {round(float(t), 9): i for i, t in enumerate(b["time"])}
    pairs = [(i, ib[round(float(t), 9)]) for i, t in enumerate(a["time"]) if round(float(t), 9) in ib]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def max_diff(a, b):
    ia, ib = same_times(a, b)
    cols = [c for c in a.dtype.names if c != "time" and c in b.dtype.names]
    assert len(ia) > 10 and len(cols) == 40
    return max(float(np.max(np.abs(a[c][ia] - b[c][ib]))) for c in cols)


def test_interface(built):
    md = read_model_description(str(FMU))
    by = {v.name: v for v in md.modelVariables}
    assert [n for n, v in by.items() if v.causality == "input"] == [f"plant.tau_ext[{j}]" for j in (1, 2, 3)]
    master_cols = simulate(layout.ssp_dir() / "Manipulator_corrected.ssp", stop_time=0.001).dtype.names[1:]
    assert sorted(n for n, v in by.items() if v.causality == "output") == sorted(master_cols)
    params = {n: v for n, v in by.items() if v.causality == "parameter"}
    want = {f"{c}.{k}": val for c, p in SYSTEM.parameters().items() for k, val in p.items()}
    assert set(params) == set(want) | {"step"}
    for n, val in want.items():  # the corrected system's values are the start values
        assert type(val)(params[n].start if not isinstance(val, bool) else params[n].start == "true") == val, n


def test_fmpy_simulate_equals_ftmanip_run(built, tmp_path):
    r = subprocess.run([str(BIN / "fmpy"), "simulate", str(FMU), "--output-file", str(tmp_path / "cl.csv")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "error" not in (r.stdout + r.stderr).lower(), r.stdout + r.stderr
    cl = read_csv(str(tmp_path / "cl.csv"))
    assert cl["time"][-1] == pytest.approx(10.0) and len(cl) == 1001
    assert max_diff(cl, simulate(layout.ssp_dir() / "Manipulator_corrected.ssp")) <= 1e-9


def _instance(tmp_path, name="cl"):
    md = read_model_description(str(FMU))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(FMU), str(tmp_path / name)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    return s, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("when", ["before setupExperiment", "after setupExperiment"])
def test_parameters_are_honoured_in_both_orders(built, tmp_path, when):
    s, vr = _instance(tmp_path)
    names = ["controller.t_switch", "plant.x0[2]"]
    values = [0.5, -2.0]
    if when == "before setupExperiment":
        s.setReal([vr[n] for n in names], values)
    s.setupExperiment(startTime=0.0)
    if when == "after setupExperiment":
        s.setReal([vr[n] for n in names], values)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert s.getReal([vr[n] for n in names]) == values
    assert s.getReal([vr["plant.x[2]"]]) == [-2.0]
    for k in range(50):
        s.doStep(k * 0.01, 0.01)
    got = s.getReal([vr[f"plant.x[{j}]"] for j in (1, 2, 3)])
    s.terminate()
    s.freeInstance()
    from ftmanip.master import parse_set

    want = simulate(layout.ssp_dir() / "Manipulator_corrected.ssp", stop_time=0.5, warn=lambda _: None,
                    overrides=[parse_set(f"{n}={v}") for n, v in zip(names, values)])
    assert got == [float(want[f"plant.x[{j}]"][-1]) for j in (1, 2, 3)]


def test_fmusim_start_value_is_honoured(built, tmp_path):
    out = tmp_path / "ts.csv"
    r = subprocess.run([str(require(FMUSIM)), "--interface-type", "cs", "--stop-time", "1", "--start-value",
                        "controller.t_switch", "0.5", "--output-file", str(out), str(FMU)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    from ftmanip.master import parse_set

    want = simulate(layout.ssp_dir() / "Manipulator_corrected.ssp", stop_time=1.0, warn=lambda _: None,
                    overrides=[parse_set("controller.t_switch=0.5")])
    assert max_diff(read_csv(str(out)), want) <= 1e-9 * 224   # fmusim's float-sum clock: ulps of u


def test_a_host_step_that_is_not_a_multiple_is_an_error(built, tmp_path):
    s, vr = _instance(tmp_path)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    status = s.dll.fmi2DoStep(s.component, 0.0, 1.5e-4, 1)
    assert status == 3
    s.freeInstance()
