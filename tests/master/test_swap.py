"""Swap and parametrize from the command line (``ftmanip run --replace/--set/--set-file/
--no-feedthrough/--describe``) and the record of what ran."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy.util import read_csv

from ftmanip.core import layout
from hosts import REFERENCE_FMUS, require

CORRECTED = layout.ssp_dir() / "Manipulator_corrected.ssp"
BASELINE = layout.ssp_dir() / "Manipulator_baseline.ssp"


def ftmanip(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "ftmanip.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def one_line(r, code=1):
    """The error: one line, after any one-line warnings."""
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == code and lines and "Traceback" not in r.stderr, r.stderr
    assert all(ln.startswith("ftmanip: warning: ") for ln in lines[:-1]), r.stderr
    return lines[-1]


def test_replacing_the_controller_equals_the_baseline_ssp(built, tmp_path):
    """Our corrected SSP with the baseline FMU swapped in is ssp/Manipulator_baseline.ssp: the
    parameters the new FMU declares are kept (the shared observer, hold and limits), the rest are
    listed, and the results are identical."""
    r = ftmanip("run", CORRECTED, "--replace", f"controller={layout.fmu_dir() / 'ComputedTorqueController.fmu'}",
                "--stop-time", "1", "--output", tmp_path / "swapped.csv")
    assert r.returncode == 0, r.stderr
    assert "parameter(s) of the old component not bound" in r.stderr and "beta0" in r.stderr
    b = ftmanip("run", BASELINE, "--stop-time", "1", "--output", tmp_path / "baseline.csv")
    assert b.returncode == 0, b.stderr
    got, want = read_csv(str(tmp_path / "swapped.csv")), read_csv(str(tmp_path / "baseline.csv"))
    assert got.dtype.names == want.dtype.names
    for c in want.dtype.names:
        assert np.array_equal(got[c], want[c]), c
    record = json.loads((tmp_path / "swapped.csv.json").read_text())
    assert record["components"]["controller"]["model"] == "ComputedTorqueController"
    assert record["components"]["controller"]["fmu"].endswith("ComputedTorqueController.fmu")
    assert record["stop_time"] == 1.0 and record["algorithm"] == "gauss-seidel"


def test_replacing_with_an_fmu_that_lacks_the_connectors_fails_clearly(built, tmp_path):
    feedthrough = require(REFERENCE_FMUS) / "Feedthrough.fmu"
    r = ftmanip("run", CORRECTED, "--replace", f"trajectory={feedthrough}", "--output", tmp_path / "x.csv")
    line = one_line(r)
    assert "--replace trajectory=" in line and "connection(s) the new FMU cannot take" in line
    assert "trajectory.xd[1] -> controller.xd[1]: Feedthrough.fmu has no output 'xd[1]'" in line
    assert not (tmp_path / "x.csv").exists()


def test_set_overrides_with_origin_and_range(built, tmp_path):
    r = ftmanip("run", "--describe", "--set", "plant.m1=1.2", "--set", "plant.m2=1.2")
    assert r.returncode == 0, r.stderr
    assert "| plant | m1 | 1.2 | --set |" in r.stdout
    assert "| controller | m1 | 1.0 | SSV resources/controller.ssv |" in r.stdout
    assert "| plant | friction_viscous[1] | 0.0 | SSV resources/plant.ssv |" in r.stdout
    assert one_line(ftmanip("run", "--set", "plant.mass=2", "--output", tmp_path / "x.csv")).endswith(
        "--set plant.mass: resources/Manipulator3DOF.fmu has no variable 'mass'")
    assert "is out of the FMU's range [0, 1e+06]" in one_line(
        ftmanip("run", "--set", "plant.m1=-1", "--output", tmp_path / "x.csv"))
    assert "expected component.variable=value" in one_line(
        ftmanip("run", "--set", "m1", "--output", tmp_path / "x.csv"), 1)
    assert not (tmp_path / "x.csv").exists()


def test_heavier_links_change_the_run_and_are_recorded(built, tmp_path):
    ssv = tmp_path / "heavier.ssv"
    ssv.write_text(textwrap.dedent("""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssv:ParameterSet version="1.0" name="heavier" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
          <ssv:Parameters>
            <ssv:Parameter name="plant.m2"><ssv:Real value="1.2"/></ssv:Parameter>
            <ssv:Parameter name="plant.m3"><ssv:Real value="1.2"/></ssv:Parameter>
          </ssv:Parameters>
        </ssv:ParameterSet>
        """))
    r = ftmanip("run", "--set-file", ssv, "--set", "plant.m1=1.2", "--stop-time", "0.5", "--output", tmp_path / "h.csv")
    assert r.returncode == 0, r.stderr
    assert ftmanip("run", "--stop-time", "0.5", "--output", tmp_path / "n.csv").returncode == 0
    heavy, nominal = read_csv(str(tmp_path / "h.csv")), read_csv(str(tmp_path / "n.csv"))
    # at t = 0 the energy is (m1 + m2 + m3) g x1 (v0 = 0): the plant ran with the heavier links
    assert heavy["plant.energy"][0] == pytest.approx(nominal["plant.energy"][0] * 3.6 / 3.0, rel=1e-12)
    assert np.max(np.abs(heavy["plant.x[2]"] - nominal["plant.x[2]"])) > 1e-6
    record = json.loads((tmp_path / "h.csv.json").read_text())
    assert record["parameters"]["plant"]["m1"] == {"value": 1.2, "from": "--set"}
    assert record["parameters"]["plant"]["m2"] == {"value": 1.2, "from": "SSV heavier.ssv"}
    assert "plant.m1=1.2 (--set)" in record["overrides"]


PLAIN_PLANT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class PlainPlant(Fmi2Slave):
    """Three decoupled joints x'' = u / m - g0 (joint 1: g0 = 9.81), written with plain pythonfmu:
    no ftmanip glue, and (like every plain pythonfmu FMU) no declared output dependencies."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = [-1.047, -3.14, 1.047]
        self.v = [0.0, 0.0, 0.0]
        self.u = [0.0, 0.0, 0.0]
        self.mass = [3.0, 0.05, 0.02]
        for j in range(3):
            self.register_variable(Real(f"x[{j + 1}]", causality=Fmi2Causality.output,
                                        getter=lambda j=j: self.x[j]))
            self.register_variable(Real(f"u[{j + 1}]", causality=Fmi2Causality.input,
                                        getter=lambda j=j: self.u[j], setter=lambda value, j=j: self.u.__setitem__(j, value)))

    def do_step(self, current_time, step_size):
        for j in range(3):
            a = self.u[j] / self.mass[j] - (9.81 if j == 0 else 0.0)
            self.x[j] += step_size * self.v[j]
            self.v[j] += step_size * a
        return True
'''


@pytest.fixture(scope="module")
def plain_plant(tmp_path_factory):
    d = tmp_path_factory.mktemp("plain")
    (d / "PlainPlant.py").write_text(PLAIN_PLANT)
    r = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(d / "PlainPlant.py"), "-d", str(d)],
                       capture_output=True, text=True, timeout=300, cwd=d)
    assert r.returncode == 0, r.stderr
    return d / "PlainPlant.fmu"


def test_fmu_without_declared_dependencies(built, plain_plant, tmp_path):
    """FMI 2.0 reads no dependencies as all: Gauss-Seidel refuses the loop and says what to do;
    --algorithm jacobi runs it; --no-feedthrough runs it Gauss-Seidel with a warning."""
    args = ["run", CORRECTED, "--replace", f"plant={plain_plant}", "--stop-time", "0.05"]
    line = one_line(ftmanip(*args, "--output", tmp_path / "gs.csv"))
    assert "algebraic loop" in line and "plant declare(s) no output dependencies" in line
    assert "--algorithm jacobi" in line and "--no-feedthrough COMPONENT" in line
    j = ftmanip(*args, "--algorithm", "jacobi", "--output", tmp_path / "j.csv")
    assert j.returncode == 0, j.stderr
    d = ftmanip(*args, "--no-feedthrough", "plant", "--output", tmp_path / "nf.csv")
    assert d.returncode == 0, d.stderr
    assert "that is your declaration, not the FMU's" in d.stderr
    assert "parameter(s) of the old component not bound" in d.stderr and "is not connected" not in d.stderr
    jac, gs = read_csv(str(tmp_path / "j.csv")), read_csv(str(tmp_path / "nf.csv"))
    # Gauss-Seidel gives the plant u(t_k) from x(t_k); Jacobi a step late: the first command differs
    assert gs["controller.u[1]"][0] == jac["controller.u[1]"][0]
    assert np.max(np.abs(gs["plant.x[1]"] - jac["plant.x[1]"])) > 0
