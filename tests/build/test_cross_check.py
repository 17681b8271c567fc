"""``ftmanip export-cross-check``: the layout of the FMI Cross-Check rules, checked with FMPy's own
rules code (``validate_test_fmu``) and FMPy's band check (``fmpy.cross_check.validate_result``)
after an independent importer run that reads only the exported files (.opt, _in.csv).

One export (through the CLI) into a folder that already holds a stale ftmanip folder and another
tool's files serves every test; the importer runs happen once per model.  The rules (9.1.2) also
want every FMU with inputs run in the FMI Compliance Checker with its _in.csv: that runs in a
thread beside the fmpy runs (the checker is one of ../shared/hosts, as in test_c_hosts.py).
"""
import os
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu  # noqa: E402
from fmpy.util import read_csv, read_ref_opt_file  # noqa: E402

from ftmanip import __version__
from ftmanip.cli import main as cli
from ftmanip.build import crosscheck as xc
from ftmanip.systems import inprocess, catalogue as systems  # noqa: E402
from ftmanip.build.project import FMU_NAMES  # noqa: E402
from ftmanip.build import readme as rd  # noqa: E402

NAMES = tuple(xc.EXPERIMENTS)
WITH_INPUTS = tuple(n for n, e in xc.EXPERIMENTS.items() if e.source is not None)  # recorded inputs
CHECKER = Path(__file__).resolve().parents[2].parent / "shared" / "hosts" / "bin" / "fmuCheck.linux64"
CLEAN = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "FTMANIP_LIBPYTHON")}


def band(result, ref, opt):
    from fmpy.cross_check import validate_result

    with warnings.catch_warnings():  # fmpy imports the deprecated scipy.ndimage.filters
        warnings.simplefilter("ignore", DeprecationWarning)
        return validate_result(result=result, reference=ref, t_start=opt["StartTime"], t_stop=opt["StopTime"])


@pytest.fixture(scope="module")
def repo(built, tmp_path_factory):
    """A cross-check repository after ``ftmanip export-cross-check``: before it, it held another
    tool's FMU folder, an older ftmanip version and a stale file in this version's folder."""
    root = tmp_path_factory.mktemp("xc")
    other = root / "fmus/2.0/cs/linux64/OtherTool/1.0/Model"
    older = root / "fmus/2.0/cs/linux64/ftmanip/0.0.1/Model"
    stale = xc.tool_dir(root) / "Removed" / "Removed.fmu"
    for f in (other / "Model.fmu", older / "Model.fmu", stale):
        f.parent.mkdir(parents=True)
        f.write_bytes(b"not ours")
    assert cli.main(["export-cross-check", str(root)]) == 0
    return root


def _checker_runs(repo, work: Path, out: dict):
    """The FMI Compliance Checker per .opt with the _in.csv, one model after the other; results
    to ``work/<model>.csv``."""
    for name in WITH_INPUTS:
        d = xc.model_dir(repo, name)
        opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
        out[name] = subprocess.run([str(CHECKER), "-h", repr(opt["StepSize"]), "-s", repr(opt["StopTime"]),
                                    "-i", str(d / f"{name}_in.csv"), "-o", str(work / f"{name}.csv"),
                                    str(d / f"{name}.fmu")], env=CLEAN, capture_output=True, text=True,
                                   timeout=300, cwd=work)


@pytest.fixture(scope="module")
def checker(repo, tmp_path_factory):
    """(thread, work folder, {model: CompletedProcess}) of the checker runs, started before the
    fmpy runs of ``runs`` so that both share the cores."""
    work = tmp_path_factory.mktemp("checker")
    out = {}
    thread = None
    if CHECKER.exists():
        thread = threading.Thread(target=_checker_runs, args=(repo, work, out), daemon=True)
        thread.start()
    yield thread, work, out


@pytest.fixture(scope="module")
def runs(repo, checker):
    """{model: (result, reference, opt)}: each FMU run as an importer would, from its folder only."""
    out = {}
    for name in NAMES:
        d = xc.model_dir(repo, name)
        opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
        ref = read_csv(str(d / f"{name}_ref.csv"))
        inputs = read_csv(str(d / f"{name}_in.csv")) if (d / f"{name}_in.csv").exists() else None
        # StepSize is the communication step of a co-simulation FMU; fmpy steps at output_interval
        result = simulate_fmu(str(d / f"{name}.fmu"), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                              output_interval=opt["StepSize"], relative_tolerance=opt["RelTol"], input=inputs,
                              output=list(ref.dtype.names[1:]))
        out[name] = result, ref, opt
    return out


# ================================================================================== layout
def test_every_fmu_is_exported_in_the_rules_layout(repo):
    assert set(NAMES) == set(FMU_NAMES)
    tool = repo / "fmus" / "2.0" / "cs" / "linux64" / "ftmanip" / __version__
    assert sorted(p.name for p in tool.iterdir()) == sorted(NAMES)  # the stale folder is gone
    for name in NAMES:
        md = read_model_description(str(tool / name / f"{name}.fmu"))
        has_inputs = any(v.causality == "input" for v in md.modelVariables)
        expected = {f"{name}.fmu", f"{name}_ref.opt", f"{name}_ref.csv", "ReadMe.txt"}
        assert {p.name for p in (tool / name).iterdir()} == expected | ({f"{name}_in.csv"} if has_inputs else set())


def test_other_tools_and_versions_are_untouched_and_nothing_is_left_behind(repo):
    for f in ("fmus/2.0/cs/linux64/OtherTool/1.0/Model/Model.fmu", "fmus/2.0/cs/linux64/ftmanip/0.0.1/Model/Model.fmu"):
        assert (repo / f).read_bytes() == b"not ours"
    assert sorted(p.name for p in xc.tool_dir(repo).parent.iterdir()) == ["0.0.1", __version__]


@pytest.mark.parametrize("name", NAMES)
def test_validate_test_fmu_finds_no_problems(repo, name):
    d = xc.model_dir(repo, name)
    assert validate_test_fmu(str(d)) == []
    sizes = {p.name: p.stat().st_size for p in d.iterdir()}
    print(name, sizes)
    assert sizes[f"{name}.fmu"] < xc.MAX_FMU_BYTES
    assert all(s <= xc.MAX_FILE_BYTES for n, s in sizes.items() if not n.endswith(".fmu"))


@pytest.mark.parametrize("name", NAMES)
def test_opt_inputs_and_reference_follow_the_rules(repo, name):
    d = xc.model_dir(repo, name)
    md = read_model_description(str(d / f"{name}.fmu"))
    opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
    ref = read_csv(str(d / f"{name}_ref.csv"))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert opt["StartTime"] == 0.0 and opt["StepSize"] > 0
    assert ref["time"][0] == opt["StartTime"] and ref["time"][-1] == pytest.approx(opt["StopTime"], abs=1e-12)
    assert len(ref) == xc.EXPERIMENTS[name].ref_rows and np.all(np.diff(ref["time"]) > 0)
    assert set(ref.dtype.names[1:]) <= set(outputs) and len(ref.dtype.names) - 1 <= 10  # rules: <= 10 variables
    for col in ref.dtype.names[1:]:
        assert np.all(np.isfinite(ref[col])) and np.ptp(ref[col]) > 0, col  # every column shows something
    if inputs:  # every input given, from StartTime to StopTime (FMPy's cross-check needs the file)
        given = read_csv(str(d / f"{name}_in.csv"))
        assert list(given.dtype.names[1:]) == inputs
        assert given["time"][0] == 0.0 and given["time"][-1] == pytest.approx(opt["StopTime"], abs=1e-12)
        assert np.all(np.diff(given["time"]) > 0)
    header = (d / f"{name}_ref.csv").read_text().splitlines()[0]
    assert header == ",".join(f'"{n}"' for n in ref.dtype.names)


# ============================================================================ importer run
@pytest.mark.parametrize("name", NAMES)
def test_importer_run_per_opt_passes_the_band_check(runs, name):
    result, ref, opt = runs[name]
    assert band(result, ref, opt) is None
    # FMPy's cross-check runner scores with the older fmpy.util.validate_result: no outlier at all
    from fmpy.util import validate_result as runner_score

    assert runner_score(result, ref) == 0.0
    # the reference is the FMU's own behaviour under these inputs: at its rows the run is the same
    every = round((len(result) - 1) / (len(ref) - 1))
    assert np.array_equal(result["time"][::every], ref["time"])
    for col in ref.dtype.names[1:]:
        scale = max(1.0, float(np.max(np.abs(ref[col]))))
        assert np.max(np.abs(result[col][::every] - ref[col])) <= 1e-9 * scale, col


@pytest.mark.parametrize("name", WITH_INPUTS)
def test_compliance_checker_with_the_input_file_is_clean_and_passes(repo, checker, runs, name):
    """Rule 9.1.2: the FMI Compliance Checker run with _in.csv reports nothing, and its result (a
    C importer's, 500 output points) passes the band check too."""
    from hosts import require

    require(CHECKER)
    thread, work, out = checker
    thread.join(timeout=600)
    r = out[name]
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    assert "FMU reported:\n\t0 warning(s) and error(s)" in text, text
    assert "Checker reported:\n\t0 Warning(s)\n\t0 Error(s)" in text, text
    _, ref, opt = runs[name]
    result = read_csv(str(work / f"{name}.csv"))
    assert result["time"][-1] == pytest.approx(opt["StopTime"])
    assert band(result, ref, opt) is None


@pytest.mark.parametrize("name", NAMES)
def test_band_check_fails_when_the_reference_is_off(runs, name):
    """Not vacuous: a shift of half a variable's range over the second half of the run fails;
    5 % (inside the band, half its width) passes.  (The band also spans +-1 % of the run in time,
    +-0.1 s of the trajectory's sin 8t, a quarter period: a 15 % shift of xd[1] still passes.)"""
    result, ref, opt = runs[name]
    col = ref.dtype.names[1]
    late = ref["time"] > 0.5 * opt["StopTime"]
    for shift, fails in ((0.5, True), (0.05, False)):
        off = ref.copy()
        off[col][late] += shift * np.ptp(ref[col])
        problem = band(result, off, opt)
        if fails:
            assert problem is not None and f'"{col}"' in problem and "epsilon band" in problem
        else:
            assert problem is None


def test_too_coarse_a_reference_fails():
    """What the old references were: the trajectory sampled 0.32 s apart fails the band check of a
    10 s run (the 0.02 s reference passes, so does 0.16 s: the margin of the chosen sampling)."""
    name = "ReferenceTrajectory"
    from ftmanip.build.project import fmu_path

    result = xc.simulate(fmu_path(name), name)
    ref = xc.thin(result, name)
    opt = {"StartTime": 0.0, "StopTime": xc.EXPERIMENTS[name].stop}
    assert band(result, ref, opt) is None and band(result, ref[::8], opt) is None
    assert '"xd[1]"' in band(result, ref[::16], opt)


def test_plant_driven_by_the_recorded_command_follows_the_closed_loop(runs):
    """The plant's input is the corrected loop's command at every 1 ms step, so its reference
    is that loop's trajectory (not a free fall)."""
    result, ref, opt = runs["Manipulator3DOF"]
    loop = inprocess.simulate(systems.get("corrected"), stop_time=opt["StopTime"],
                              output_interval=opt["StopTime"] / (len(ref) - 1))
    assert np.allclose(loop["time"], ref["time"], rtol=0, atol=1e-12)
    for j in (1, 2, 3):
        assert np.max(np.abs(ref[f"x[{j}]"] - loop[f"plant.x[{j}]"])) < 1e-12
        assert np.max(np.abs(ref[f"v[{j}]"] - loop[f"plant.v[{j}]"])) < 1e-10


# ============================================================================= committed copies
@pytest.mark.parametrize("name", NAMES)
def test_committed_inputs_and_references_are_the_exported_ones(repo, name):
    """fmus/<Name>/<Name>_ref.csv and _in.csv are current (else: python -m ftmanip.build.readme --references)."""
    d = xc.model_dir(repo, name)
    pairs = [(rd.reference_path(name), d / f"{name}_ref.csv")]
    if (d / f"{name}_in.csv").exists():
        pairs.append((rd.input_path(name), d / f"{name}_in.csv"))
    else:
        assert not rd.input_path(name).exists()
    for committed, exported in pairs:
        a, b = read_csv(str(committed)), read_csv(str(exported))
        assert a.dtype.names == b.dtype.names and np.array_equal(a["time"], b["time"]), committed
        for col in a.dtype.names[1:]:
            scale = max(1.0, float(np.max(np.abs(b[col]))))
            assert np.max(np.abs(a[col] - b[col])) <= 1e-9 * scale, (committed.name, col)


# ===================================================================================== CLI
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ftmanip", "export-cross-check", *args],
                          capture_output=True, text=True, timeout=120)


def test_bad_destination_is_one_line_nonzero_and_writes_nothing(tmp_path, capsys):
    """As a process once (exit code, stderr), then in process (the same main) for the other cases."""
    f = tmp_path / "a-file"
    f.write_text("x")
    r = _cli(str(f))
    assert r.returncode == 1 and r.stdout == "" and "Traceback" not in r.stderr
    assert r.stderr == f"ftmanip export-cross-check: cross-check folder {f}: {f} is not a folder\n"
    taken = xc.tool_dir(tmp_path / "repo")  # our version's folder is a file
    taken.parent.mkdir(parents=True)
    taken.write_text("x")
    for dest, says in ((f / "below", "is not a folder"), (tmp_path / "repo", "exists and is not a folder")):
        capsys.readouterr()
        assert cli.main(["export-cross-check", str(dest)]) == 1
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and says in err, err
    assert f.read_text() == "x" and taken.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "repo"]
    assert sorted(p.name for p in taken.parent.iterdir()) == [taken.name]
    r = _cli()
    assert r.returncode == 2 and "DIR" in r.stderr and "Traceback" not in r.stderr


def test_a_failing_export_leaves_the_previous_one_whole(repo, tmp_path, monkeypatch, capsys):
    """A failure after the first model folder is complete: the old folder stays exactly as it
    was, no temporary folder is left, and the error is one line.  (The signals are the committed
    ones, so that the failing export costs no simulation.)"""
    import shutil

    root = tmp_path / "repo"
    shutil.copytree(xc.tool_dir(repo), xc.tool_dir(root))
    before = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    def inputs(name, recordings=None):
        if name == "FiniteTimeController":
            raise OSError("simulated failure while recording the controller's inputs")
        return read_csv(str(rd.input_path(name)))

    monkeypatch.setattr(xc, "input_signal", inputs)
    monkeypatch.setattr(xc, "reference_result", lambda fmu, name, given: read_csv(str(rd.reference_path(name))))
    capsys.readouterr()
    assert cli.main(["export-cross-check", str(root)]) == 1
    captured = capsys.readouterr()
    assert captured.out.startswith("Manipulator3DOF: Manipulator3DOF.fmu ")  # the first model was complete
    assert captured.err == "ftmanip export-cross-check: simulated failure while recording the controller's inputs\n"
    after = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(os.listdir(xc.tool_dir(root).parent)) == [__version__]


# ============================================================================ FMI 3.0 editions
def model_dir3(repo, name):
    return xc.tool_dir(repo, fmi_version=xc.FMI3_VERSION) / name


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_editions_are_exported_valid_and_their_references_are_the_fmi2_ones(repo, name):
    """fmus/3.0/cs/linux64/ftmanip/<version>/<Model>/: the FMI 3.0 edition, the same experiment and
    inputs (joint vectors as arrays), a reference that is the FMI 2.0 edition's element for element."""
    d3, d2 = model_dir3(repo, name), xc.model_dir(repo, name)
    assert validate_test_fmu(str(d3)) == []
    assert read_model_description(str(d3 / f"{name}.fmu")).fmiVersion == "3.0"
    assert (d3 / f"{name}_ref.opt").read_text() == (d2 / f"{name}_ref.opt").read_text()
    for kind in ("ref", "in"):
        if not (d2 / f"{name}_{kind}.csv").exists():
            assert not (d3 / f"{name}_{kind}.csv").exists()
            continue
        a, b = read_csv(str(d3 / f"{name}_{kind}.csv")), read_csv(str(d2 / f"{name}_{kind}.csv"))
        for col in b.dtype.names:
            base, _, j = col.partition("[")
            got = a[col] if not j else a[base][:, int(j[:-1]) - 1]
            assert np.array_equal(got, b[col]), (kind, col)


@pytest.mark.parametrize("name", ["Manipulator3DOF", "FiniteTimeController", "ClosedLoop"])
def test_fmi3_importer_run_per_opt_passes_the_band_check(repo, name):
    """fmpy as the importer of the FMI 3.0 folder (its .opt and _in.csv only), each array element
    band-checked against the reference as a column of its own."""
    d = model_dir3(repo, name)
    opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
    ref = read_csv(str(d / f"{name}_ref.csv"))
    inputs = read_csv(str(d / f"{name}_in.csv")) if (d / f"{name}_in.csv").exists() else None
    result = simulate_fmu(str(d / f"{name}.fmu"), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                          output_interval=opt["StepSize"], relative_tolerance=opt["RelTol"], input=inputs,
                          output=list(ref.dtype.names[1:]))

    def scalars(table):
        cols = [("time", table["time"])]
        for n in table.dtype.names[1:]:
            v = table[n]
            cols += [(f"{n}[{j + 1}]", v[:, j]) for j in range(v.shape[1])] if v.ndim == 2 else [(n, v)]
        out = np.zeros(len(table), dtype=[(c, np.float64) for c, _ in cols])
        for c, v in cols:
            out[c] = v
        return out

    assert band(scalars(result), scalars(ref), opt) is None
