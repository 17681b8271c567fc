"""The three built FMUs (fmus/*.fmu) through fmpy: accuracy, contract, state, robustness, validation.

Everything goes through fmpy's FMU2Slave / simulate_fmu / CLI on the FMUs of the session fixture
``built``. The slow parts (CLI runs, 1000 instantiate cycles, the bundled-copy mismatch) run as
subprocesses started together at module start (only those the selected tests need) and are
collected by the tests at the end of the file.
"""
import copy
import json
import math
import os
import queue
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi1 import calloc, free  # noqa: E402

from ftmanip.core import layout  # noqa: E402
from ftmanip.build.project import fmu_path  # noqa: E402
from ftmanip.models.finite_time import ControllerParams, FiniteTimeController as Law  # noqa: E402
from ftmanip.models.dynamics import ManipulatorModel  # noqa: E402
from ftmanip.build import readme as rd  # noqa: E402
from ftmanip.systems.scenarios import CORRECTED  # noqa: E402
from ftmanip.build.project import FMU_NAMES  # noqa: E402
from ftmanip.systems.catalogue import SYSTEMS  # noqa: E402

PLANT, CTRL, TRAJ = "Manipulator3DOF", "FiniteTimeController", "ReferenceTrajectory"
CT, ENC, CL = "ComputedTorqueController", "Encoder", "ClosedLoop"
PID, ADRC = "ComputedTorquePIDController", "ADRCController"
CONTROLLERS = (CTRL, CT, PID, ADRC)   # same inputs: x, xd, vd, ad
NAMES = (PLANT, CTRL, TRAJ)           # the paper's three, for the tests specific to them
ALL = tuple(FMU_NAMES)                # every FMU, for the tests every FMU must pass
assert set(NAMES) <= set(ALL)
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
PY = sys.executable
BIN = Path(sys.executable).parent

X = [f"x[{j}]" for j in (1, 2, 3)]
V = [f"v[{j}]" for j in (1, 2, 3)]
U = [f"u[{j}]" for j in (1, 2, 3)]
REF = [f"{n}[{j}]" for n in ("xd", "vd", "ad") for j in (1, 2, 3)]
CTRL_IN = X + REF
CTRL_OUT = [f"{n}[{j}]" for n in ("u", "tau", "x_hat", "v_hat", "taud_hat", "s", "omega") for j in (1, 2, 3)]
PLANT_OUT = X + V + [f"tau_d[{j}]" for j in (1, 2, 3)] + ["energy"]


# ------------------------------------------------------------------------------------ fmpy glue
class Log:
    """fmi2 logger recording (status, message); the FMUs escape '%' as '%%'."""

    def __init__(self):
        self.msgs = []
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _log(self, env, name, status, cat, msg):
        self.msgs.append((status, msg.decode("utf-8", "replace").replace("%%", "%")))

    def text(self, min_status=0):
        return "\n".join(m for s, m in self.msgs if s >= min_status)


def status_of(f, *a, **kw):
    try:
        f(*a, **kw)
        return OK
    except Exception as e:  # fmpy raises FMICallException for status > warning
        return getattr(e, "status", -1)


class Model:
    def __init__(self, name, unzip_dir):
        self.name = name
        self.path = fmu_path(name)
        self.md = read_model_description(str(self.path))
        self.unzip = unzip_dir
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}


class Inst:
    """One instance: get/set by name, step() returns the fmi2 status instead of raising."""

    def __init__(self, model, name="inst", logging=True):
        self.model, self.vr, self.log = model, model.vr, Log()
        self.fmu = FMU2Slave(guid=model.md.guid, unzipDirectory=model.unzip,
                             modelIdentifier=model.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.log.cb, loggingOn=logging)
        self.freed = False

    def init(self, params=None, t0=0.0):
        """setupExperiment, parameters in initialization mode, exitInitializationMode -> its status."""
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        if params:
            self.set(params)
        return status_of(self.fmu.exitInitializationMode)

    def set(self, values: dict):
        by = {}
        for n, x in values.items():
            by.setdefault(self.model.vars[n].type, ([], []))
            by[self.model.vars[n].type][0].append(self.vr[n])
            by[self.model.vars[n].type][1].append(x)
        for typ, (vrs, xs) in by.items():
            getattr(self.fmu, f"set{typ}")(vrs, [int(x) if typ == "Integer" else x for x in xs])

    def setr(self, names, xs):
        self.fmu.setReal([self.vr[n] for n in names], list(xs))

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, t, h):
        return status_of(self.fmu.doStep, currentCommunicationPoint=t, communicationStepSize=h)

    def free(self):
        if not self.freed:
            self.freed = True
            status_of(self.fmu.terminate)
            self.fmu.freeInstance()


@pytest.fixture(scope="module")
def models(built, tmp_path_factory):
    d = tmp_path_factory.mktemp("unzipped")
    return {n: Model(n, extract(str(fmu_path(n)), str(d / n))) for n in ALL}


@pytest.fixture
def make(models):
    """make(name, instance_name) -> Inst; every instance is freed at teardown (pythonfmu 0.7.0 can
    corrupt the heap at process exit if instances are left alive)."""
    made = []

    def _make(name, inst="inst", logging=True):
        i = Inst(models[name], inst, logging)
        made.append(i)
        return i
    yield _make
    for i in reversed(made):
        i.free()


def corrected(component):
    return SYSTEMS["Manipulator_corrected"].parameters()[component]


def loop(plant, ctrl, traj, t, steps, mirror=None, record=None):
    """Gauss-Seidel closed loop: at t_k read x(t_k) and the reference, set them into the controller,
    read u(t_k) (direct feedthrough), set it into the plant, step all three over h. ``mirror``: a
    ftmanip FiniteTimeController fed the same inputs; its u must equal the FMU's bit for bit."""
    for h in steps:
        x = plant.get(X)
        r = traj.get(REF)
        ctrl.setr(CTRL_IN, x + r)
        u = ctrl.get(U)
        if mirror is not None:
            assert mirror.output(t, x, r[0:3], r[3:6], r[6:9]) == u, f"controller FMU != library at t={t}"
            mirror.advance(h)
        plant.setr(U, u)
        for s in (ctrl, plant, traj):
            st = s.step(t, h)
            assert st == OK, f"{s.model.name}.doStep({t}, {h}) -> {st}: {s.log.text()}"
        t += h
        if record is not None:
            record.append((t, x, r[0:3], u, ctrl.get(CTRL_OUT), plant.get(PLANT_OUT)))
    return t


def corrected_loop(make, prefix=""):
    plant, ctrl, traj = make(PLANT, prefix + "plant"), make(CTRL, prefix + "ctrl"), make(TRAJ, prefix + "traj")
    for inst, comp in ((plant, "plant"), (ctrl, "controller"), (traj, "trajectory")):
        assert inst.init(corrected(comp)) == OK, inst.log.text()
    return plant, ctrl, traj


# --------------------------------------------------------------------------- background jobs
RSS_SCRIPT = textwrap.dedent("""
    import gc, json, os, sys, time
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu, n, h = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    md = read_model_description(fmu, validate=False)
    d = extract(fmu)
    import atexit, shutil
    atexit.register(shutil.rmtree, d, True)
    mid = md.coSimulation.modelIdentifier
    def rss():
        return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    def cycle(i):
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=mid, instanceName=f"i{i}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for k in range(10):
            s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        s.terminate()
        s.freeInstance()
    for i in range(50):
        cycle(i)
    gc.collect()
    r0, t0 = rss(), time.perf_counter()
    for i in range(n):
        cycle(i)
    gc.collect()
    print(json.dumps({"cycles": n, "kib_per_cycle": (rss() - r0) / 1024 / n,
                      "ms_per_cycle": (time.perf_counter() - t0) * 1e3 / n}))
""")

MISMATCH_SCRIPT = textwrap.dedent("""
    # build ReferenceTrajectory from a modified copy of ftmanip, then load it in a process that has
    # the checkout's ftmanip imported: instantiation must fail and name both build ids
    import json, shutil, sys
    from pathlib import Path
    import ftmanip
    from ftmanip.build.fmu import build_fmu, compute_build_id, default_package_dir
    from ftmanip.core import layout
    tmp = Path(sys.argv[1])
    pkg = tmp / "pkg" / "ftmanip"
    shutil.copytree(default_package_dir(), pkg, ignore=shutil.ignore_patterns("__pycache__"))
    with open(pkg / "models" / "trajectory.py", "a") as f:
        f.write("\\n# modified copy (tests/fmi/test_fmus.py)\\n")
    fmu = build_fmu(layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py", tmp / "out", package_dir=pkg)
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                           fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
    from fmpy.fmi1 import calloc, free
    msgs = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: msgs.append((s, m.decode())))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    md = read_model_description(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp / "unzipped")),
                  modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        s.instantiate(callbacks=cb, loggingOn=False)
        ok = True
        s.freeInstance()
    except Exception as e:
        ok = False
    print(json.dumps({"fmu": str(fmu), "instantiated": ok, "msgs": msgs,
                      "bundled": compute_build_id(pkg), "imported": compute_build_id(default_package_dir())}))
""")

CONTROL_SCRIPT = textwrap.dedent("""
    # the same modified FMU in a process with no ftmanip imported: it uses its bundled copy
    import json, sys
    from fmpy import simulate_fmu
    r = simulate_fmu(sys.argv[1], stop_time=0.01)
    print(json.dumps({"imported_ftmanip": "ftmanip" in sys.modules and sys.modules["ftmanip"].__file__,
                      "xd2": float(r["xd[2]"][-1])}))
""")


def _jobs_for(name, key, tmp):
    fmu = f"fmus/{name}.fmu"
    if key == "simulate":
        return [str(BIN / "fmpy"), "simulate", fmu]
    if key == "validate":
        return [str(BIN / "fmpy"), "validate", fmu]
    if key == "fmutool":
        return [str(BIN / "fmutool"), "-input", fmu, "-check"]
    if key == "rss":
        return [PY, "-c", RSS_SCRIPT, fmu, "1000", "1e-4" if name in (*CONTROLLERS, ENC) else "1e-3"]
    if key == "mismatch":
        return [PY, "-c", MISMATCH_SCRIPT, str(tmp / "mismatch")]
    raise KeyError(key)


# test function -> the jobs it consumes (per FMU name parameter, or None)
JOB_USERS = {
    "test_bundled_copy_mismatch_is_refused": ("mismatch",),
    "test_1000_instantiate_cycles_rss": ("rss",),
    "test_standalone_simulate_exits_0": ("simulate",),
    "test_fmpy_validate_and_fmutool_check": ("validate", "fmutool"),
}


class Jobs:
    """Subprocess jobs, at most ``parallel`` at a time (in worker threads), outputs to files."""

    def __init__(self, tmp, parallel=2):
        self.tmp, self.done, self.res = tmp, {}, {}
        self.queue = queue.Queue()
        self.procs = set()
        self.stopped = False
        self.threads = [threading.Thread(target=self._work, daemon=True) for _ in range(parallel)]
        for th in self.threads:
            th.start()

    def start(self, name, key):
        self.done[(name, key)] = threading.Event()
        self.queue.put((name, key))

    def _work(self):
        while True:
            item = self.queue.get()
            if item is None:
                return
            name, key = item
            try:
                if self.stopped:
                    raise RuntimeError("stopped")
                with open(self.tmp / f"{key}_{name}.out", "w+") as out, \
                        open(self.tmp / f"{key}_{name}.err", "w+") as err:
                    p = subprocess.Popen(_jobs_for(name, key, self.tmp), cwd=layout.root(), stdout=out, stderr=err)
                    self.procs.add(p)
                    try:
                        p.wait(timeout=300)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.wait()
                    self.procs.discard(p)
                    out.seek(0)
                    err.seek(0)
                    self.res[item] = (p.returncode, out.read(), err.read())
            except Exception as e:  # noqa: BLE001
                self.res[item] = (-1, "", repr(e))
            self.done[item].set()

    def result(self, name, key, timeout=300):
        assert self.done[(name, key)].wait(timeout), f"job {key} {name} did not finish"
        return self.res[(name, key)]

    def stop(self):
        self.stopped = True
        for p in list(self.procs):
            p.kill()
        for _ in self.threads:
            self.queue.put(None)
        for th in self.threads:
            th.join(timeout=10)


@pytest.fixture(scope="module", autouse=True)
def jobs(request, built, tmp_path_factory):
    """Start the subprocess jobs of the selected tests of this module right away (they run while
    the in-process tests run)."""
    j = Jobs(tmp_path_factory.mktemp("jobs"))
    wanted = []
    for item in request.session.items:
        if item.module is request.module and item.originalname in JOB_USERS:
            name = item.callspec.params.get("name", "-") if hasattr(item, "callspec") else "-"
            wanted += [(test, name, key) for test, keys in JOB_USERS.items() if test == item.originalname
                       for key in keys]
    order = list(JOB_USERS)
    for _test, name, key in sorted(set(wanted), key=lambda w: (order.index(w[0]), w[1], w[2])):
        j.start(name, key)
    yield j
    j.stop()


# ============================================================================ plant accuracy
def _torque(t):
    return [40.0 + 5.0 * math.sin(3.0 * t), 2.0 * math.cos(5.0 * t), 0.5 * math.sin(7.0 * t)]


def _rhs(model, u):
    """x' = v, M(x) v' = u - B(x)<v,v> - C(x) v^2 - G(x) - tau_d(t, x), tau_d of Section V
    (the matrices of ftmanip.models.dynamics, eqs (2)-(4); <v,v> = [v1 v2, v1 v3, v2 v3])."""
    def f(t, y):
        x, v = y[:3].tolist(), y[3:].tolist()
        M, B, C, G = model.mass_matrix(x), model.B(x), model.C(x), model.G(x)
        vv = (v[0] * v[1], v[0] * v[2], v[1] * v[2])
        v2 = (v[0] * v[0], v[1] * v[1], v[2] * v[2])
        d = 1.0 + math.sin(t)
        r = [u[i] - sum(B[i][j] * vv[j] + C[i][j] * v2[j] for j in range(3)) - G[i] - (d + 0.2 * x[i])
             for i in range(3)]
        return np.concatenate([y[3:], np.linalg.solve(np.array(M), np.array(r))])
    return f


@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_plant_matches_solve_ivp(make, h):
    """Held torque over h for 1 s: x, v within 1e-7 of solve_ivp (rtol 1e-10, atol 1e-12) restarted
    at every hold interval; at h = 10 ms the FMU sub-steps (max_step = 0.1 ms)."""
    from scipy.integrate import solve_ivp

    plant = make(PLANT)
    assert plant.init() == OK
    model = ManipulatorModel()
    p = read_model_description(str(fmu_path(PLANT)))  # default x0, v0 from the modelDescription
    start = {v.name: float(v.start) for v in p.modelVariables if v.start is not None and v.type == "Real"}
    y = np.array([start[f"x0[{j}]"] for j in (1, 2, 3)] + [start[f"v0[{j}]"] for j in (1, 2, 3)])
    n = round(1.0 / h)
    worst = 0.0
    for k in range(n):
        t = k * h
        u = _torque(t)
        plant.setr(U, u)
        assert plant.step(t, h) == OK
        y = solve_ivp(_rhs(model, u), (t, t + h), y, method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        worst = max(worst, np.max(np.abs(np.array(plant.get(X + V)) - y)))
    assert worst < 1e-7, worst
    assert abs(y[0] - start["x0[1]"]) > 1.0  # it really moved (40 N against 29.4 N weight)


def test_plant_conserves_energy_without_gravity_disturbance_and_torque(make):
    plant = make(PLANT)
    assert plant.init({"g": 0.0, "dist_offset": 0.0, "dist_amp": 0.0, "dist_pos_gain": 0.0,
                       "x0[1]": 0.1, "x0[2]": 0.3, "x0[3]": 1.0, "v0[1]": 0.0, "v0[2]": 2.0, "v0[3]": -3.0}) == OK
    plant.setr(U, [0.0, 0.0, 0.0])
    rec = [plant.get(["energy"] + V)]
    for k in range(5000):
        assert plant.step(k * 1e-3, 1e-3) == OK
        rec.append(plant.get(["energy"] + V))
    rec = np.array(rec)
    e = rec[:, 0]
    assert e[0] > 0.05                                 # 0.5 v'Mv of v0 = 0.092 J, not trivial
    assert np.max(np.abs(e - e[0])) < 1e-6, np.max(np.abs(e - e[0]))
    assert np.ptp(rec[:, 2]) > 1.0 and np.ptp(rec[:, 3]) > 1.0   # the links exchange energy


# ================================================================================ controller
@pytest.fixture(scope="module")
def variable_step_run(models):
    """Corrected scenario, closed loop over 1.5 s with communication steps alternating 1e-4 / 2e-4 s;
    the controller FMU's u is checked against the library's at every point."""
    insts = [Inst(models[n], f"vs_{n}") for n in NAMES]
    try:
        plant, ctrl, traj = insts
        for inst, comp in ((plant, "plant"), (ctrl, "controller"), (traj, "trajectory")):
            assert inst.init(corrected(comp)) == OK, inst.log.text()
        rec = []
        steps = [1e-4 if k % 2 == 0 else 2e-4 for k in range(round(1.5 / 1.5e-4))]
        t = loop(plant, ctrl, traj, 0.0, steps, mirror=Law(CORRECTED.controller), record=rec)
    finally:
        for i in insts:
            i.free()
    tt = np.array([r[0] for r in rec])
    ej = np.abs(np.array([r[1] for r in rec]) - np.array([r[2] for r in rec]))
    return t, tt, ej, np.array([r[4] + r[5] for r in rec])


def test_controller_variable_communication_steps(variable_step_run):
    """Alternating 1e-4 / 2e-4 s steps: finite, u equal to the library's at every point (in the
    fixture), tracking error decreasing after the start-up switch (t_switch = 0.25 s)."""
    t, tt, ej, outs = variable_step_run
    assert abs(t - 1.5) < 1e-9
    assert np.isfinite(outs).all()
    e = np.linalg.norm(ej, axis=1)
    windows = [e[(tt >= a) & (tt < a + 0.1)].max() for a in (0.3, 0.6, 0.9, 1.2, 1.4)]
    assert all(b < a for a, b in zip(windows, windows[1:])), windows
    assert windows[-1] < 0.9 * windows[0], windows
    assert ej[tt >= 1.4, 0].max() < 0.5 * ej[(tt >= 0.3) & (tt < 0.4), 0].max()   # joint 1


def _library_loop(steps):
    from ftmanip.models.plant import Plant
    from ftmanip.models.trajectory import Trajectory

    P, C, T = Plant(CORRECTED.plant), Law(CORRECTED.controller), Trajectory(CORRECTED.trajectory)
    t, rec = 0.0, []
    for h in steps:
        xd, vd, ad = T.evaluate(t)
        u = C.output(t, P.y[:3], xd, vd, ad)
        C.advance(h)
        P.step(t, h, u)
        t += h
        rec.append((t, [abs(a - b) for a, b in zip(P.y[:3], T.evaluate(t)[0])]))
    return np.array([r[0] for r in rec]), np.array([r[1] for r in rec])


def test_controller_variable_steps_track_like_fixed_steps(variable_step_run):
    t, tt, ej, outs = variable_step_run
    ft, fe = _library_loop([1.5e-4] * 10000)
    got = ej[tt >= 1.4].max(axis=0)
    ref = fe[(ft >= 1.4) & (ft < 1.5)].max(axis=0)
    assert np.all(got < 1.25 * ref + 0.02), (got, ref)


def test_controller_output_follows_inputs_set_at_the_communication_point(make):
    """u(t_k) is computed from the inputs set at t_k: set x, read u; set another x at the same
    point, read u: different, and equal to ftmanip's FiniteTimeController.output for those inputs."""
    plant, ctrl, traj = corrected_loop(make)
    law = Law(CORRECTED.controller)
    t = loop(plant, ctrl, traj, 0.0, [1e-4] * 3000, mirror=law)     # past t_switch = 0.25 s
    assert t > CORRECTED.controller.t_switch
    x = plant.get(X)
    r = traj.get(REF)
    results = []
    for dx in ([0.0, 0.0, 0.0], [1e-3, -2e-3, 1.5e-3], [-4e-3, 1e-3, 0.0]):
        xi = [a + b for a, b in zip(x, dx)]
        ctrl.setr(CTRL_IN, xi + r)
        u = ctrl.get(U)
        expected = copy.deepcopy(law).output(t, xi, r[0:3], r[3:6], r[6:9])
        assert u == expected
        results.append(u)
    assert results[0] != results[1] and results[1] != results[2] and results[0] != results[2]
    # the step uses the inputs set last (no state was committed by the extra evaluations)
    law.output(t, xi, r[0:3], r[3:6], r[6:9])
    law.advance(1e-4)
    assert ctrl.step(t, 1e-4) == OK
    ctrl.setr(CTRL_IN, x + r)
    assert ctrl.get(U) == law.output(t + 1e-4, x, r[0:3], r[3:6], r[6:9])


# ===================================================================================== state
def test_state_flags_in_model_descriptions(models):
    for m in models.values():
        assert m.md.coSimulation.canGetAndSetFMUstate, m.name
        assert m.md.coSimulation.canSerializeFMUstate, m.name


def _drive(inst, name, t, n, h):
    """n steps of one FMU alone, inputs varying; returns all Real outputs after each step."""
    outs = [v for v, var in inst.model.vars.items() if var.causality == "output"]
    rec = []
    for k in range(n):
        if name == PLANT:
            inst.setr(U + ["tau_ext[2]"], _torque(t) + [0.1 * math.sin(t)])
        else:  # every input of the others (controllers, sensors, actuators)
            ins = [v for v, var in inst.model.vars.items() if var.causality == "input"]
            if ins:
                inst.setr(ins, [0.1 * math.sin(10 * t + j) for j in range(len(ins))])
        assert inst.step(t, h) == OK, inst.log.text()
        t += h
        rec.append(inst.get(outs))
    return rec


NOISY_ENCODER = {"resolution[2]": 1e-4, "noise_std[1]": 1e-3, "noise_std[3]": 2e-3, "seed": 7.0, "delay": 3.0}
# parameters that give a component a state worth restoring
STATEFUL = {ENC: NOISY_ENCODER, "Actuator": {"T_a[1]": 2e-3, "T_a[3]": 1e-2, "rate_limit[2]": 1.0}}


@pytest.mark.parametrize("name", ALL)
def test_state_save_restore_serialize_standalone(make, name):
    h = 1e-4 if name in (*CONTROLLERS, ENC) else 1e-3
    a = make(name, "a")
    assert a.init(STATEFUL.get(name)) == OK
    t = 0.0
    _drive(a, name, t, 50, h)
    t = 50 * h
    st = a.fmu.getFMUstate()
    first = _drive(a, name, t, 100, h)
    a.fmu.setFMUstate(st)
    again = _drive(a, name, t, 100, h)
    assert again == first
    blob = a.fmu.serializeFMUstate(st)
    a.fmu.freeFMUstate(st)
    fresh = make(name, "fresh")          # instantiated only: the state carries the parameters
    st2 = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(st2)
    fresh.fmu.freeFMUstate(st2)
    assert _drive(fresh, name, t, 100, h) == first
    assert first[0] != first[-1]


def test_state_controller_in_closed_loop(make):
    """Corrected scenario, after 0.3 s of closed loop (observers, filter, integrators all moving):
    save all three, 100 steps, restore, 100 steps: bit-identical; serialize into fresh instances
    (one set only instantiated, one initialised with the paper's defaults): bit-identical."""
    plant, ctrl, traj = corrected_loop(make)
    t = loop(plant, ctrl, traj, 0.0, [1e-4] * 3000)
    st = json.loads(bytes(ctrl.fmu.serializeFMUstate(s := ctrl.fmu.getFMUstate())).decode())
    ctrl.fmu.freeFMUstate(s)
    inner = st["internal"]
    # (q, s and w are exactly 0 while the implicit discretisation holds the sliding mode)
    assert inner["started"] and all(any(abs(q) > 1e-6 for q in inner[k]) for k in ("taud_f", "taud_r"))
    assert all(any(abs(q) > 1e-6 for q in v) for v in inner["vobs"].values() if isinstance(v, list))
    assert any(abs(q) > 1e-6 for q in inner["dobs"]["z"])

    insts = (plant, ctrl, traj)
    states = [i.fmu.getFMUstate() for i in insts]
    first = []
    loop(plant, ctrl, traj, t, [1e-4] * 100, record=first)
    for i, s in zip(insts, states):
        i.fmu.setFMUstate(s)
    again = []
    loop(plant, ctrl, traj, t, [1e-4] * 100, record=again)
    assert again == first
    blobs = [i.fmu.serializeFMUstate(s) for i, s in zip(insts, states)]
    for i, s in zip(insts, states):
        i.fmu.freeFMUstate(s)
    for how in ("instantiated", "initialised"):
        fresh = [make(n, f"{how}_{n}") for n in NAMES]
        for f, b in zip(fresh, blobs):
            if how == "initialised":
                assert f.init() == OK
            s = f.fmu.deSerializeFMUstate(b)
            f.fmu.setFMUstate(s)
            f.fmu.freeFMUstate(s)
        rec = []
        loop(*fresh, t, [1e-4] * 100, record=rec)
        assert rec == first, how
        for f in fresh:
            f.free()


# ================================================================================= instances
def test_all_fmus_and_two_instances_of_each_are_independent(make):
    """Two plants, two controllers, two trajectories, interleaved call by call with different
    parameters and inputs, each equal to the ftmanip library's result."""
    from ftmanip.models.plant import Plant, PlantParams
    from ftmanip.models.trajectory import Trajectory, TrajectoryParams

    p = [make(PLANT, "p1"), make(PLANT, "p2")]
    c = [make(CTRL, "c1"), make(CTRL, "c2")]
    r = [make(TRAJ, "r1"), make(TRAJ, "r2")]
    assert p[0].init() == OK and p[1].init({"m3": 2.0, "x0[2]": 0.5}) == OK
    assert c[0].init() == OK and c[1].init(corrected("controller")) == OK
    assert r[0].init() == OK and r[1].init({"omega[1]": 3.0, "offset[3]": 0.25}) == OK
    import dataclasses
    m2 = dataclasses.replace(PlantParams().manipulator, m3=2.0)
    lp = [Plant(), Plant(PlantParams(manipulator=m2, x0=(-math.pi / 3, 0.5, math.pi / 3)))]
    lc = [Law(ControllerParams()), Law(CORRECTED.controller)]
    base = TrajectoryParams()
    lr = [Trajectory(), Trajectory(TrajectoryParams(amplitude=base.amplitude, omega=(3.0, 8.0, 8.0),
                                                    phase=base.phase, offset=(0.0, 0.0, 0.25)))]
    h, t = 1e-4, 0.0
    for k in range(300):
        for i in (0, 1):
            u = [(i + 1) * 35.0, math.sin(t + i), -0.3 * i]
            p[i].setr(U, u)
            assert p[i].step(t, h) == OK
            lp[i].step(t, h, u)
            xin = [0.01 * (i + 1) * math.cos(7 * t + j) for j in range(12)]
            c[i].setr(CTRL_IN, xin)
            uc = c[i].get(U)
            assert uc == lc[i].output(t, xin[0:3], xin[3:6], xin[6:9], xin[9:12])
            lc[i].advance(h)
            assert c[i].step(t, h) == OK
            assert r[i].step(t, h) == OK
        t += h
        for i in (0, 1):
            assert p[i].get(X + V) == lp[i].y
            assert r[i].get(REF) == [q for a in lr[i].evaluate(t) for q in a]
    assert p[0].get(X) != p[1].get(X) and r[0].get(REF) != r[1].get(REF)


def test_bundled_copy_mismatch_is_refused(jobs):
    rc, out, err = jobs.result("-", "mismatch")
    assert rc == 0, err
    res = json.loads(out.strip().splitlines()[-1])
    assert res["bundled"] != res["imported"]
    assert not res["instantiated"]
    text = "\n".join(m for s, m in res["msgs"])
    assert "ftmanip build mismatch" in text
    assert res["bundled"] in text and res["imported"] in text, text
    assert any(s >= ERROR for s, m in res["msgs"])
    # control: the same FMU runs in a process where it can import its own bundled copy
    r = subprocess.run([PY, "-c", CONTROL_SCRIPT, res["fmu"]], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    ctl = json.loads(r.stdout.strip().splitlines()[-1])
    assert "/resources/ftmanip/" in ctl["imported_ftmanip"].replace(os.sep, "/")
    assert abs(ctl["xd2"] - math.cos(8 * 0.01)) < 1e-12


# ================================================================================= bad input
@pytest.mark.parametrize("name,var,value", [
    (PLANT, "u[2]", math.nan), (PLANT, "u[1]", math.inf), (PLANT, "tau_ext[3]", math.nan),
    (CTRL, "x[3]", math.nan), (CTRL, "ad[1]", math.inf), (CTRL, "vd[2]", -math.inf),
    (PID, "x[2]", math.nan), (ADRC, "xd[1]", math.inf)])
def test_non_finite_input_fails_the_step(make, name, var, value):
    s = make(name)
    assert s.init() == OK
    assert s.step(0.0, 1e-3) == OK and s.step(1e-3, 1e-3) == OK
    s.set({var: value})
    assert s.step(2e-3, 1e-3) in (DISCARD, ERROR)
    text = s.log.text(ERROR)
    assert var in text and "t=0.002" in text and "not finite" in text, text
    assert s.step(3e-3, 1e-3) in (DISCARD, ERROR)   # refused, no crash
    s.free()


def test_state_becoming_non_finite_is_an_error_naming_the_variable(make):
    s = make(PLANT)
    assert s.init() == OK
    s.setr(U, [0.0, 1e300, 0.0])
    sts = []
    for k in range(5):
        sts.append(s.step(k * 1e-3, 1e-3))
        if sts[-1] != OK:
            break
    assert sts[-1] == ERROR, sts
    text = s.log.text(ERROR)
    names = [n for n in PLANT_OUT if f" {n} became non-finite" in text]
    assert names, text
    assert s.step(len(sts) * 1e-3, 1e-3) == ERROR and "error state" in s.log.text(ERROR)


@pytest.mark.parametrize("name,params,expect", [
    (PLANT, {"m2": -1.0}, ["m2", "-1.0", "0 < value"]),
    (PLANT, {"l3": 0.0}, ["l3", "0.0", "0 < value"]),
    (CTRL, {"c": 1.5}, ["c = 1.5", "0 < value < 1"]),
    (CTRL, {"u_lower[1]": -1.0}, ["u_lower[1]", "-1.0", ">= 0"]),
    (CTRL, {"velocity_observer": 7}, ["velocity_observer", "7", "0 (super-twisting), 1 (paper)"]),
    (PID, {"ki[2]": -1.0}, ["ki[2]", "-1.0", ">= 0"]),
    (ADRC, {"omega_o[3]": 0.0}, ["omega_o[3]", "0.0", "> 0"]),
    (TRAJ, {"omega[2]": -8.0}, ["omega[2]", "-8.0", ">= 0"]),
])
def test_invalid_parameter_refused_at_exit_initialization(make, name, params, expect):
    s = make(name)
    assert s.init(params) == ERROR                   # fmi2Error, not fmi2Fatal
    text = s.log.text(ERROR)
    for e in expect:
        assert e in text, (e, text)
    assert s.step(0.0, 1e-3) == ERROR                # instance usable for the host, refuses to step
    s.free()


@pytest.mark.parametrize("name", ALL)
def test_do_step_before_initialization(make, name):
    s = make(name)
    assert s.step(0.0, 1e-3) == ERROR
    assert "before initialization finished" in s.log.text(ERROR)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert s.step(0.0, 1e-3) == ERROR
    assert "fmi2ExitInitializationMode" in s.log.text(ERROR)
    assert status_of(s.fmu.exitInitializationMode) == OK and s.step(0.0, 1e-3) == OK


# ============================================================================ readme, reference
@pytest.mark.parametrize("name", ALL)
def test_readme_variable_table_is_current(built, name):
    committed = rd.committed_table(rd.readme_path(name))
    assert committed is not None, f"{rd.readme_path(name)}: table markers missing"
    assert committed == rd.variable_table(fmu_path(name)), \
        f"{rd.readme_path(name)} is stale: run python -m ftmanip.build.readme"


@pytest.mark.parametrize("name", ALL)
def test_standalone_simulate_exits_0(jobs, name):
    rc, out, err = jobs.result(name, "simulate")
    assert rc == 0, err
    assert "error" not in (out + err).lower(), out + err
    # the reference results (fmus/<Name>/<Name>_ref.csv) are the cross-check export's:
    # tests/build/test_cross_check.py


# ==================================================================================== CLI, RSS
@pytest.mark.parametrize("name", ALL)
def test_fmpy_validate_and_fmutool_check(jobs, name):
    rc, out, err = jobs.result(name, "validate")
    assert rc == 0 and "No problems found" in out, out + err
    rc, out, err = jobs.result(name, "fmutool")
    assert rc == 0, out + err
    assert "ERROR" not in out + err and "No semantic error" in out + err, out + err


@pytest.mark.parametrize("name", ALL)
def test_1000_instantiate_cycles_rss(jobs, name):
    rc, out, err = jobs.result(name, "rss")
    assert rc == 0, out + err
    res = json.loads(out.strip().splitlines()[-1])
    print(f"{name}: {res['cycles']} cycles, RSS +{res['kib_per_cycle']:.2f} KiB/cycle, "
          f"{res['ms_per_cycle']:.2f} ms/cycle")
    assert res["kib_per_cycle"] < 64.0
