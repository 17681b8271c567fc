"""fmpy's simulate_ssp, libcosim and Ecos on ssp/Manipulator_corrected.ssp (1 s at the SSP's step
1e-4, rows every 1e-3 s) agree with ftmanip.master.  Measured figures and the reasons for each
tolerance: docs/other-masters.md.

All three step Jacobi-style.  They differ from our Jacobi only in the clock they hand the FMUs:
libcosim t_k = k*100000 ns / 1e9 with dt = t_{k+1} - t_k, Ecos and fmpy t_{k+1} = t_k + h; ours is
t_0 + k*h.  Driven with the same clock our Jacobi reproduces each of them bit for bit
(docs/other-masters.md).  The last-digit time differences reach the states through the
trajectory and the disturbance and are amplified by the high-gain controller; with t += h the
accumulated 0.2499999999999888 < t_switch = 0.25 also moves the controller's switch by one step.
"""
import numpy as np
import pytest

from ftmanip.analysis import other_masters as external
from ftmanip.master import simulate

SSP = "Manipulator_corrected.ssp"
T, H = 1.0, 1e-4
PARAMS = ("controller.u_upper[1]", "controller.u_lower[1]")


def dmax(a, b, signal, t_max=np.inf):
    return external.difference(a[a["time"] < t_max], b, (signal,))[signal]


@pytest.fixture(scope="module")
def ssp(built):
    paths = [p for p in built if str(p).endswith(SSP)]
    assert paths, built
    return str(paths[0])


@pytest.fixture(scope="module")
def ours(ssp):
    return {a: simulate(ssp, T, H, algorithm=a) for a in ("jacobi", "gauss-seidel")}


def _run(name, ssp, **kw):
    if name == "ecos":
        try:
            external.ecospy()
        except ImportError as exc:
            pytest.skip(str(exc))
    else:
        pytest.importorskip({"fmpy": "fmpy.ssp.simulation", "libcosim": "libcosimpy"}[name])
    return external.RUNNERS[name](ssp, T, H, 1e-3, extra=PARAMS, **kw)


@pytest.fixture(scope="module")
def libcosim(ssp):
    return _run("libcosim", ssp)


@pytest.fixture(scope="module")
def ecos(ssp):
    return _run("ecos", ssp)


@pytest.fixture(scope="module")
def fmpy(ssp):
    return _run("fmpy", ssp)


@pytest.mark.parametrize("engine", ["libcosim", "ecos", "fmpy"])
def test_time_labels_and_columns(engine, ours, request):
    r, j = request.getfixturevalue(engine), ours["jacobi"]
    # fmpy has no row at the start time; the others are labelled t_0 + k*h like ours
    assert np.array_equal(r["time"], j["time"][1:] if engine == "fmpy" else j["time"])
    # every Real output of every component, named like ours (plus the PARAMS read back)
    assert set(r.dtype.names) == set(j.dtype.names) | set(PARAMS)


@pytest.mark.parametrize("engine", ["libcosim", "ecos", "fmpy"])
def test_parameter_bindings_applied(engine, request):
    """The FMU defaults are the paper's limits (u_upper[1] = 80, u_lower[1] = 60); the SSV binds
    the corrected 224 / 163.  Read back, and visible in the joint-1 command."""
    r = request.getfixturevalue(engine)
    assert np.all(r["controller.u_upper[1]"] == 224.0) and np.all(r["controller.u_lower[1]"] == 163.0)
    assert np.max(np.abs(r["controller.u[1]"])) > 80.0
    assert np.max(r["controller.u[1]"]) <= 224.0 and np.min(r["controller.u[1]"]) >= -224.0
    if engine != "fmpy":
        assert r["controller.u[1]"][0] == -163.0      # -u_lower[1] at t = 0 (fmpy has no t = 0 row)


def test_libcosim_is_our_jacobi(ours, libcosim):
    """Measured 2.0e-13 / 1.4e-12 / 8.2e-9 (x / v / u): libcosim's ns clock, nothing else."""
    j = ours["jacobi"]
    assert dmax(libcosim, j, "plant.x") < 1e-12
    assert dmax(libcosim, j, "plant.v") < 1e-11
    assert dmax(libcosim, j, "controller.u") < 1e-7
    assert dmax(libcosim, j, "controller.taud_hat") < 1e-7
    assert dmax(libcosim, j, "trajectory.xd") < 1e-14   # a few ulps of sin(8 t)


def test_ecos_is_our_jacobi(ours, ecos):
    """Measured 1.3e-12 / 5.7e-12 / 1.1e-8 (x / v / u over 1 s): Ecos' float-sum clock (it reads
    0.2499999999999888 at step 2500) differs from ours by ulps; the controller's switch (16) takes
    times within 1 ns of t_switch as reached, so both switch at the same step."""
    j = ours["jacobi"]
    assert dmax(ecos, j, "plant.x") < 1e-10
    assert dmax(ecos, j, "plant.v") < 1e-10
    assert dmax(ecos, j, "controller.u") < 1e-6


def test_fmpy_starts_from_zero_inputs(ours, fmpy):
    """fmpy's own semantics: every input is 0.0 in the first step (the controller sees x = xd = 0,
    the plant u = 0): a different transient from every other engine, on the same clock."""
    j = ours["jacobi"]
    assert dmax(fmpy, j, "trajectory.xd") < 1e-11   # relabelled t + h, on its float-sum clock (time += h)
    assert dmax(fmpy, j, "plant.x") > 1e-3


def test_jacobi_engines_vs_our_gauss_seidel(ours, libcosim):
    """Against Gauss-Seidel the difference is the one-step (1e-4 s) delay of the command through
    the controller's direct feedthrough: libcosim - GS is our Jacobi - GS (measured over 1 s:
    x 8.3e-2, v 0.47, u 2.0)."""
    j, gs = ours["jacobi"], ours["gauss-seidel"]
    for s, tol in (("plant.x", 0.2), ("plant.v", 1.0), ("controller.u", 5.0)):
        ref = dmax(j, gs, s)
        assert dmax(libcosim, gs, s) < tol
        assert abs(dmax(libcosim, gs, s) - ref) < 1e-6 * max(ref, 1.0), s
