"""fmus/ClosedLoop.fmu (ftmanip.container): structure, validity, staleness, and its 10 s run
compared with (a) a hand-written loop with the container's stepping and (b) ftmanip.master."""

import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ftmanip import container as ct
from ftmanip.build import FMU_DIR, SSP_DIR
from ftmanip.scenarios import CORRECTED
from ftmanip.systems import SYSTEMS, with_params

SYSTEM = SYSTEMS["Manipulator_corrected"]

SSP = SSP_DIR / "Manipulator_corrected.ssp"
BIN = Path(sys.executable).parent
REQUIRED = [f"{c}.{v}[{j}]" for c, v in (("plant", "x"), ("plant", "v"), ("trajectory", "xd"), ("controller", "u"),
                                         ("controller", "v_hat"), ("controller", "taud_hat")) for j in (1, 2, 3)]


@pytest.fixture(scope="module")
def fmu(built):
    path = ct.container_path()
    assert path in built
    return path


@pytest.fixture(scope="module")
def md(fmu):
    from fmpy import read_model_description

    return read_model_description(str(fmu))


@pytest.fixture(scope="module")
def cli_run(fmu, tmp_path_factory):
    """`fmpy simulate fmus/ClosedLoop.fmu` (no simulation options; only an output file)."""
    out = tmp_path_factory.mktemp("closedloop") / "closedloop.csv"
    t0 = time.perf_counter()
    p = subprocess.run([str(BIN / "fmpy"), "simulate", str(fmu), "--output-file", str(out)],
                       capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    assert p.returncode == 0, p.stdout + p.stderr
    return np.genfromtxt(out, delimiter=",", names=True, deletechars=""), elapsed


@pytest.fixture(scope="module")
def master(built):
    from ftmanip.master import simulate

    return simulate(SSP)


def set_step_get_loop(order=ct.ORDER, h=CORRECTED.step, n=round(CORRECTED.stop_time / CORRECTED.step), every=100):
    """The container's sequential stepping written out with the master's own SSP loader and slaves:
    per step, for each FMU in ``order``: set its inputs from the last outputs read, doStep, read its
    outputs.  Rows every ``every`` steps, columns like the master's."""
    from ftmanip.master.algorithm import Slave
    from ftmanip.master.system import load_ssp

    system = load_ssp(SSP)
    slaves = {name: Slave(comp) for name, comp in system.components.items()}
    try:
        for s in slaves.values():
            s.initialize(0.0, CORRECTED.stop_time)
        for s in slaves.values():
            s.read(0.0)
        groups = []
        for name in order:
            conns = [c for c in system.connections if c.dst == name]
            vr, vals = slaves[name].inputs([c.dst_var for c in conns]) if conns else (None, None)
            groups.append((slaves[name], vr, vals, [(slaves[c.src].out, slaves[c.src].out_index[c.src_var])
                                                    for c in conns]))
        cols = [f"{name}.{v}" for name, s in slaves.items() for v in s.outputs]
        rows = []

        def record(t):
            rows.append([t] + [x for s in slaves.values() for x in s.out[:len(s.outputs)]])

        record(0.0)
        for k in range(n):
            t = k * h
            for s, vr, vals, copies in groups:
                if vr is not None:
                    for i, (src, j) in enumerate(copies):
                        vals[i] = src[j]
                    s.write(vr, vals, t)
                s.do_step(t, h)
                s.read(t + h)
            if (k + 1) % every == 0:
                record((k + 1) * h)
        return np.rec.fromrecords(rows, names=["time"] + cols)
    finally:
        for s in slaves.values():
            s.free()
        system.close()


# --- structure --------------------------------------------------------------------------------

def test_interface(md):
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, CORRECTED.stop_time, ct.OUTPUT_STEP)
    var = {v.name: v for v in md.modelVariables}
    for name in REQUIRED:
        assert var[name].causality == "output", name
    params = SYSTEM.parameters()
    for comp, v in ct.EXPOSED_PARAMETERS:
        p = var[f"{comp}.{v}"]
        assert (p.causality, p.variability) == ("parameter", "fixed")
        assert float(p.start) == params[comp][v]
    for comp, v in ct.EXPOSED_INPUTS:
        assert var[f"{comp}.{v}"].causality == "input"
    # every Real output of every embedded FMU is exposed as component.variable
    from fmpy import read_model_description

    FMUS = SYSTEM.fmus()

    for comp, name in FMUS.items():
        sub = read_model_description(str(FMU_DIR / f"{name}.fmu"))
        for v in sub.modelVariables:
            if v.causality == "output":
                assert var[f"{comp}.{v.name}"].causality == "output"


def test_configuration(fmu):
    with zipfile.ZipFile(fmu) as z:
        lines = z.read("resources/container.txt").decode().splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    mt, _, sequential = map(int, body[0].split())
    assert (mt, sequential) == (0, 1)                  # sequential (Gauss-Seidel), one thread
    assert float(body[1]) == CORRECTED.step            # internal step
    FMUS = SYSTEM.fmus()

    assert [ln.split()[0] for ln in body[3:12:3]] == [f"{FMUS[c]}.fmu" for c in ct.ORDER]
    # every scenario parameter is a start value of its FMU (one line per value in the start tables)
    n_start = sum(int(lines[i + 1].split()[0]) for i, ln in enumerate(lines) if ln.startswith("# Start values"))
    assert n_start == sum(len(p) for p in SYSTEM.parameters().values())
    assert len(SYSTEM.connections) == 15


def test_current_and_stale(fmu):
    assert ct.container_is_current(fmu)
    assert ct.stored_digest(fmu) == ct._inputs_digest(SYSTEM, FMU_DIR)
    other = with_params(SYSTEM, "controller", t_switch=0.3)
    assert ct._inputs_digest(other, FMU_DIR) != ct._inputs_digest(SYSTEM, FMU_DIR)


def test_valid(fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    p = subprocess.run([str(BIN / "fmutool"), "-input", str(fmu), "-check"], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "No semantic error" in p.stdout + p.stderr


def test_exposed_parameter_changes_the_run(fmu):
    from fmpy import simulate_fmu

    a = simulate_fmu(str(fmu), stop_time=0.05)
    b = simulate_fmu(str(fmu), stop_time=0.05, start_values={"plant.dist_amp": 3.0})
    assert len(a) == 6 and np.array_equal(a["time"], b["time"])
    assert a["plant.tau_d[1]"][0] == b["plant.tau_d[1]"][0]       # the sine term is 0 at t = 0
    assert np.all(a["plant.tau_d[1]"][1:] != b["plant.tau_d[1]"][1:])


# --- the 10 s run --------------------------------------------------------------------------------

@pytest.mark.slow
def test_run_grid(cli_run):
    res, _ = cli_run
    # fmpy: output interval = DefaultExperiment stepSize (0.01 s: at most 1000 steps, not doubled)
    assert len(res) == 1001
    np.testing.assert_allclose(res["time"], np.arange(1001) * 0.01, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_bit_identical_to_set_step_get_loop(cli_run):
    res, _ = cli_run
    ref = set_step_get_loop()
    assert len(ref) == len(res)
    for name in ref.dtype.names[1:]:
        np.testing.assert_array_equal(res[name], ref[name], err_msg=name)


@pytest.mark.slow
def test_agrees_with_master(cli_run, master):
    """Not bit-identical: the container reads the controller's u after its doStep(t_k) (inputs of t_k,
    state and time of t_k+1), the master reads u(t_k) before it.  An O(h) difference in the command,
    amplified in the saturated transient (same size as master Gauss-Seidel vs Jacobi), that decays
    once the loop tracks."""
    res, _ = cli_run
    idx = np.rint(res["time"] / 1e-3).astype(int)
    assert np.allclose(master["time"][idx], res["time"], rtol=0, atol=1e-12)
    late = res["time"] >= 6.0
    for name in ("trajectory.xd[1]", "trajectory.xd[2]", "trajectory.xd[3]"):
        np.testing.assert_array_equal(res[name], master[name][idx])
    for name in res.dtype.names[1:]:
        assert res[name][0] == master[name][0], name             # t = 0: same initial outputs
    for j in (1, 2, 3):
        d = np.abs(res[f"plant.x[{j}]"] - master[f"plant.x[{j}]"][idx])
        assert d.max() < 0.15 and d[late].max() < 1e-3, (j, d.max(), d[late].max())
        dv = np.abs(res[f"plant.v[{j}]"] - master[f"plant.v[{j}]"][idx])
        assert dv[late].max() < 1e-2, (j, dv[late].max())
        # both track the reference to the same accuracy at the end
        e_c = np.abs(res[f"plant.x[{j}]"] - res[f"trajectory.xd[{j}]"])[res["time"] >= 8.5].max()
        e_m = np.abs(master[f"plant.x[{j}]"] - master[f"trajectory.xd[{j}]"])[master["time"] >= 8.5].max()
        assert e_c < 2e-3 and e_m < 2e-3, (j, e_c, e_m)
