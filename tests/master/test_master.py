"""The master on the SSPs: equal to the in-process reference, correct order and labels, clean
errors for bad SSPs and FMU failures, Ctrl-C keeps the results."""

import re
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from ftmanip.analysis import metrics
from ftmanip.systems import inprocess
from ftmanip.core import layout
from ftmanip.master import JACOBI, SystemError_, dependency_order, load_ssp, simulate
from ftmanip.models.plant import Plant
from ftmanip.systems.inprocess import columns
from ftmanip.systems.scenarios import CORRECTED

CORRECTED_SSP = layout.ssp_dir() / "Manipulator_corrected.ssp"
PAPER_SSP = layout.ssp_dir() / "Manipulator_paper.ssp"
COLUMNS = columns(CORRECTED)
FTMANIP = [sys.executable, "-m", "ftmanip"]


@pytest.fixture(scope="module")
def cosim(built):
    return simulate(CORRECTED_SSP)


def test_cosimulation_equals_reference(cosim):
    """Same mathematics in the same order: the FMUs reproduce the in-process loop to rounding
    (in fact bit for bit)."""
    ref = inprocess.simulate(CORRECTED)
    assert np.array_equal(ref["time"], cosim["time"])
    for col in COLUMNS:
        assert np.abs(ref[col] - cosim[col]).max() <= 1e-9, col


def test_cosimulation_meets_targets(cosim):
    assert metrics.summarize(cosim).meets_targets()


def test_defaults_come_from_the_ssp(cosim, built):
    system = load_ssp(CORRECTED_SSP)
    try:
        assert system.step == CORRECTED.step and system.stop_time == CORRECTED.stop_time
        assert system.components["controller"].parameters["u_upper[1]"] == ("Real", CORRECTED.controller.u_upper[0])
    finally:
        system.close()
    assert cosim["time"][-1] == pytest.approx(10.0) and len(cosim) == 10001


def test_order_from_declared_feedthrough(built):
    system = load_ssp(CORRECTED_SSP)
    try:
        order = dependency_order(system)
    finally:
        system.close()
    assert order.index("controller") > order.index("plant")
    assert order.index("controller") > order.index("trajectory")


def test_time_labels_and_zero_order_hold(built):
    """Row t holds x(t) and the u applied from t on: x(t + h) is x(t) integrated with u(t)."""
    r = simulate(CORRECTED_SSP, stop_time=0.1, output_interval=CORRECTED.step)
    assert r["time"][0] == 0.0 and r["plant.x[2]"][0] == CORRECTED.plant.x0[1]
    plant = Plant(CORRECTED.plant)
    for k in (0, 37, 99):
        plant.y = [r[f"plant.{q}[{j}]"][k] for q in ("x", "v") for j in (1, 2, 3)]
        plant.step(r["time"][k], CORRECTED.step, [r[f"controller.u[{j}]"][k] for j in (1, 2, 3)])
        assert plant.y[:3] == [r[f"plant.x[{j}]"][k + 1] for j in (1, 2, 3)]


def test_jacobi_delays_the_command_by_one_step(built):
    """Jacobi: the plant gets the u computed from the previous step's inputs; the trajectory
    differs from Gauss-Seidel during the transient but both track."""
    gs = simulate(CORRECTED_SSP, output_interval=CORRECTED.step)
    ja = simulate(CORRECTED_SSP, output_interval=CORRECTED.step, algorithm=JACOBI)
    dx = max(np.abs(gs[f"plant.x[{j}]"] - ja[f"plant.x[{j}]"]).max() for j in (1, 2, 3))
    assert dx > 1e-6
    for r in (gs, ja):
        assert max(metrics.summarize(r).tracking_max) <= 1e-2


def test_jacobi_cosimulation_equals_jacobi_reference(built):
    ref = inprocess.simulate(CORRECTED, stop_time=1.0, algorithm=JACOBI)
    co = simulate(CORRECTED_SSP, stop_time=1.0, algorithm=JACOBI)
    for col in COLUMNS:
        assert np.abs(ref[col] - co[col]).max() <= 1e-9, col


def _variant(tmp_path, name, edit_ssd=None, drop=None, edit_ssv=None):
    out = tmp_path / f"{name}.ssp"
    with zipfile.ZipFile(CORRECTED_SSP) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            if drop and item.filename == drop:
                continue
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd" and edit_ssd:
                data = edit_ssd(data.decode()).encode()
            if edit_ssv and item.filename == edit_ssv[0]:
                data = edit_ssv[1](data.decode()).encode()
            zout.writestr(item, data)
    return out


def _first(pattern, repl):
    return lambda text: re.sub(pattern, repl, text, count=1)


BAD = {
    "not_a_zip": (None, "not an SSP"),
    "missing_fmu": (dict(drop="resources/FiniteTimeController.fmu"), "FiniteTimeController.fmu"),
    "unknown_component": (dict(edit_ssd=_first(r'startElement="trajectory"', 'startElement="nosuch"')), "nosuch"),
    "unknown_connector": (dict(edit_ssd=_first(r'endConnector="x\[1\]"', 'endConnector="y[9]"')), "y[9]"),
    "causality": (dict(edit_ssd=_first(r'startConnector="u\[1\]"', 'startConnector="x[1]"')), "x[1]"),
    "parameter": (dict(edit_ssv=("resources/controller.ssv", _first(r'name="t_switch"', 'name="t_swich"'))), "t_swich"),
    "schema": (dict(edit_ssd=_first(r'<ssd:Connections>', '<ssd:Connections bogus="1">')), "bogus"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_ssp_gives_one_line_and_nonzero_exit(case, tmp_path, built):
    spec, word = BAD[case]
    if spec is None:
        path = tmp_path / "not.ssp"
        path.write_text("hello")
    else:
        path = _variant(tmp_path, case, **spec)
    with pytest.raises(SystemError_) as exc:
        simulate(path, stop_time=0.01)
    assert word in str(exc.value)
    p = subprocess.run(FTMANIP + ["run", str(path), "--stop-time", "0.01", "--output", str(tmp_path / "r.csv")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in p.stderr


def test_fmu_error_stops_with_time_component_message_and_keeps_results(tmp_path, built):
    """The printed paper diverges (E2): the controller FMU reports it; results up to then stay."""
    out = tmp_path / "paper.csv"
    p = subprocess.run(FTMANIP + ["run", str(PAPER_SSP), "--output", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 1
    line = p.stderr.strip()
    assert "\n" not in line and "controller" in line and "t = 0.8" in line and "OverflowError" in line
    rows = out.read_text().splitlines()
    assert 700 < len(rows) < 900


@pytest.mark.parametrize("algorithm", ["gauss-seidel", JACOBI])
def test_c_kernel_equals_the_python_loop(algorithm, built, monkeypatch):
    """The points between recordings run in C (master/_kernel.c): the same calls as the Python
    loop, so the same results bit for bit, and a failure reports the same time, component and
    call."""
    from ftmanip.master import RunStopped, kernel

    assert kernel.load() is not None, f"the package's C loop is not loaded ({kernel.reason}): it is not tested"
    runs = []
    for use_c in (True, False):
        if not use_c:
            monkeypatch.setattr(kernel, "load", lambda: None)
        # rows 37 steps apart, and 1700 apart (more than the 1000 points of a chunk)
        a = [simulate(CORRECTED_SSP, stop_time=3.4, algorithm=algorithm, output_interval=dt)
             for dt in (3.7e-2, 1.7)]
        with pytest.raises(RunStopped) as exc:
            simulate(PAPER_SSP, stop_time=1.0, algorithm=algorithm)
        runs.append((a, str(exc.value), exc.value.result))
    (a, msg_a, res_a), (b, msg_b, res_b) = runs
    assert [len(r) for r in a] == [len(r) for r in b] == [92, 3]
    for ra, rb in zip(a, b):
        assert ra.dtype.names == rb.dtype.names and all(np.array_equal(ra[n], rb[n]) for n in ra.dtype.names)
    assert msg_a == msg_b and re.search(r"controller: fmi2GetReal at t = 0\.(8|799)", msg_a)
    assert all(np.array_equal(res_a[n], res_b[n]) for n in res_a.dtype.names)


def test_shim_fast_path_equals_pythonfmus_wrapper(tmp_path, built):
    """The FMUs' status shim calls the Python slaves directly (docs/notes/fmi-glue.md); with
    FTMANIP_FMI_FASTPATH=0 every call goes through pythonfmu's C++ wrapper: same closed loop,
    bit for bit."""
    import os

    out = tmp_path / "slow.npy"
    code = ("import numpy, sys; from ftmanip.master import simulate; "
            f"numpy.save(sys.argv[1], simulate({str(CORRECTED_SSP)!r}, stop_time=0.4))")
    p = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, FTMANIP_FMI_FASTPATH="0"))
    assert p.returncode == 0, p.stderr
    slow = np.load(out)
    fast = simulate(CORRECTED_SSP, stop_time=0.4)
    assert slow.dtype.names == fast.dtype.names
    assert all(np.array_equal(slow[n], fast[n]) for n in fast.dtype.names)
