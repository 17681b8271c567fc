"""Tests of the shared FMI glue (ftmanip.fmi): a toy damped mass-spring FMU built with
ftmanip.build.fmu and run through fmpy. Module-scoped builds keep this fast (~few s)."""
import ctypes
import math
import random
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,  # noqa: E402
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)

import ftmanip  # noqa: E402
from ftmanip.build.fmu import build_fmu, compute_build_id  # noqa: E402
from ftmanip.build.validate import validate_fmu  # noqa: E402

TOY_SRC = '"""Toy slave for the ftmanip FMI glue: damped mass-spring with a first-order force actuator."""\nimport math\n\nfrom pythonfmu import DefaultExperiment\n\nfrom ftmanip.fmi.slave import FtSlave, Var, vec, check_range\n\n\nclass MassSpring(FtSlave):\n    description = "Damped mass-spring m x\'\' = Fa - k x - d x\', actuator lag tau Fa\' = F - Fa"\n    author = "ftmanip"\n    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)\n\n    VARIABLES = [\n        Var("m", "parameter", start=1.0, unit="kg", min=1e-9, description="mass"),\n        Var("k", "parameter", start=4.0, unit="N/m", min=0.0, description="spring stiffness"),\n        Var("d", "parameter", start=0.4, unit="N.s/m", min=0.0, description="damping"),\n        Var("tau", "parameter", start=0.05, unit="s", min=0.0, description="actuator time constant"),\n        Var("x0", "parameter", start=0.1, unit="m", description="initial position"),\n        Var("v0", "parameter", start=0.0, unit="m/s", description="initial velocity"),\n        Var("F", "input", start=0.0, unit="N", description="commanded force"),\n        Var("x", "output", unit="m", description="position"),\n        Var("v", "output", unit="m/s", description="velocity"),\n        *vec("y", 2, "output", unit="N", description="y[{i}]: 1 spring force, 2 damper force"),\n        Var("Fnet", "output", unit="N", description="F - k x - d v (direct feedthrough of F)"),\n        Var("nsteps", "output", start=0, description="number of doSteps taken"),\n    ]\n    FEEDTHROUGH = {"Fnet": ["F"]}\n    INITIAL_DEPENDENCIES = {"x": ["x0"], "v": ["v0"], "y[1]": ["k", "x0"], "y[2]": ["d", "v0"],\n                            "Fnet": ["F", "k", "d", "x0", "v0"]}\n\n    def setup(self):\n        g = self.get\n        check_range("tau", g("tau"), 0.0, 10.0)\n        self.m, self.k, self.d, self.tau = g("m"), g("k"), g("d"), g("tau")\n        self.xs = [g("x0"), g("v0"), 0.0]          # x, v, actuator force Fa (internal state)\n        self.n = 0\n        self._publish()\n\n    def _publish(self):\n        x, v, fa = self.xs\n        vals, VR = self.values, self.VR\n        vals[VR.x] = x\n        vals[VR.v] = v\n        vals[VR.y[0]] = self.k * x\n        vals[VR.y[1]] = self.d * v\n        vals[VR.nsteps] = self.n\n        self.compute_outputs()\n\n    def compute_outputs(self):\n        vals, VR = self.values, self.VR\n        vals[VR.Fnet] = vals[VR.F] - self.k * vals[VR.x] - self.d * vals[VR.v]\n\n    def step(self, t, h):\n        F = self.values[self.VR.F]\n        x, v, fa = self.xs\n        m, k, d, tau = self.m, self.k, self.d, self.tau\n        # semi-implicit Euler, 4 substeps\n        hs = h / 4\n        for _ in range(4):\n            fa = F if tau == 0.0 else fa + hs * (F - fa) / tau\n            v = v + hs * (fa - k * x - d * v) / m\n            x = x + hs * v\n        self.xs = [x, v, fa]\n        self.n += 1\n        self._publish()\n\n    def get_internal_state(self):\n        return {"xs": list(self.xs), "n": self.n, "p": [self.m, self.k, self.d, self.tau]}\n\n    def set_internal_state(self, s):\n        self.xs = list(s["xs"])\n        self.n = s["n"]\n        self.m, self.k, self.d, self.tau = s["p"]\n'

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


class Log:
    """fmi2 logger that records (status, message)."""

    def __init__(self):
        self.msgs = []
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: _libc.calloc(n, s))
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: _libc.free(p))

    def _log(self, env, name, status, cat, msg):
        self.msgs.append((status, msg.decode().replace("%%", "%")))

    def text(self, status=None):
        return "\n".join(m for s, m in self.msgs if status is None or s == status)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    d = tmp_path_factory.mktemp("toy")
    script = d / "MassSpring.py"
    script.write_text(TOY_SRC)
    fmu = build_fmu(script, d / "out")
    md = read_model_description(str(fmu))
    return fmu, md, extract(str(fmu), str(d / "x")), {v.name: v.valueReference for v in md.modelVariables}


def slave(toy, name="s", logging=True):
    fmu, md, unz, _ = toy
    log = Log()
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(callbacks=log.cb, loggingOn=logging)
    s._log = log
    return s


def init(s, **params):
    vr = s._vr
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in params.items():
        s.setReal([vr[k]], [v])
    s.exitInitializationMode()


def status_of(f, *a):
    try:
        f(*a)
        return 0
    except Exception as e:  # fmpy raises FMICallException for status > warning
        return getattr(e, "status", -1)


@pytest.fixture
def mk(toy):
    made = []

    def make(name="s", logging=True):
        s = slave(toy, name, logging)
        s._vr = toy[3]
        made.append(s)
        return s
    yield make
    for s in made:
        try:
            s.freeInstance()
        except Exception:
            pass


OUTS = ["x", "v", "y[1]", "y[2]", "Fnet"]


def test_toy_builds_with_complete_model_description(toy):
    fmu, md, unz, vr = toy
    assert fmu.exists() and fmu.name == "MassSpring.fmu"
    names = zipfile.ZipFile(fmu).namelist()
    assert "resources/ftmanip/__init__.py" in names and "resources/ftmanip/fmi/slave.py" in names
    assert "binaries/linux64/MassSpring.so" in names and "binaries/linux64/pythonfmu-export.so" in names
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    de = md.defaultExperiment
    assert tuple(float(x) for x in (de.startTime, de.stopTime, de.stepSize)) \
        == (0.0, 10.0, 1e-3)
    units = {u.name for u in md.unitDefinitions}
    assert {"kg", "N/m", "N.s/m", "m", "m/s", "N", "s"} <= units
    v = {x.name: x for x in md.modelVariables}
    assert v["m"].causality == "parameter" and v["m"].variability == "fixed" and float(v["m"].min) == 1e-9
    assert v["y[2]"].unit == "N" and v["y[1]"].causality == "output"
    assert v["nsteps"].type == "Integer" and v["nsteps"].variability == "discrete"
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert deps["x"] == [] and deps["Fnet"] == ["F"]          # plant: none; feedthrough: declared
    init_deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.initialUnknowns}
    assert init_deps["y[1]"] == ["k", "x0"]
    # the baked build id equals the one of the sources in this checkout
    bid = zipfile.ZipFile(fmu).read("resources/ftmanip/_fmu_build_id.txt").decode().strip()
    assert bid == compute_build_id(Path(ftmanip.__file__).parent)
    assert bid.startswith(ftmanip.__version__ + "+")


def test_fmpy_validate_clean(toy):
    from fmpy.validation import validate_fmu as fmpy_validate
    assert fmpy_validate(str(toy[0])) == []
    assert validate_fmu(toy[0]) == []
    exe = shutil.which("fmpy") or str(Path(sys.executable).with_name("fmpy"))
    out = subprocess.run([exe, "validate", str(toy[0])], capture_output=True, text=True)
    assert "No problems found" in out.stdout, out.stdout + out.stderr


def test_fmutool_check_exit_0(toy):
    exe = shutil.which("fmutool") or str(Path(sys.executable).with_name("fmutool"))
    r = subprocess.run([exe, "-input", str(toy[0]), "-check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "compliant with FMI-2.0" in r.stdout + r.stderr


def test_validate_reports_broken_fmu(toy, tmp_path):
    bad = tmp_path / "MassSpring.fmu"
    with zipfile.ZipFile(toy[0]) as zin, zipfile.ZipFile(bad, "w") as zout:
        for it in zin.infolist():
            data = zin.read(it.filename)
            if it.filename == "modelDescription.xml":
                data = re.sub(rb'<Unit name="kg">.*?</Unit>', b"", data, flags=re.S)
            zout.writestr(it, data)
    f = validate_fmu(bad)
    assert any('unit "kg"' in x for x in f)


def test_run_and_feedthrough(mk):
    s = mk()
    init(s)
    vr = s._vr
    assert s.getReal([vr[n] for n in OUTS]) == [0.1, 0.0, 0.4, 0.0, -0.4]
    s.setReal([vr["F"]], [1.0])
    assert s.getReal([vr["Fnet"]]) == [1.0 - 0.4]      # direct feedthrough seen before doStep
    for i in range(100):
        s.doStep(i * 1e-3, 1e-3)
    assert s.getInteger([vr["nsteps"]]) == [100]
    x = s.getReal([vr["x"]])[0]
    assert 0.1 < x < 0.101


def test_bad_parameter_gives_error_status_and_message(mk):
    for logging in (True, False):
        s = mk("bad", logging)
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([s._vr["m"]], [-2.5])
        assert status_of(s.exitInitializationMode) == 3          # fmi2Error, not fmi2Fatal
        txt = s._log.text(3)
        assert "m = -2.5" in txt and "[1e-09, inf]" in txt
        assert status_of(s.doStep, 0.0, 1e-3) == 3               # stays in error state
    # a ValueError raised by setup() itself (tau range checked in the slave)
    s = mk("tau")
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([s._vr["tau"]], [20.0])
    assert status_of(s.exitInitializationMode) == 3
    assert "tau = 20.0" in s._log.text(3) and "[0, 10]" in s._log.text(3)


def test_nan_input_gives_error_naming_time_and_variable(mk):
    s = mk()
    init(s)
    vr = s._vr
    for i in range(3):
        s.doStep(i * 0.01, 0.01)
    before = s.getReal([vr[n] for n in OUTS])
    s.setReal([vr["F"]], [math.nan])
    assert status_of(s.doStep, 0.03, 0.01) == 3
    assert "t=0.03" in s._log.text(3) and "input F" in s._log.text(3)
    assert s.getReal([vr["x"], vr["v"]]) == before[:2]           # state untouched


def test_non_finite_state_gives_error(mk):
    s = mk()
    init(s)
    s.setReal([s._vr["F"]], [1e308])
    st = 0
    for i in range(50):
        st = status_of(s.doStep, i * 1.0, 1.0)
        if st:
            break
    assert st == 3 and "became non-finite" in s._log.text(3)


def test_do_step_before_init_is_error_not_crash(mk):
    s = mk()
    assert status_of(s.doStep, 0.0, 1e-3) == 3
    assert "before initialization" in s._log.text(3)
    init(s)                                   # the instance is still usable afterwards
    assert status_of(s.doStep, 0.0, 1e-3) == 0


def _run(s, n, t0):
    out = []
    vr = s._vr
    for i in range(n):
        s.setReal([vr["F"]], [math.sin(0.37 * (t0 + i))])
        s.doStep((t0 + i) * 1e-3, 1e-3)
        out.append(s.getReal([vr[n] for n in OUTS]))
    return out


def test_state_restore_is_bit_identical(mk):
    s = mk()
    init(s, tau=0.02, d=0.1)
    _run(s, 37, 0)
    st = s.getFMUstate()
    ser = s.serializeFMUstate(st)
    a = _run(s, 100, 37)
    s.setFMUstate(st)
    b = _run(s, 100, 37)
    st2 = s.deSerializeFMUstate(ser)
    s.setFMUstate(st2)
    c = _run(s, 100, 37)
    assert a == b == c                      # float == is bit equality here (no NaNs)
    # and into a fresh instance of the same FMU
    s2 = mk("other")
    init(s2)
    st3 = s2.deSerializeFMUstate(ser)
    s2.setFMUstate(st3)
    assert _run(s2, 100, 37) == a
    for x in (st, st2):
        s.freeFMUstate(x)
    s2.freeFMUstate(st3)


def test_json_float_roundtrip_is_exact():
    import json
    import struct
    rnd = random.Random(1)
    xs = [struct.unpack("d", struct.pack("Q", rnd.getrandbits(64)))[0] for _ in range(20000)]
    xs = [x for x in xs if math.isfinite(x)] + [5e-324, 1.7976931348623157e308, -0.0, 0.1]
    ys = json.loads(json.dumps(xs))
    assert [struct.pack("d", x) for x in xs] == [struct.pack("d", y) for y in ys]


def test_two_instances_in_one_process_are_independent(mk):
    a, b = mk("a"), mk("b")
    init(a, k=4.0)
    init(b, k=9.0)
    vr = a._vr
    for i in range(200):
        a.doStep(i * 1e-3, 1e-3)
        b.doStep(i * 1e-3, 1e-3)
    xa, xb = a.getReal([vr["x"]])[0], b.getReal([vr["x"]])[0]
    assert xa != xb
    c = mk("c")
    init(c, k=4.0)
    for i in range(200):
        c.doStep(i * 1e-3, 1e-3)
    assert c.getReal([vr["x"]])[0] == xa


def test_mismatched_bundled_copy_fails_instantiation(tmp_path, toy):
    pkg = tmp_path / "pkg" / "ftmanip"
    shutil.copytree(Path(ftmanip.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    init_py = pkg / "__init__.py"
    init_py.write_text(re.sub(r'__version__ = "[^"]+"', '__version__ = "0.0.0.dev7"', init_py.read_text()))
    script = tmp_path / "MassSpringOld.py"
    script.write_text(TOY_SRC.replace("class MassSpring(", "class MassSpringOld("))
    fmu = build_fmu(script, tmp_path / "out", package_dir=pkg)
    md = read_model_description(str(fmu))
    log = Log()
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "x")),
                  modelIdentifier="MassSpringOld", instanceName="old")
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(callbacks=log.cb, loggingOn=False)
    txt = log.text()
    expected_old = compute_build_id(pkg)
    assert expected_old.startswith("0.0.0.dev7+")
    assert expected_old in txt and ftmanip.__version__ + "+" in txt and "mismatch" in txt
    s.freeLibrary()


def test_bundled_copy_used_when_nothing_imported(toy, tmp_path):
    code = f"""
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description({str(toy[0])!r})
s = FMU2Slave(guid=md.guid, unzipDirectory={str(toy[2])!r}, modelIdentifier='MassSpring', instanceName='i')
assert 'ftmanip' not in sys.modules
s.instantiate()
print(sys.modules['ftmanip'].__file__)
s.freeInstance()
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith(str(Path(toy[2]) / "resources" / "ftmanip"))


def test_simulate_fmu_with_start_values(toy):
    from fmpy import simulate_fmu
    r = simulate_fmu(str(toy[0]), stop_time=0.5, start_values={"k": 10.0, "x0": 0.2},
                     output=["x", "y[1]"])
    assert r["x"][0] == 0.2 and r["y[1]"][0] == pytest.approx(2.0)
    assert r["time"][-1] == pytest.approx(0.5)


def test_different_fmus_coexist_and_share_the_bundled_copy(toy, tmp_path, mk):
    script = tmp_path / "MassSpringB.py"
    script.write_text(TOY_SRC.replace("class MassSpring(", "class MassSpringB("))
    fmu_b = build_fmu(script, tmp_path / "out")
    md = read_model_description(str(fmu_b))
    log = Log()
    b = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_b), str(tmp_path / "x")),
                  modelIdentifier="MassSpringB", instanceName="b")
    b.instantiate(callbacks=log.cb, loggingOn=True)   # same build id -> accepted
    b._vr = toy[3]
    a = mk("a")
    init(a)
    init(b)
    assert _run(a, 50, 0) == _run(b, 50, 0)
    b.terminate()
    b.freeInstance()


def _fast_path(s):
    lib = ctypes.CDLL(s.dll._name)
    lib.ftmanipFastPath.argtypes = [ctypes.c_void_p]
    return lib.ftmanipFastPath(s.component)


def test_fast_path_is_used_and_survives_reset(mk):
    """The shim calls the Python slave directly for get/set/doStep; fmi2Reset hands it the new
    slave that pythonfmu creates, and the reset instance runs exactly like a fresh one."""
    s = mk("r")
    assert _fast_path(s) == 1
    init(s, tau=0.02)
    a = _run(s, 50, 0)
    s.reset()
    assert _fast_path(s) == 1
    init(s, tau=0.02)
    assert _run(s, 50, 0) == a
    assert status_of(s.doStep, 0.05, -1.0) in (0, 2, 3)   # no crash on odd input either


_NO_FAST_PATH = r'''
import json, math, sys
sys.path.insert(0, {tests!r})
import test_fmi_glue as g
from fmpy import read_model_description
md = read_model_description({fmu!r})
s = g.slave(({fmu!r}, md, {unz!r}, None), "np")
s._vr = {{v.name: v.valueReference for v in md.modelVariables}}
g.init(s, tau=0.02)
run = g._run(s, 50, 0)
s.setReal([s._vr["F"]], [math.nan])
st = g.status_of(s.doStep, 0.05, 1e-3)
print(json.dumps({{"fast": g._fast_path(s), "run": run, "nan_status": st, "log": s._log.text(3)}}))
'''


def test_fast_path_off_gives_the_same_results(toy, mk):
    """FTMANIP_FMI_FASTPATH=0 routes every call through pythonfmu: same values (bit for bit), same
    statuses, same messages."""
    import json
    import os

    fmu, md, unz, _ = toy
    code = _NO_FAST_PATH.format(tests=str(Path(__file__).parent), fmu=str(fmu), unz=str(unz))
    env = dict(os.environ, FTMANIP_FMI_FASTPATH="0")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    s = mk("np")
    init(s, tau=0.02)
    assert out["fast"] == 0 and _fast_path(s) == 1
    assert out["run"] == _run(s, 50, 0)          # JSON round-trips floats exactly
    s.setReal([s._vr["F"]], [math.nan])
    assert out["nan_status"] == status_of(s.doStep, 0.05, 1e-3) == 3
    assert out["log"] == s._log.text(3) and "input F" in out["log"]


def test_blocks_of_value_references_behave_like_single_ones(mk):
    """Consecutive value references take the shim's block path (get_span / set_span):
    same values, same refresh of feedthrough outputs, same refusals as one by one."""
    s = mk("blk")
    init(s)
    vr = s._vr
    block = [vr[n] for n in OUTS]                       # x, v, y[1], y[2], Fnet: consecutive
    assert block == list(range(block[0], block[0] + 5))
    s.setReal([vr["F"]], [2.0])
    assert s.getReal(block) == [s.getReal([i])[0] for i in block]
    assert s.getReal([vr["Fnet"]]) == [2.0 - 0.4]       # refreshed through the block read too
    s.doStep(0.0, 1e-3)
    assert s.getReal(block)[4] == s.getReal([vr["Fnet"]])[0]
    # a block with an Integer in it, one beyond the last variable, a parameter while stepping
    assert status_of(s.getReal, [vr["Fnet"], vr["nsteps"]]) == 3
    assert "nsteps is of type Integer" in s._log.text(3)
    assert status_of(s.getReal, [vr["nsteps"] + 1]) == 3
    assert f"value reference(s) [{vr['nsteps'] + 1}] unknown" in s._log.text(3)
    assert status_of(s.setReal, [vr["v0"], vr["F"]], [0.0, 1.0]) == 3
    assert "v0 (parameter) cannot be set in state stepping" in s._log.text(3)
    assert status_of(s.setReal, [9999], [0.0]) == 3
    assert "value reference 9999 is unknown" in s._log.text(3)
    assert status_of(s.setInteger, [vr["F"]], [1]) == 3
    assert "F is of type Real; set it with fmi2SetReal" in s._log.text(3)


def test_non_finite_computed_output_is_an_error_when_read(mk):
    s = mk("inf")
    init(s)
    s.setReal([s._vr["F"]], [math.inf])
    assert status_of(s.getReal, [s._vr["Fnet"]]) == 3
    assert "Fnet is not finite" in s._log.text(3)
