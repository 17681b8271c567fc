"""The FMI 3.0 editions (``fmus/3.0/<Name>.fmu``) and FMI 3.0 components in our master.

1. Each edition is clean in fmpy's validation; its joint vectors are Float64 arrays of dimension 3
   with the FMI 2.0 edition's value references, units where the joints share one, and the FMI 2.0
   edition's dependencies at the level of variables.
2. Driven with the same inputs (``fmus/<Name>/<Name>_in.csv``), each edition's outputs are bit for
   bit the FMI 2.0 edition's.
3. FMU state: get, serialize, deserialize, set, and the run from there repeats bit for bit.
4. Bad input: the same statuses and messages as the FMI 2.0 edition (FMI 3.0 function names).
5. The master: the corrected system of FMI 3.0 editions, and mixed with FMI 2.0 ones, is bit for
   bit the FMI 2.0 run and the in-process reference; an SSP of the FMI 3.0 C Reference FMUs (arrays
   included) runs through ``ftmanip run`` and matches independent solutions.
"""

from __future__ import annotations

import ctypes
import math
import re
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from ftmanip.systems import inprocess
from ftmanip.build.project import FMU_NAMES, fmu3_path, fmu_path
from ftmanip.core.layout import fmu_dir
from ftmanip.master import simulate
from ftmanip.systems.inprocess import columns
from ftmanip.systems.scenarios import CORRECTED
from ftmanip.build.ssp import ssp3_path, ssp_path, validate_ssp
from hosts import REFERENCE_FMUS, require, run_cli

JOINTS = re.compile(r"^(.*)\[([123])\]$")


@pytest.fixture(scope="module")
def editions(built):
    return {name: (fmu_path(name), fmu3_path(name)) for name in FMU_NAMES}


# --- 1. the interface ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", FMU_NAMES)
def test_edition_is_valid_with_joint_arrays(editions, name):
    fmu2, fmu3 = editions[name]
    assert validate_fmu(str(fmu3)) == []
    md2, md3 = read_model_description(str(fmu2)), read_model_description(str(fmu3))
    assert (md3.fmiVersion, md3.coSimulation.modelIdentifier, md3.guid) == ("3.0", name, md2.guid)
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    vectors = {JOINTS.match(n).group(1) for n in v2 if JOINTS.match(n)}
    assert vectors, name
    for base in vectors:
        a = v3[base]
        elements = [v2[f"{base}[{j}]"] for j in (1, 2, 3)]
        assert a.type == "Float64" or (a.type, elements[0].type) in (("Int32", "Integer"), ("Boolean", "Boolean"))
        assert [int(d.start) for d in a.dimensions] == [3], base
        assert a.valueReference == elements[0].valueReference and a.causality == elements[0].causality
        units = {e.unit for e in elements if e.type == "Real"}
        if len(units) == 1 and None not in units:
            assert a.unit == units.pop(), base   # a shared unit is kept
        if a.start is not None:
            assert [float(x) for x in a.start.split()] == [float(e.start) for e in elements], base
    for n, v in v2.items():            # every scalar of the FMI 2.0 edition, unchanged
        if not JOINTS.match(n):
            assert (v3[n].valueReference, v3[n].causality, v3[n].unit) == (v.valueReference, v.causality, v.unit)
    # the same dependencies, at the level of variables
    base = lambda n: JOINTS.match(n).group(1) if JOINTS.match(n) else n  # noqa: E731
    deps2 = {}
    for o in md2.outputs:
        deps2.setdefault(base(o.variable.name), set()).update(base(d.name) for d in o.dependencies or [])
    deps3 = {o.variable.name: {d.name for d in o.dependencies or []} for o in md3.outputs}
    assert deps3 == deps2


# --- 2. same inputs, same outputs -----------------------------------------------------------------

def _drive(fmu, inputs, n_steps, h, state_at=None):
    """Outputs of ``fmu`` (either edition) at every communication point, the inputs of the _in.csv
    rows set before each step; with ``state_at`` the run is taken back there once (get state,
    serialize, go on, deserialize, set, go on again) and the repeated part is returned as well."""
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    try:
        fmi3 = md.fmiVersion.startswith("3.")
        cls = FMU3Slave if fmi3 else FMU2Slave
        s = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="x")
        s.instantiate()
        if fmi3:
            s.enterInitializationMode(startTime=0.0)
        else:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
        s.exitInitializationMode()
        var = {v.name: v for v in md.modelVariables}
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
        names = [n for n in inputs.dtype.names if n != "time"]
        if fmi3:
            groups = {}
            for n in names:
                m = JOINTS.match(n)
                groups.setdefault(m.group(1) if m else n, []).append(n)
            in_vr = [var[g].valueReference for g in groups]
            order = [n for g in groups.values() for n in g]
        else:
            in_vr, order = [var[n].valueReference for n in names], names
        out_vr = [v.valueReference for v in outs]
        n_out = sum(int(v.dimensions[0].start) if v.dimensions else 1 for v in outs) if fmi3 else len(outs)

        def read():
            return s.getFloat64(out_vr, n_out) if fmi3 else s.getReal(out_vr)

        def write(k):  # the input rows as a step function of time
            row = inputs[max(0, int(np.searchsorted(inputs["time"], k * h * (1 + 1e-12), side="right")) - 1)]
            vals = [float(row[n]) for n in order]
            s.setFloat64(in_vr, vals) if fmi3 else s.setReal(in_vr, vals)

        rows, again = [], []
        state = None
        for k in range(n_steps):
            write(k)
            rows.append(read())
            if k == state_at:
                st = s.getFMUState() if fmi3 else s.getFMUstate()
                blob = s.serializeFMUState(st) if fmi3 else s.serializeFMUstate(st)
                state = (k, blob)
            s.doStep(k * h, h)
        if state is not None:
            k0, blob = state
            st = s.deserializeFMUState(blob) if fmi3 else s.deserializeFMUstate(blob)
            s.setFMUState(st) if fmi3 else s.setFMUstate(st)
            for k in range(k0, n_steps):
                if k > k0:
                    write(k)
                again.append(read())
                s.doStep(k * h, h)
        s.terminate()
        s.freeInstance()
        return np.array(rows), np.array(again)
    finally:
        import shutil

        shutil.rmtree(unzipped, ignore_errors=True)


def _inputs(name):
    path = fmu_dir() / name / f"{name}_in.csv"
    return read_csv(str(path)) if path.is_file() else None


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_edition_outputs_are_the_fmi2_editions_bit_for_bit(editions, name):
    inputs = _inputs(name)
    if inputs is None:  # no inputs (the trajectory): driven by time alone
        inputs = np.zeros(1, dtype=[("time", float)])
    h, n = 1e-3, 300   # a multiple of every FMU's internal step (ClosedLoop: 1 ms)
    out2, _ = _drive(editions[name][0], inputs, n, h)
    out3, again3 = _drive(editions[name][1], inputs, n, h, state_at=n // 2)
    assert out2.shape == out3.shape and np.array_equal(out2, out3), name
    assert np.ptp(out3, axis=0).max() > 0  # the outputs move
    # 3. FMU state: taken back to step n/2 through serialization, the same values again
    assert np.array_equal(again3, out3[n // 2:]), name


# --- 4. bad input: same statuses and messages ----------------------------------------------------

def _bad_parameter(fmu, name, value):
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    log = []
    try:
        fmi3 = md.fmiVersion.startswith("3.")
        var = {v.name: v for v in md.modelVariables}
        if fmi3:
            s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=name, instanceName="x")
            s.instantiate(logMessage=lambda env, st, cat, msg: log.append((st, msg.decode())))
            s.setFloat64([var["m1"].valueReference], [value])
            s.enterInitializationMode(startTime=0.0)
            st = s.fmi3ExitInitializationMode(s.component)
        else:
            from fmpy.fmi1 import calloc, free
            from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                                   fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

            s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=name, instanceName="x")
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda c, inst, st, cat, msg: log.append((st, msg.decode())))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            s.instantiate(callbacks=cb)
            s.setupExperiment(startTime=0.0)
            s.setReal([var["m1"].valueReference], [value])
            s.enterInitializationMode()
            st = s.fmi2ExitInitializationMode(s.component)
        s.freeInstance()
        return st, log
    except Exception as exc:  # fmpy raises on error statuses: the status is in the exception
        return getattr(exc, "status", str(exc)), log
    finally:
        import shutil

        shutil.rmtree(unzipped, ignore_errors=True)


def test_bad_parameter_same_status_and_message(editions):
    st2, log2 = _bad_parameter(editions["Manipulator3DOF"][0], "Manipulator3DOF", -1.0)
    st3, log3 = _bad_parameter(editions["Manipulator3DOF"][1], "Manipulator3DOF", -1.0)
    assert st2 == st3 == 3, (st2, st3)       # fmi2Error / fmi3Error
    errors2 = [m for s, m in log2 if s == 3]
    errors3 = [m for s, m in log3 if s == 3]
    assert errors2 and errors2 == errors3
    assert "m1" in errors3[0] and "-1.0" in errors3[0]


def test_nonfinite_input_and_bad_value_references_fail_cleanly(editions):
    fmu = editions["Manipulator3DOF"][1]
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    log = []
    try:
        s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="Manipulator3DOF", instanceName="x")
        s.instantiate(logMessage=lambda env, st, cat, msg: log.append((st, msg.decode())))
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        f = s.dll
        vr = (ctypes.c_uint * 1)(md.modelVariables[1].valueReference)   # u, an array of 3
        vals = (ctypes.c_double * 3)(1.0, math.nan, 0.0)
        assert f.fmi3SetFloat64(s.component, vr, 1, vals, 3) == 0      # stored, checked at the step
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        st = f.fmi3DoStep(s.component, ctypes.c_double(0.0), ctypes.c_double(1e-3), ctypes.c_bool(True),
                          *map(ctypes.byref, flags), ctypes.byref(last))
        assert st == 3 and last.value == 0.0
        assert "input u[2] is not finite" in log[-1][1]
        out = (ctypes.c_double * 2)()
        assert f.fmi3GetFloat64(s.component, vr, 1, out, 2) == 3     # nValues does not match
        assert "nValues = 2" in log[-1][1]
        bad = (ctypes.c_uint * 1)(10_000)
        assert f.fmi3GetFloat64(s.component, bad, 1, out, 1) == 3
        assert "value reference 10000 is unknown" in log[-1][1]
        s.freeInstance()
    finally:
        import shutil

        shutil.rmtree(unzipped, ignore_errors=True)


# --- 5. the master ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def corrected2(built):
    return simulate(ssp_path("Manipulator_corrected"))


def test_fmi3_ssps_are_valid(built):
    for name in ("Manipulator_corrected", "Manipulator_encoder", "Manipulator_adrc"):
        assert validate_ssp(ssp3_path(name)) == [], name


def test_fmi3_corrected_system_is_the_fmi2_run_and_the_reference(corrected2):
    fmi3 = simulate(ssp3_path("Manipulator_corrected"))
    assert fmi3.dtype.names == corrected2.dtype.names
    assert all(np.array_equal(fmi3[n], corrected2[n]) for n in corrected2.dtype.names)
    ref = inprocess.simulate(CORRECTED)
    for col in columns(CORRECTED):
        assert np.array_equal(ref[col], fmi3[col]), col


@pytest.mark.parametrize("swap", ["plant", "controller"])
def test_mixed_editions_are_the_fmi2_run(corrected2, swap):
    fmu = {"plant": "Manipulator3DOF", "controller": "FiniteTimeController"}[swap]
    mixed = simulate(ssp_path("Manipulator_corrected"), replace={swap: fmu3_path(fmu)})
    assert all(np.array_equal(mixed[n], corrected2[n]) for n in corrected2.dtype.names)


# the FMI 3.0 C Reference FMUs: Dahlquist's x -> Feedthrough (scalars) -> StateSpace's u[1] (an
# element of an array input), StateSpace's A[3,3] bound from an SSV (an element of an array parameter)
SSD3 = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="Reference3"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="chain" description="FMI 3.0 C Reference FMUs: Dahlquist -> Feedthrough -> StateSpace">
    <ssd:Elements>
      <ssd:Component name="statespace" source="resources/StateSpace.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="u[1]" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/statespace.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="feedthrough" source="resources/Feedthrough.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="Float64_continuous_input" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="Float64_continuous_output" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="dahlquist" source="resources/Dahlquist.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors><ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/dahlquist.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="dahlquist" startConnector="x" endElement="feedthrough" endConnector="Float64_continuous_input"/>
      <ssd:Connection startElement="feedthrough" startConnector="Float64_continuous_output" endElement="statespace" endConnector="u[1]"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="2.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def _ssv(name, params):
    rows = "".join(f'    <ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>\n' for k, v in params.items())
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet version="1.0" name="' + name + '" '
            'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">\n  <ssv:Parameters>\n'
            + rows + "  </ssv:Parameters>\n</ssv:ParameterSet>\n")


K, A33 = 0.5, -2.0


@pytest.fixture(scope="module")
def reference3(tmp_path_factory):
    d = require(REFERENCE_FMUS / "fmi3")
    fmus = {m: require(d / f"{m}.fmu") for m in ("Dahlquist", "Feedthrough", "StateSpace")}
    path = tmp_path_factory.mktemp("ref3") / "Reference3.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", SSD3)
        z.writestr("resources/dahlquist.ssv", _ssv("dahlquist", {"k": K}))
        z.writestr("resources/statespace.ssv", _ssv("statespace", {"A[3,3]": A33}))
        for name, fmu in fmus.items():
            z.write(fmu, f"resources/{name}.fmu")
    return path


def test_fmi3_reference_fmus_through_ftmanip_run(reference3, tmp_path):
    assert validate_ssp(reference3) == []
    csv = tmp_path / "out.csv"
    run_cli(reference3, "--output", csv)
    r = read_csv(str(csv))
    t = r["time"]
    assert len(t) == 21 and {"statespace.y[1]", "statespace.y[2]", "statespace.y[3]"} <= set(r.dtype.names)
    x, ft = r["dahlquist.x"], r["feedthrough.Float64_continuous_output"]
    # Gauss-Seidel by the declared feedthrough: Feedthrough passes x of the same point
    assert np.array_equal(ft, x)
    # Dahlquist: forward Euler at its 0.1 s step with the bound k
    n = np.rint(t / 0.1).astype(int)
    np.testing.assert_allclose(x, (1 - K * 0.1) ** n, rtol=1e-13, atol=0)
    # StateSpace (A = I but A[3,3], B = C = D = I, x(0) = 0, u = (x_dahlquist, 2, 3)): y = x + u; its
    # own forward Euler at 1e-3 with u held over each 0.1 s step, solved here independently
    A = np.eye(3)
    A[2, 2] = A33
    xs, ys = np.zeros(3), []
    for k in range(len(t)):
        u = np.array([ft[k], 2.0, 3.0])
        ys.append(xs + u)
        for _ in range(100):
            xs = xs + 1e-3 * (A @ xs + u)
    ys = np.array(ys)
    for j in range(3):
        np.testing.assert_allclose(r[f"statespace.y[{j + 1}]"], ys[:, j], rtol=1e-9, atol=1e-12)
    assert ys[-1, 2] == pytest.approx(4.5, abs=0.05)  # x3' = -2 x3 + 3 settles at 1.5 (A[3,3] bound), y3 = x3 + 3
    assert r["statespace.y[1]"][0] == 1.0 and r["statespace.y[2]"][0] == 2.0 and r["statespace.y[3]"][0] == 3.0


def test_replace_takes_either_edition_in_the_cli(built, tmp_path):
    out = tmp_path / "mixed.csv"
    p = subprocess.run([sys.executable, "-m", "ftmanip.cli", "run", str(ssp3_path("Manipulator_corrected")),
                        "--replace", f"controller={fmu_path('FiniteTimeController')}", "--stop-time", "0.5",
                        "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    ref = simulate(ssp_path("Manipulator_corrected"), stop_time=0.5)
    got = read_csv(str(out))
    for n in ref.dtype.names:
        assert np.array_equal(got[n], ref[n]), n


# --- Ecos (the command line of the ecospy wheel) on the FMI 3.0 corrected SSP -----------------------

def test_ecos_cli_on_the_fmi3_ssp_agrees_with_our_jacobi_or_shows_its_own_error(built, tmp_path):
    """Measured with ecospy 0.7.2: Ecos loads the FMI 3.0 editions but treats every Float64 as a
    scalar (fmi3GetFloat64 with nValues = nValueReferences) and cannot bind an array element from an
    SSV; each such call gets fmi3Error from the FMU with the reason, and Ecos logs both.  When an
    Ecos handles arrays, its result must be our Jacobi master's."""
    import importlib.util
    import os
    from pathlib import Path

    spec = importlib.util.find_spec("ecospy")  # not imported: it needs libtbb loaded first
    if spec is None:
        require(Path("ecospy (pip install ecospy tbb)"))
    binary = os.path.join(os.path.dirname(spec.origin), "binaries", "ecos")
    require(Path(binary))
    loader = "/lib64/ld-linux-x86-64.so.2"  # the wheel ships the binary without its executable bit
    env = dict(os.environ, LD_LIBRARY_PATH=os.path.join(sys.prefix, "lib"),  # libtbb from the tbb wheel
               TMPDIR=str(tmp_path))  # Ecos unpacks the SSP there
    p = subprocess.run([loader, binary, "simulate", "--path", str(ssp3_path("Manipulator_corrected")),
                        "--stepSize", "0.001", "--stopTime", "0.05", "--parameterSet", "default", "--noParallel",
                        "--logLevel", "debug"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    if "does not match the 3 elements" in out:     # Ecos' own limitation, shown by its log
        assert "Error fmi3GetFloat64: nValues = 1 does not match the 3 elements of the 1 variable(s) given" in out
        assert "No variable named 'x0[1]' of type real registered for instance 'plant'" in out
        return
    ours = simulate(ssp3_path("Manipulator_corrected"), stop_time=0.05, algorithm="jacobi")
    got = read_csv(str(tmp_path / "Manipulator_corrected.csv"))
    for j in (1, 2, 3):
        np.testing.assert_allclose(got["plant::x"][:, j - 1], ours[f"plant.x[{j}]"], rtol=0, atol=1e-10)


def test_each_fmi_version_words_its_own_messages(tmp_path):
    """The slave takes the FMI calls its messages name from its version's table (slave.FMI2_CALLS,
    or FMI3_CALLS behind ftmanip.fmi.fmi3.Instance): the same roles, each an API name of its version,
    and the FMI 3.0 Instance's messages name FMI 3.0 calls only, with no rewriting of FMI 2.0 text."""
    from ftmanip.fmi import fmi3, slave
    from ftmanip.build.fmu3 import slave_class

    assert slave.FMI2_CALLS.keys() == slave.FMI3_CALLS.keys()
    assert all(n.startswith("fmi2") for n in slave.FMI2_CALLS.values())
    assert all(n.startswith("fmi3") for n in slave.FMI3_CALLS.values())
    assert not hasattr(fmi3, "_RENAMES")
    cls = slave_class(fmu_dir() / "Manipulator3DOF" / "Manipulator3DOF.py")
    two = cls(instance_name="two", resources=str(tmp_path), visible=False)
    three = fmi3.Instance(cls, "three", str(tmp_path))
    assert two.fmi_calls is slave.FMI2_CALLS and three.slave.fmi_calls is slave.FMI3_CALLS
    for s in (two, three.slave):
        s.do_step(0.0, 0.1)
        s.setup_experiment(math.nan)
        s.get_real([999])
    msgs2 = [m.msg for m in two.log_queue]
    msgs3 = [m for _, _, m in three.drain()]
    assert msgs2 == ["doStep at t=0.0 called before initialization finished (state: instantiated); call "
                     "fmi2EnterInitializationMode and fmi2ExitInitializationMode first",
                     "fmi2SetupExperiment: startTime = nan is out of range: must be finite",
                     "fmi2GetReal: value reference(s) [999] unknown (this FMU has 0 to "
                     f"{len(cls.spec().rows) - 1})"]
    assert msgs3 == ["doStep at t=0.0 called before initialization finished (state: instantiated); call "
                     "fmi3EnterInitializationMode and fmi3ExitInitializationMode first",
                     "fmi3EnterInitializationMode: startTime = nan is out of range: must be finite",
                     "fmi3GetFloat64: value reference(s) [999] unknown (this FMU has 0 to "
                     f"{len(cls.spec().rows) - 1})"]
