"""The master stays generic: third-party FMUs through ``ftmanip run``, and our controller against a
plant that differs from its internal model.

1. An SSP of two C Reference FMUs (``../shared/hosts/reference-fmus/``: Dahlquist's output ``x`` into
   Feedthrough's ``Float64_continuous_input``), built here, schema-valid, run with both algorithms
   through the command line and checked against independent solutions.
2. The corrected SSP with the plant's masses 10% above the controller's internal model: the run
   completes, the plant really has the other masses, and it tracks worse than the matched loop but
   within a bound measured for it.
"""

from __future__ import annotations

import math
import re
import zipfile

import numpy as np
import pytest

from hosts import REFERENCE_FMUS, require, run_cli
from fmpy import read_model_description
from fmpy.util import read_csv
from lxml import etree

from ftmanip.build.ssp import validate_ssp

SSV_NS = {"ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


# --- 1. two C Reference FMUs ---------------------------------------------------------------------

K = 0.5  # Dahlquist's k, bound from an SSV (its default is 1: the binding must take effect)

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="ReferencePair"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="pair" description="Dahlquist x -> Feedthrough Float64_continuous_input (C Reference FMUs)">
    <ssd:Elements>
      <!-- declared before its source: Gauss-Seidel must order by the declared feedthrough -->
      <ssd:Component name="feedthrough" source="resources/Feedthrough.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="Float64_continuous_input" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="Float64_continuous_output" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="dahlquist" source="resources/Dahlquist.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/dahlquist.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="dahlquist" startConnector="x" endElement="feedthrough" endConnector="Float64_continuous_input"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="10.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

SSV = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="dahlquist" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="k"><ssv:Real value="{K!r}"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""

X_OUT, FT_IN, FT_OUT = "dahlquist.x", "Float64_continuous_input", "feedthrough.Float64_continuous_output"


@pytest.fixture(scope="module")
def reference():
    d = require(REFERENCE_FMUS)
    return {m: require(d / f"{m}.fmu") for m in ("Dahlquist", "Feedthrough")}


@pytest.fixture(scope="module")
def pair(reference, tmp_path_factory):
    """The SSP of the two reference FMUs."""
    path = tmp_path_factory.mktemp("pair") / "ReferencePair.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", SSD)
        z.writestr("resources/dahlquist.ssv", SSV)
        for name, fmu in reference.items():
            z.write(fmu, f"resources/{name}.fmu")
    return path


@pytest.fixture(scope="module")
def dahlquist(reference):
    """x0, the FMU's own solver step (from its sources/config.h) and the Euler solution x_n for k = K."""
    md = read_model_description(str(reference["Dahlquist"]))
    var = {v.name: v for v in md.modelVariables}
    assert (var["x"].causality, var["k"].causality) == ("output", "parameter")
    with zipfile.ZipFile(reference["Dahlquist"]) as z:
        config = z.read("sources/config.h").decode()
        model = z.read("sources/model.c").decode()
    # what it integrates: der(x) = -k x, by forward Euler at a fixed solver step (cosimulation.c)
    assert re.search(r"M\(der_x\)\s*=\s*-M\(k\)\s*\*\s*M\(x\)", model), "Dahlquist no longer integrates x' = -k x"
    h_s = float(re.search(r"#define\s+FIXED_SOLVER_STEP\s+([0-9.eE+-]+)", config).group(1))
    x0 = float(var["x"].start)

    def euler(n):
        xs, x = [], x0
        for _ in range(n + 1):
            xs.append(x)
            x += h_s * (-K * x)        # the FMU's operations, in its order: bit-identical
        return np.array(xs)

    return x0, h_s, euler


def test_reference_ssp_is_schema_valid(pair):
    assert validate_ssp(pair) == []


@pytest.fixture(scope="module")
def gauss_seidel(pair, tmp_path_factory):
    csv = tmp_path_factory.mktemp("gs") / "pair.csv"
    run_cli(pair, "--output", csv, "--stop-time", 10)
    return read_csv(str(csv))


@pytest.fixture(scope="module")
def jacobi(pair, tmp_path_factory):
    csv = tmp_path_factory.mktemp("jacobi") / "pair.csv"
    run_cli(pair, "--output", csv, "--stop-time", 10, "--algorithm", "jacobi")
    return read_csv(str(csv))


def test_records_exactly_the_real_outputs(gauss_seidel, reference):
    # Feedthrough also has Integer, Boolean, String and Enumeration variables: skipped, not choked on
    expected = {"time"}
    for comp, fmu in (("dahlquist", reference["Dahlquist"]), ("feedthrough", reference["Feedthrough"])):
        md = read_model_description(str(fmu))
        expected |= {f"{comp}.{v.name}" for v in md.modelVariables if v.causality == "output" and v.type == "Real"}
        if comp == "feedthrough":
            assert {"Integer", "Boolean", "String", "Enumeration"} <= {v.type for v in md.modelVariables}
    assert set(gauss_seidel.dtype.names) == expected
    t = gauss_seidel["time"]
    assert len(t) == 101  # 10 s at the SSP's 0.1 s step (output interval: the step)
    np.testing.assert_allclose(t, 0.1 * np.arange(101), rtol=0, atol=1e-12)


def test_gauss_seidel_feedthrough_sees_x_at_the_same_time(gauss_seidel):
    # ordered by Feedthrough's declared dependency on its input: the same point, bit for bit
    x, y = gauss_seidel[X_OUT], gauss_seidel[FT_OUT]
    assert np.array_equal(y, x)
    assert len(np.unique(x)) == len(x)  # x changes at every point: a delay could not pass


def test_dahlquist_is_the_euler_solution_with_the_bound_k(gauss_seidel, dahlquist):
    x0, h_s, euler = dahlquist
    t, x = gauss_seidel["time"], gauss_seidel[X_OUT]
    n = np.rint(t / h_s).astype(int)      # one solver step per 0.1 s communication step
    assert np.array_equal(n, np.arange(len(t)))
    # the discrete solution, exactly; and its closed form (1 - k h_s)^n x0
    assert np.array_equal(x, euler(len(t) - 1))
    np.testing.assert_allclose(x, x0 * (1 - K * h_s) ** n, rtol=1e-13, atol=0)
    # against the exact solution x0 exp(-k t): for 0 < k h_s < 1 forward Euler stays below it and
    # 0 <= exact - x_n <= exact * n * (-ln(1 - k h_s) - k h_s), a bound that is tight (> 90%) here
    exact = x0 * np.exp(-K * t)
    err = exact - x
    bound = exact * n * (-math.log1p(-K * h_s) - K * h_s)
    assert np.all(err >= -1e-15)
    assert np.all(err <= bound * (1 + 1e-9) + 1e-15)
    assert np.all(err[1:] >= 0.9 * bound[1:])   # k really is 0.5 and h_s really 0.1: not a lucky pass
    assert 5e-3 < err.max() < 1e-2


def test_a_step_shorter_than_the_solver_step_holds_x(pair, dahlquist, tmp_path):
    # --step 0.05: Dahlquist takes a solver step every second communication step
    _, h_s, euler = dahlquist
    csv = tmp_path / "pair.csv"
    run_cli(pair, "--output", csv, "--stop-time", 2, "--step", 0.05)
    r = read_csv(str(csv))
    assert len(r) == 41
    n = np.floor(r["time"] / h_s + 1e-9).astype(int)
    assert np.array_equal(r[X_OUT], euler(20)[n])
    assert np.array_equal(r[FT_OUT], r[X_OUT])


def test_jacobi_delays_the_feedthrough_by_one_step(jacobi, gauss_seidel, reference):
    x, y = jacobi[X_OUT], jacobi[FT_OUT]
    assert np.array_equal(x, gauss_seidel[X_OUT])      # Dahlquist has no inputs: unchanged
    assert np.array_equal(y[1:], x[:-1])                # output at t_k = x(t_{k-1})
    md = read_model_description(str(reference["Feedthrough"]))
    start = float(next(v.start for v in md.modelVariables if v.name == FT_IN))
    assert y[0] == start                                # at t_0: the input's start value
    assert not np.array_equal(y, x)


# --- 2. our controller on a plant with other masses ----------------------------------------------

MASSES = ("m1", "m2", "m3")
FACTOR = 1.1
# measured (corrected scenario, 10 s, max |x - xd| over t in [8.5, 10] s per joint):
#   matched plant:          8.3e-6, 2.1e-4, 7.3e-4
#   plant masses x 1.1:     4.7e-2, 3.1e-4, 1.0e-3
MISMATCH_BOUND = (0.1, 1e-3, 3e-3)


def _ssv_values(data: bytes) -> dict:
    root = etree.fromstring(data)
    return {p.get("name"): float(next(iter(p)).get("value")) for p in root.iterfind(".//ssv:Parameter", SSV_NS)
            if etree.QName(next(iter(p))).localname == "Real"}


def _scale_masses(data: bytes, factor: float) -> bytes:
    root = etree.fromstring(data)
    for p in root.iterfind(".//ssv:Parameter", SSV_NS):
        if p.get("name") in MASSES:
            real = p.find("ssv:Real", SSV_NS)
            real.set("value", repr(float(real.get("value")) * factor))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def tracking_error(r) -> list[float]:
    tail = r["time"] >= 8.5 - 1e-9
    return [float(np.max(np.abs(r[f"plant.x[{j}]"][tail] - r[f"trajectory.xd[{j}]"][tail]))) for j in (1, 2, 3)]


@pytest.fixture(scope="module")
def corrected_ssp(built):
    return next(p for p in built if p.name == "Manipulator_corrected.ssp")


@pytest.fixture(scope="module")
def mismatched(corrected_ssp, tmp_path_factory):
    """(ssp, plant SSV values, controller SSV values, results) of the corrected SSP with the plant's
    masses x FACTOR and the controller's internal model unchanged."""
    ssp = tmp_path_factory.mktemp("mismatch") / "Manipulator_heavier.ssp"
    with zipfile.ZipFile(corrected_ssp) as zin, zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "resources/plant.ssv":
                data = _scale_masses(data, FACTOR)
            zout.writestr(info, data)
    with zipfile.ZipFile(ssp) as z:   # read back what was written
        plant, controller = _ssv_values(z.read("resources/plant.ssv")), _ssv_values(z.read("resources/controller.ssv"))
    csv = ssp.with_suffix(".csv")
    run_cli(ssp, "--stop-time", 10, "--output", csv)
    return ssp, plant, controller, read_csv(str(csv))


@pytest.fixture(scope="module")
def matched(corrected_ssp, tmp_path_factory):
    csv = tmp_path_factory.mktemp("matched") / "corrected.csv"
    run_cli(corrected_ssp, "--stop-time", 10, "--output", csv)
    return read_csv(str(csv))


def test_mismatched_ssp_is_valid_and_only_the_plant_masses_differ(mismatched, corrected_ssp):
    ssp, plant, controller, _ = mismatched
    assert validate_ssp(ssp) == []
    with zipfile.ZipFile(corrected_ssp) as z:
        plant0 = _ssv_values(z.read("resources/plant.ssv"))
        controller0 = _ssv_values(z.read("resources/controller.ssv"))
    assert controller == controller0
    for m in MASSES:
        assert plant[m] == pytest.approx(FACTOR * plant0[m], rel=1e-15)
        assert plant[m] != controller[m]
    assert {k: v for k, v in plant.items() if k not in MASSES} == {k: v for k, v in plant0.items() if k not in MASSES}


def test_the_plant_runs_with_its_own_masses(mismatched):
    # at t = 0 (v0 = 0) the plant's energy is its weight (m1 + m2 + m3) g times x1: the masses it got
    _, plant, controller, r = mismatched
    assert r["time"][-1] == pytest.approx(10.0)
    assert all(plant[f"v0[{j}]"] == 0.0 for j in (1, 2, 3))

    def energy0(p):
        return sum(p[m] for m in MASSES) * plant["g"] * plant["x0[1]"]

    assert r["plant.energy"][0] == pytest.approx(energy0(plant), rel=1e-12)
    assert r["plant.energy"][0] != pytest.approx(energy0(controller), rel=1e-3)


def test_controller_tracks_a_plant_with_masses_10_percent_off(mismatched, matched):
    *_, r = mismatched
    err, err0 = tracking_error(r), tracking_error(matched)
    assert all(math.isfinite(e) for e in err)
    assert all(e < b for e, b in zip(err, MISMATCH_BOUND)), f"max |x - xd| on [8.5, 10] s: {err}"
    assert max(err0) < 1e-3, f"matched loop: {err0}"
    # the mismatch is real: joint 1 (the prismatic one, loaded by the whole weight (m1 + m2 + m3) g) tracks
    # far worse, and the worst joint is worse too
    assert err[0] > 100 * err0[0], (err, err0)
    assert max(err) > 10 * max(err0), (err, err0)
