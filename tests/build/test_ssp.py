"""The SSP sources under ssp/ (current, schema-valid) and the packed archives (validate_ssp clean,
readable by fmpy, parameters = ftmanip.systems.scenarios), plus validate_ssp on broken variants."""
import re
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("lxml")
fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.ssp.ssd import read_ssd  # noqa: E402
from lxml import etree  # noqa: E402

from ftmanip.build import ssp  # noqa: E402
from ftmanip.core import layout  # noqa: E402
from ftmanip.build.project import build_all  # noqa: E402
from ftmanip.systems.catalogue import FMU_NAMES, SYSTEMS  # noqa: E402

CORRECTED = SYSTEMS["Manipulator_corrected"]

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"


@pytest.fixture(scope="module")
def archives():
    list(build_all())
    return {name.removeprefix("Manipulator_"): ssp.ssp_path(s) for name, s in SYSTEMS.items()}


def test_sources_are_current(tmp_path):
    written = ssp.write_sources(tmp_path)
    assert written
    for p in written:
        rel = p.relative_to(tmp_path)
        assert (layout.ssp_dir() / rel).read_bytes() == p.read_bytes(), f"ssp/{rel} is stale: run python -m ftmanip.build.ssp"


SOURCES = sorted(layout.ssp_dir().glob("*/SystemStructure.ssd")) + sorted(layout.ssp_dir().glob("*/resources/*.ssv"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(layout.ssp_dir())))
def test_sources_match_the_xsd(path):
    assert len(SOURCES) == sum(1 + len(s.components) for s in SYSTEMS.values())
    xsd = "SystemStructureDescription.xsd" if path.suffix == ".ssd" else "SystemStructureParameterValues.xsd"
    schema = etree.XMLSchema(file=str(SCHEMA_DIR / xsd))
    assert schema.validate(etree.parse(str(path))), [str(e) for e in schema.error_log]


@pytest.mark.parametrize("system", SYSTEMS.values(), ids=lambda s: s.name)
def test_system_parameters_cover_every_fmu_parameter(system, archives):
    for comp, params in system.parameters().items():
        md = read_model_description(str(layout.fmu_dir() / f"{system.fmus()[comp]}.fmu"))
        assert set(params) == {v.name for v in md.modelVariables if v.causality == "parameter"}, comp


def test_every_fmu_is_in_some_system():
    from ftmanip.build.project import FMU_NAMES as BUILT

    folders = sorted(p.parent.name for p in layout.fmu_dir().glob("*/*.py") if p.stem == p.parent.name)
    assert sorted(BUILT) == folders and set(BUILT) - set(FMU_NAMES) == {"ClosedLoop"}


def test_archives_validate_clean(archives):
    for path in archives.values():
        assert ssp.validate_ssp(path) == []


def test_build_is_incremental(archives):
    assert all(not built for _, built in ssp.build_ssps())


def test_fmpy_reads_components_and_connections(archives):
    for name, path in archives.items():
        want = SYSTEMS[f"Manipulator_{name}"]
        system = read_ssd(str(path)).system
        assert sorted(c.name for c in system.elements) == sorted(want.fmus())
        assert {(c.startElement, c.startConnector, c.endElement, c.endConnector)
                for c in system.connections} == set(want.connections)
        with zipfile.ZipFile(path) as z:
            assert {f"resources/{f}.fmu" for f in want.fmus().values()} <= set(z.namelist())


def _value(p):
    return {"Real": float, "Integer": int, "Boolean": lambda v: v == "true"}[p.type](p.value)


def test_ssv_values_equal_the_corrected_scenario(archives):
    system = read_ssd(str(archives["corrected"])).system
    got = {c.name: {p.name: _value(p) for b in c.parameterBindings for ps in b.parameterValues for p in ps.parameters}
           for c in system.elements}
    want = CORRECTED.parameters()
    assert got == want
    for comp in want:  # exact types too (bool is not int, Integer choices)
        assert {k: type(v) for k, v in got[comp].items()} == {k: type(v) for k, v in want[comp].items()}
    assert all(ps.name == "default" for c in system.elements for b in c.parameterBindings for ps in b.parameterValues)


def test_default_experiment_step(archives):
    for name, path in archives.items():
        with zipfile.ZipFile(path) as z:
            root = etree.fromstring(z.read("SystemStructure.ssd"))
        de = root.find("ssd:DefaultExperiment", ssp.NS)
        algo = de.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:Algorithm/"
                       "osp:FixedStepAlgorithm", ssp.NS)
        assert float(algo.get("baseStepSize")) == SYSTEMS[f"Manipulator_{name}"].step
        assert (float(de.get("startTime")), float(de.get("stopTime"))) == (0.0, SYSTEMS[f"Manipulator_{name}"].stop_time)


# --- broken variants -----------------------------------------------------------------------------

def _variant(src, dest, edit=None, drop=()):
    """Copy of the zip ``src`` with SystemStructure.ssd / an SSV changed: edit = (member, old, new)."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dest, "w") as zo:
        for info in zi.infolist():
            if info.filename in drop:
                continue
            data = zi.read(info)
            if edit and info.filename == edit[0]:
                assert edit[1].encode() in data, edit
                data = data.replace(edit[1].encode(), edit[2].encode(), 1)
            zo.writestr(info, data)
    return dest


SSD, PLANT_SSV = "SystemStructure.ssd", "resources/plant.ssv"
Y1_OUT, U1_IN = '<ssd:Connector name="x[1]" kind="output">', '<ssd:Connector name="u[1]" kind="input">'
TO_U1 = 'endElement="plant" endConnector="u[1]"'
BROKEN = {  # case: (variant, pattern of the expected finding)
    "fmu_missing": (dict(drop={"resources/Manipulator3DOF.fmu"}),
                    r"component 'plant' source 'resources/Manipulator3DOF.fmu' is missing from the archive"),
    "unknown_component": (dict(edit=(SSD, TO_U1, 'endElement="plnt" endConnector="u[1]"')),
                          r"connection controller.u\[1\] -> plnt.u\[1\]: unknown component 'plnt'"),
    "undeclared_connector": (dict(edit=(SSD, 'startConnector="x[2]"', 'startConnector="v[2]"')),
                             r"connection plant.v\[2\] -> controller.x\[2\]: component 'plant' has no connector 'v\[2\]'"),
    "connector_not_in_fmu": (dict(edit=(SSD, Y1_OUT, Y1_OUT.replace("x[1]", "x[9]"))),
                             r"component 'plant': connector 'x\[9\]' is not a variable of resources/Manipulator3DOF.fmu"),
    "output_as_destination": (dict(edit=(SSD, TO_U1, 'endElement="plant" endConnector="x[1]"')),
                              r"connection controller.u\[1\] -> plant.x\[1\]: destination plant.x\[1\] has kind output, "
                              r"must be input"),
    "kind_vs_causality": (dict(edit=(SSD, Y1_OUT, Y1_OUT.replace("output", "input"))),
                          r"component 'plant': connector 'x\[1\]' has kind input, the FMU variable has causality output"),
    "connector_type": (dict(edit=(SSD, U1_IN + "<ssc:Real/>", U1_IN + "<ssc:Integer/>")),
                       r"component 'plant': connector 'u\[1\]' has type Integer, the FMU variable is Real"),
    "unknown_parameter": (dict(edit=(PLANT_SSV, 'name="m1"', 'name="m9"')),
                          r"component 'plant': parameter 'm9' in resources/plant.ssv is not a variable of"),
    "not_a_parameter": (dict(edit=(PLANT_SSV, 'name="m1"', 'name="tau_ext[1]"')),
                        r"component 'plant': parameter 'tau_ext\[1\]' .* is not a parameter .*causality input"),
    "parameter_type": (dict(edit=("resources/controller.ssv", '<ssv:Integer value="1"/>', '<ssv:Real value="1.0"/>')),
                       r"component 'controller': parameter 'discretization' .* has type Real, the FMU variable is Integer"),
    "schema_bad_attribute": (dict(edit=(SSD, '<ssd:Component name="plant"', '<ssd:Component bogus="1" name="plant"')),
                             r"SystemStructure.ssd line 9: schema: .*attribute 'bogus' is not allowed"),
    "schema_bad_kind": (dict(edit=(SSD, U1_IN, U1_IN.replace('"input"', '"param"'))),
                        r"SystemStructure.ssd line 11: schema: .*'param' is not an element of the set"),
    "ssv_schema": (dict(edit=("resources/trajectory.ssv", '<ssv:Real value="8.0"/>', '<ssv:Real value="fast"/>')),
                   r"resources/trajectory.ssv line \d+: schema: .*'fast' is not a valid value"),
    "ssd_missing": (dict(drop={SSD}), r"SystemStructure.ssd missing from the archive root"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_variant_is_reported(case, archives, tmp_path):
    kw, pattern = BROKEN[case]
    findings = ssp.validate_ssp(_variant(archives["corrected"], tmp_path / f"{case}.ssp", **kw))
    assert any(re.search(pattern, f) for f in findings), findings


def test_not_a_zip(tmp_path):
    p = tmp_path / "x.ssp"
    p.write_text("not a zip")
    assert ssp.validate_ssp(p) == ["not a zip archive"]
