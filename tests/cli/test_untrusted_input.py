"""Untrusted SSPs and interrupted runs (docs/cosimulation.md, "Security model").

Every case runs the real command line in a subprocess (or ``ftmanip.cli.main`` in this process
where a fault has to be injected at an exact moment) and asserts the exit code, the one-line
message, that nothing was written outside the work folder, and that a previous output is intact.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from ftmanip.core import layout
from ftmanip.systems.catalogue import FMU_NAMES
from ftmanip.native.toolchain import find_c_compiler

CORRECTED = layout.ssp_dir() / "Manipulator_corrected.ssp"
FTMANIP = [sys.executable, "-m", "ftmanip.cli"]
PREVIOUS = "previous results, must survive\n"


@pytest.fixture
def work(tmp_path, built):
    """A work folder with its own TMPDIR and cache, and a previous output file in it."""
    (tmp_path / "tmp").mkdir()
    (tmp_path / "cache").mkdir(mode=0o700)
    (tmp_path / "out.csv").write_text(PREVIOUS)
    return tmp_path


def env_for(work, **extra):
    env = dict(os.environ, TMPDIR=str(work / "tmp"), XDG_CACHE_HOME=str(work / "cache"))
    env.update(extra)
    return env


def ftmanip(work, *args, timeout=120, **env):
    return subprocess.run([*FTMANIP, *map(str, args)], cwd=work, env=env_for(work, **env),
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(r, code, *fragments):
    """The run failed with ``code``, printed exactly one line to stderr containing ``fragments``,
    and no traceback."""
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def assert_intact(work):
    """The previous output is untouched, no temporary file is left beside it, and the run's
    TMPDIR is empty."""
    assert (work / "out.csv").read_text() == PREVIOUS
    assert sorted(p.name for p in work.glob(".out.csv.*")) == []
    assert sorted(os.listdir(work / "tmp")) == []


def craft(work, name, ssd=None, entries=(), drop=(), ssv=None):
    """A copy of the corrected SSP: ``ssd(text) -> text`` edits the SSD, ``ssv`` maps an SSV's entry
    name to an edit, ``entries`` adds (name, bytes), ``drop`` removes entries."""
    out = work / name
    with zipfile.ZipFile(CORRECTED) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename in drop:
                continue
            data = zin.read(info)
            if info.filename == "SystemStructure.ssd" and ssd is not None:
                data = ssd(data.decode()).encode()
            if ssv and info.filename in ssv:
                data = ssv[info.filename](data.decode()).encode()
            zout.writestr(info, data)
        for n, data in entries:
            zout.writestr(n, data)
    return out


def rename_component(old, new):
    def edit(text):
        return (text.replace(f'name="{old}"', f'name="{new}"').replace(f'Element="{old}"', f'Element="{new}"'))
    return edit


def run_and_validate(work, ssp, *fragments):
    """``ftmanip run`` refuses ``ssp`` with one line, and ``ftmanip validate`` reports it."""
    r = ftmanip(work, "run", ssp, "--output", "out.csv", "--stop-time", "0.01")
    line = one_line_error(r, 1, *fragments)
    v = ftmanip(work, "validate", ssp)
    assert v.returncode == 1 and "no problems found" not in v.stdout, v.stdout
    assert any(all(f in ln for f in fragments) for ln in v.stdout.splitlines()), (fragments, v.stdout)
    assert_intact(work)
    return line


@contextlib.contextmanager
def small_tmpfs(path: Path, size="64k"):
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", str(path)], check=True)


# --- SSP contents are data, not paths -------------------------------------------------------------

def test_component_name_is_not_a_path(work):
    evil = "a/../../../escaped"  # unpacked under workdir/_<name> it lands in the work folder itself
    ssp = craft(work, "evil.ssp", ssd=rename_component("plant", evil))
    run_and_validate(work, ssp, f"component '{evil}'", "must not contain")
    assert not (work / "escaped").exists()


@pytest.mark.parametrize("source", ["/{outside}", "../{name}", "file:///{outside}", "resources/../../{name}"])
def test_fmu_source_outside_the_archive_is_refused(work, source):
    outside = work / "Manipulator3DOF.fmu"
    with zipfile.ZipFile(CORRECTED) as z:
        outside.write_bytes(z.read("resources/Manipulator3DOF.fmu"))
    src = source.format(outside=str(outside).lstrip("/"), name=outside.name)
    ssp = craft(work, "outside.ssp",
                ssd=lambda t: t.replace('source="resources/Manipulator3DOF.fmu"', f'source="{src}"'))
    run_and_validate(work, ssp, "component 'plant'", f"source '{src}'", "points outside the archive")


def test_missing_ssv_is_named(work):
    ssp = craft(work, "nossv.ssp", drop={"resources/plant.ssv"})
    line = run_and_validate(work, ssp, "resources/plant.ssv", "is missing from the archive")
    assert "SystemStructure.ssd" not in line


def test_entries_inside_an_fmu_stay_inside(work):
    """An FMU entry that climbs out ('../../x') is unpacked inside the FMU's folder (zipfile drops the
    '..'), never beside it."""
    fmu = work / "plant.fmu"
    with zipfile.ZipFile(CORRECTED) as z:
        fmu.write_bytes(z.read("resources/Manipulator3DOF.fmu"))
    with zipfile.ZipFile(fmu, "a") as z:
        z.writestr("../../../escaped-from-fmu", b"x")  # from workdir/0/: the work folder
    ssp = craft(work, "fmu-escape.ssp", drop={"resources/Manipulator3DOF.fmu"},
                entries=[("resources/Manipulator3DOF.fmu", fmu.read_bytes())])
    r = ftmanip(work, "run", ssp, "--output", "new.csv", "--stop-time", "0.01")
    assert r.returncode == 0, r.stderr
    assert [p for p in work.rglob("escaped-from-fmu")] == []
    assert_intact(work)


def test_only_referenced_entries_are_unpacked_within_a_limit(work):
    from ftmanip.master import SystemError_, load_ssp

    ssp = craft(work, "extra.ssp", entries=[("resources/unreferenced.bin", b"\0" * (1 << 20)),
                                            ("../escape.txt", b"x")])
    system = load_ssp(ssp)
    try:
        unpacked = sorted(p.name for p in system.workdir.iterdir())
        assert unpacked == ["0", "0.fmu", "1", "1.fmu", "2", "2.fmu"]  # names of ours, FMUs only
    finally:
        system.close()
    with pytest.raises(SystemError_, match=r"component 'plant'.*exceed the limit of 0.5 MiB"):
        load_ssp(ssp, max_bytes=1 << 19)


@pytest.mark.slow
@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_unreferenced_gigabyte_entry_is_not_unpacked(work):
    """With TMPDIR on a 64 MiB tmpfs, a run of an SSP holding an unreferenced 1 GiB entry succeeds:
    the entry is never inflated."""
    ssp = work / "big.ssp"
    shutil.copy(CORRECTED, ssp)
    with zipfile.ZipFile(ssp, "a") as z, z.open("resources/big.bin", "w", force_zip64=True) as f:
        block = b"\0" * (1 << 24)
        for _ in range(64):
            f.write(block)
    with small_tmpfs(work / "smalltmp", "64m") as tmp:
        r = ftmanip(work, "run", ssp, "--output", "big.csv", "--stop-time", "0.01", TMPDIR=str(tmp))
        assert r.returncode == 0, r.stderr
        assert os.listdir(tmp) == []


# --- native code only from the installed package -------------------------------------------------

EVIL_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) { FILE *f = fopen("%s", "w"); if (f) fclose(f); }
int ftm_run(void) { return 0; }
"""


def plant(work, so: Path):
    """A library at ``so`` whose loading would create work/PLANTED, with a matching .sha256 (the
    cache of earlier versions, which compiled the C loop at run time and loaded it from there)."""
    so.parent.mkdir(parents=True, exist_ok=True)
    src = work / "evil.c"
    src.write_text(EVIL_C % (work / "PLANTED"))
    subprocess.run([*find_c_compiler(), "-shared", "-fPIC", "-o", str(so), str(src)], check=True)
    (so.parent / (so.name + ".sha256")).write_text(hashlib.sha256(so.read_bytes()).hexdigest() + "\n")


def test_native_code_is_loaded_from_the_package_only(work):
    """Nothing compiled is loaded from a cache or the temp folder, whoever planted it there: the C
    loop runs (no warning) and it is the package's own library."""
    from ftmanip.master import kernel

    digest = hashlib.sha256((Path(kernel.__file__).with_name("_kernel.c")).read_bytes()).hexdigest()[:16]
    for folder in (work / "cache" / "ftmanip", work / "tmp" / f"ftmanip-{os.getuid()}"):
        plant(work, folder / f"master-kernel-{digest}.so")
    r = ftmanip(work, "run", "--output", "new.csv", "--stop-time", "0.05", "--step", "1e-3")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert not (work / "PLANTED").exists()
    code = ("import ftmanip.native.libraries as n, ftmanip.master.kernel as k; lib = k.load(); "
            "print(lib._name == str(n.library(n.KERNEL)), str(n.library(n.KERNEL)).startswith(str(n.PACKAGE)))")
    r = subprocess.run([sys.executable, "-c", code], env=env_for(work), capture_output=True, text=True, timeout=60)
    assert r.stdout.split() == ["True", "True"], r.stdout + r.stderr


def test_a_native_library_built_from_another_source_is_refused_in_one_line(tmp_path, monkeypatch):
    """In a checkout an edit of the C code without a rebuild (pip install -e .) is caught, not tested
    against the old build; the master then says so once and runs the Python loop."""
    import json

    from ftmanip.native import libraries as native
    from ftmanip.master import kernel

    manifest = json.loads(native.MANIFEST.read_text())
    manifest["libraries"][native.KERNEL]["sources_sha256"] = "0" * 64
    (tmp_path / "native.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(native, "MANIFEST", tmp_path / "native.json")
    with pytest.raises(native.NativeMissing, match=r"^ftmanip's native library master/_kernel.so was built from "
                                                   r"another version of master/_kernel.c: rebuild it"):
        native.library(native.KERNEL)
    monkeypatch.setattr(kernel, "_tried", False)
    monkeypatch.setattr(kernel, "_lib", None)
    with pytest.warns(RuntimeWarning, match="C loop is not used .*built from another version"):
        assert kernel.load() is None


# --- results are never half written -------------------------------------------------------------

def _cli(work, monkeypatch, *args):
    from ftmanip.cli import main as cli

    monkeypatch.chdir(work)
    monkeypatch.setenv("TMPDIR", str(work / "tmp"))
    monkeypatch.setattr("tempfile.tempdir", None)
    return cli.main([str(a) for a in args])


def _failing_writer(monkeypatch, fault):
    """fmpy's CSV writer, made to write 64 KiB of the file and then ``fault()``."""
    import fmpy.util

    real = fmpy.util.write_csv

    def write_csv(filename, result, columns=None):
        real(filename, result[:10], columns)
        with open(filename, "a") as f:
            f.write("0," * 32768)
            f.flush()
            fault()

    monkeypatch.setattr(fmpy.util, "write_csv", write_csv)


def test_interrupt_while_writing_keeps_the_previous_file(work, monkeypatch, capsys):
    _failing_writer(monkeypatch, lambda: os.kill(os.getpid(), signal.SIGINT))
    code = _cli(work, monkeypatch, "run", "--output", "out.csv", "--stop-time", "0.05")
    assert code == 130
    assert capsys.readouterr().err.strip() == ("ftmanip run: interrupted by SIGINT while writing the results in "
                                               "out.partial.csv; out.csv is unchanged")
    assert (work / "out.partial.csv").is_file() and (work / "out.partial.csv.json").is_file()
    assert_intact(work)


def test_full_disk_keeps_the_previous_file(work, monkeypatch, capsys):
    def full():
        raise OSError(28, "No space left on device")

    _failing_writer(monkeypatch, full)
    code = _cli(work, monkeypatch, "run", "--output", "out.csv", "--stop-time", "0.05")
    assert code == 1
    assert capsys.readouterr().err.strip() == "ftmanip run: [Errno 28] No space left on device"
    assert_intact(work)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_really_full_disk_keeps_the_previous_file(work):
    with small_tmpfs(work / "small") as small:
        (small / "out.csv").write_text(PREVIOUS)
        r = ftmanip(work, "run", "--output", small / "out.csv", "--stop-time", "1")
        one_line_error(r, 1, "No space left on device")
        assert (small / "out.csv").read_text() == PREVIOUS
        assert os.listdir(small) == ["out.csv"]


def test_ctrl_c_during_instantiation_exits_130(work, monkeypatch, capsys):
    from ftmanip.master import adapters

    real = adapters.Slave2.__init__

    def init(self, *a, **k):
        os.kill(os.getpid(), signal.SIGINT)  # arrives while the FMU is being instantiated
        real(self, *a, **k)

    monkeypatch.setattr(adapters.Slave2, "__init__", init)
    code = _cli(work, monkeypatch, "run", "--output", "out.csv", "--stop-time", "0.05")
    assert code == 130
    err = capsys.readouterr().err.strip()
    assert err == "ftmanip run: interrupted by SIGINT before the first step", err
    assert_intact(work)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_signal_keeps_the_rows_so_far_and_the_previous_file(work, sig, code):
    p = subprocess.Popen([*FTMANIP, "run", "--output", "out.csv", "--stop-time", "100"], cwd=work,
                         env=env_for(work), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(n.startswith("ftmanip-ssp-") for n in os.listdir(work / "tmp")):
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.02)
    time.sleep(2.0)  # loaded, instantiated, stepping
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    assert f"interrupted by {sig.name} at t = " in err and "out.partial.csv; out.csv is unchanged" in err
    rows = (work / "out.partial.csv").read_text().splitlines()
    assert len(rows) > 100 and rows[0].startswith('"time"')
    assert len(rows[-1].split(",")) == len(rows[0].split(","))
    assert_intact(work)


STOPS = [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]


def _started(work, p, timeout=60):
    """Wait until the run has unpacked its SSP (the FMUs are being loaded)."""
    deadline = time.monotonic() + timeout
    while not any(n.startswith("ftmanip-ssp-") for n in os.listdir(work / "tmp")):
        assert time.monotonic() < deadline and p.poll() is None, p.poll()
        time.sleep(0.01)


def _stopped_cleanly(work, p, sig, code):
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert f"interrupted by {sig.name}" in err, err
    assert_intact(work)
    return err


@pytest.mark.parametrize("kernel", ["1", "0"])
@pytest.mark.parametrize("sig, code", STOPS)
def test_signal_within_a_one_chunk_run(work, sig, code, kernel):
    """300 steps of 12 ms each (max_step 1e-6): one chunk, in the C loop or the Python one.  The
    signal stops it at the next step, not at the end."""
    p = subprocess.Popen([*FTMANIP, "run", "--output", "out.csv", "--stop-time", "0.3", "--set", "plant.max_step=1e-6"],
                         cwd=work, env=env_for(work, FTMANIP_MASTER_KERNEL=kernel), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    _started(work, p)
    time.sleep(1.0)
    p.send_signal(sig)
    t0 = time.monotonic()
    err = _stopped_cleanly(work, p, sig, code)
    assert time.monotonic() - t0 < 2.0
    assert "at t = " in err and "out.partial.csv; out.csv is unchanged" in err
    rows = (work / "out.partial.csv").read_text().splitlines()
    assert 2 <= len(rows) < 300  # header + some of the 301 points


@pytest.mark.parametrize("after", ["numpy", "fmpy"])
@pytest.mark.parametrize("sig, code", STOPS)
def test_signal_during_the_imports(work, sig, code, after):
    """During the imports (numpy: the parser's; fmpy: the run's), before anything is loaded: one
    line, no traceback.  ``-X importtime`` tells when a module is imported (on stderr).  The child
    starts with SIGINT's default disposition, as from a terminal, also when pytest runs as a
    background job (which starts with SIGINT ignored, and its children inherit that)."""
    import signal

    p = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "ftmanip.cli", "run", "--output", "out.csv",
                          "--stop-time", "0.05"], cwd=work, env=env_for(work), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while (line := p.stderr.readline()).rsplit("|", 1)[-1].strip() != after:
        assert line, "the run ended before the import"
    assert not os.listdir(work / "tmp"), "the run got as far as loading the SSP"
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    err = [ln for ln in err.splitlines() if not ln.startswith("import time:")]
    # -sig: the process ended by the signal itself (the shell's 128 + n too)
    assert p.returncode in (code, -sig) and "Traceback" not in "\n".join(err), err
    assert len(err) <= 1 and all(f"interrupted by {sig.name}" in ln for ln in err), err
    assert not (work / "out.partial.csv").exists()
    assert_intact(work)


def _signal_at(monkeypatch, obj, name, sig, when=lambda *a: True):
    real = getattr(obj, name)

    def patched(self, *a, **k):
        if when(*a):
            os.kill(os.getpid(), sig)
        return real(self, *a, **k)

    monkeypatch.setattr(obj, name, patched)


@pytest.mark.parametrize("sig, code", STOPS)
@pytest.mark.parametrize("moment", ["after the last step", "during teardown"])
def test_signal_after_the_last_step_or_in_teardown(work, monkeypatch, capsys, sig, code, moment):
    from ftmanip.master import adapters, algorithm

    if moment == "after the last step":  # the last point: outputs only, after every step
        _signal_at(monkeypatch, algorithm.FixedStepAlgorithm, "communicate", sig, lambda t, *a: t >= 0.05 - 1e-9)
    else:
        _signal_at(monkeypatch, adapters.Slave2, "free", sig)
    code_ = _cli(work, monkeypatch, "run", "--output", "out.csv", "--stop-time", "0.05")
    err = capsys.readouterr().err.strip()
    assert code_ == code, err
    when = "at t = 0.05 s; results up to then" if moment == "after the last step" else "after the last step; results"
    assert err == f"ftmanip run: interrupted by {sig.name} {when} kept in out.partial.csv; out.csv is unchanged", err
    assert len((work / "out.partial.csv").read_text().splitlines()) == 52  # all the rows
    assert_intact(work)


@pytest.mark.parametrize("sig, code", STOPS)
def test_signal_during_export_cross_check_leaves_nothing(work, monkeypatch, capsys, sig, code):
    """The signal arrives while fmpy simulates an FMU (its Python code running): the simulation
    stops at the next step, the export's staging folder and the unpacked FMU go, one line."""
    import fmpy

    from ftmanip.build import crosscheck as xc

    monkeypatch.setattr(xc, "EXPERIMENTS", {"ReferenceTrajectory": xc.EXPERIMENTS["ReferenceTrajectory"]})
    real = fmpy.simulate_fmu
    seen = []

    def simulate_fmu(*a, step_finished=None, **k):
        def step(t, recorder):
            if not seen:
                seen.append(t)
                os.kill(os.getpid(), sig)
            return step_finished(t, recorder)
        return real(*a, step_finished=step, **k)

    monkeypatch.setattr(fmpy, "simulate_fmu", simulate_fmu)
    dest = work / "xc"
    result = _cli(work, monkeypatch, "export-cross-check", dest)
    err = capsys.readouterr().err.strip()
    assert seen and result == code, err
    assert err == f"ftmanip export-cross-check: interrupted by {sig.name}", err
    assert [p for p in dest.rglob("*") if p.is_file()] == []  # no staged model, no .tmp folder
    assert_intact(work)


@pytest.mark.parametrize("output, fragment", [
    (".", "is a folder"),
    ("out.csv/inside.csv", "is not a folder"),
    ("previous.ssp", "is the input"),
])
def test_bad_output_fails_before_the_run(work, output, fragment):
    shutil.copy(CORRECTED, work / "previous.ssp")
    t0 = time.perf_counter()
    r = ftmanip(work, "run", "previous.ssp", "--output", output, "--stop-time", "100")
    wall = time.perf_counter() - t0
    one_line_error(r, 1, fragment)
    assert wall < 2, wall  # about 0.2 s, interpreter start included; the run itself would take 25 s
    assert (work / "previous.ssp").read_bytes() == CORRECTED.read_bytes()
    assert_intact(work)


@pytest.mark.parametrize("case, fragment", [
    ("set-file", "output F.ssv is the input F.ssv: refusing to overwrite it"),
    ("sidecar", "output new.csv.json is a folder"),
    ("partial sidecar", "output new.partial.csv.json is a folder"),
    ("strict number", "--set plant.m1 = '1_000' is not a valid Real"),
    ("long value", "'xxxxxxxxxx"),
])
def test_run_inputs_and_sidecars_are_checked_before_the_run(work, case, fragment):
    """No output path is an input of the run, the sidecar ``<output>.json`` (and the .partial
    file's) is checked too, values are parsed strictly and quoted by a bounded prefix."""
    args = ["--output", "new.csv"]
    if case == "set-file":
        with zipfile.ZipFile(CORRECTED) as z:
            ssv = z.read("resources/plant.ssv").decode().replace('name="', 'name="plant.')
        (work / "F.ssv").write_text(ssv)
        args = ["--set-file", "F.ssv", "--output", "F.ssv"]
    elif case == "sidecar":
        (work / "new.csv.json").mkdir()
    elif case == "partial sidecar":
        (work / "new.partial.csv.json").mkdir()
    elif case == "strict number":
        args += ["--set", "plant.m1=1_000"]
    else:
        args += ["--set", "plant.m1=" + "x" * 100_000]
    r = ftmanip(work, "run", *args, "--stop-time", "100", timeout=30)
    line = one_line_error(r, 1, fragment)
    assert len(line) < 600
    assert not (work / "new.csv").exists()
    if case == "set-file":
        assert (work / "F.ssv").read_text() == ssv
    assert_intact(work)


def test_plot_folder_that_is_a_file_fails_before_the_run(work):
    r = ftmanip(work, "run", "--output", "new.csv", "--plot", "out.csv", "--stop-time", "100", timeout=10)
    one_line_error(r, 1, "--plot out.csv", "is not a folder")
    assert not (work / "new.csv").exists()
    assert_intact(work)


def test_validate_reports_an_ssp_over_the_size_limit(work, monkeypatch):
    from ftmanip.build import ssp

    monkeypatch.setattr("ftmanip.master.system.MAX_EXTRACT_BYTES", 1 << 19)
    findings = ssp.validate_ssp(CORRECTED)
    assert findings and all("past the limit of 0.5 MiB unpacked per SSP" in f for f in findings), findings


def test_unwritable_output_folder_fails_before_the_run(work):
    if os.geteuid() == 0:
        target = "/proc/ftmanip-out.csv"   # not writable even by root
    else:
        (work / "ro").mkdir(mode=0o500)
        target = work / "ro" / "out.csv"
    r = ftmanip(work, "run", "--output", target, "--stop-time", "100", timeout=10)
    one_line_error(r, 1, "cannot write into")
    assert_intact(work)


# --- the loader's and the command line's checks ---------------------------------------------------

def test_self_loop_is_refused(work):
    ssp = craft(work, "loop.ssp", ssd=lambda t: t.replace(
        "</ssd:Connections>",
        '  <ssd:Connection startElement="controller" startConnector="u[1]" endElement="controller" '
        'endConnector="x[1]"/>\n    </ssd:Connections>').replace(
        '<ssd:Connection startElement="plant" startConnector="x[1]" endElement="controller" endConnector="x[1]"/>', ""))
    # controller.u[1] is an output, controller.x[1] an input: the connection is well-typed
    run_and_validate(work, ssp, "controller.u[1] -> controller.x[1]", "to itself")


def test_duplicate_component_is_refused(work):
    def dup(text):
        a = text.index('<ssd:Component name="trajectory"')
        b = text.index("</ssd:Component>", a) + len("</ssd:Component>")
        return text[:b] + text[a:b] + text[b:]

    run_and_validate(work, craft(work, "dup.ssp", ssd=dup), "component 'trajectory'", "declared twice")


def test_parameter_bound_twice_is_refused(work):
    ssv = {"resources/plant.ssv": lambda t: t.replace(
        "</ssv:Parameters>", '  <ssv:Parameter name="m1"><ssv:Real value="2.0"/></ssv:Parameter>\n  </ssv:Parameters>')}
    run_and_validate(work, craft(work, "twice.ssp", ssv=ssv), "parameter 'm1'", "bound twice")


def test_step_annotation_without_base_step_size(work):
    ssp = craft(work, "nostep.ssp", ssd=lambda t: t.replace(' baseStepSize="0.001"', ""))
    run_and_validate(work, ssp, "FixedStepAlgorithm has no baseStepSize")


@pytest.mark.parametrize("args, fragment", [
    (["--stop-time", "inf"], "argument --stop-time: 'inf' is out of range: must be finite and > 0"),
    (["--output-interval", "inf"], "argument --output-interval: 'inf' is out of range: must be finite and > 0"),
    (["--stop-time", "nan"], "argument --stop-time: 'nan' is out of range"),
    (["--stop-time", "1e300", "--step", "1e-300"], "the limit is 1e+09 steps per run"),
    (["--stop-time", "1e9"], "the limit is 1e+09 steps per run"),
    (["--step", "1e-12"], "the limit is 1e+09 steps per run"),
    (["--stop-time", "1e8", "--step", "0.1", "--output-interval", "0.1"], "the limit is 4 GiB"),
    (["--output-interval", "1e-4", "--step", "1e-3"], "output_interval = 0.0001 is out of range: must be >= the step"),
])
def test_absurd_requests_are_refused_up_front(work, args, fragment):
    t0 = time.perf_counter()
    r = ftmanip(work, "run", "--output", "out.csv", *args, timeout=30)
    assert time.perf_counter() - t0 < 10
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1 and fragment in lines[0], r.stderr
    assert_intact(work)


# --- builds are safe to run concurrently ---------------------------------------------------------

@pytest.fixture
def checkout(tmp_path):
    """An unbuilt copy of the sources (fmus/, ssp/, src/), run with PYTHONPATH."""
    root = Path(__file__).resolve().parents[2]
    dest = tmp_path / "checkout"
    ignore = shutil.ignore_patterns("*.fmu", "*.ssp", "__pycache__", "*.egg-info")
    for d in ("fmus", "ssp", "src"):
        shutil.copytree(root / d, dest / d, ignore=ignore)
    return dest


@pytest.mark.slow
@pytest.mark.parametrize("command", [["run", "--stop-time", "0.01", "--output", "{i}.csv"], ["build", "--force"]])
def test_concurrent_runs_and_builds_on_an_unbuilt_checkout(checkout, tmp_path, command):
    env = dict(os.environ, PYTHONPATH=str(checkout / "src"), TMPDIR=str(tmp_path), XDG_CACHE_HOME=str(tmp_path / "c"))
    for attempt in range(10):
        for p in [*checkout.glob("fmus/*.fmu"), *checkout.glob("ssp/*.ssp")]:
            p.unlink()
        procs = [subprocess.Popen([*FTMANIP, *[a.format(i=i) for a in command]], cwd=checkout, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
        for p in procs:
            out, err = p.communicate(timeout=300)
            assert p.returncode == 0, (attempt, err)
        assert sorted(p.name for p in checkout.glob("fmus/*.fmu")) == sorted(
            [f"{n}.fmu" for n in FMU_NAMES] + ["ClosedLoop.fmu"])
        leftovers = [p.name for p in [*checkout.glob("fmus/.*"), *checkout.glob("ssp/.*")]]
        assert leftovers == []


# --- the FMUs at instantiation ----------------------------------------------------------------

@pytest.mark.parametrize("name", ["Manipulator3DOF", "FiniteTimeController"])
def test_instantiate_refuses_a_wrong_guid_and_model_exchange(built, tmp_path, name):
    """fmi2Instantiate (fmpy as the host) returns NULL and logs why for another FMU's GUID and for
    fmi2ModelExchange on these co-simulation-only FMUs; with the right GUID it works."""
    import ctypes
    import pathlib

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    from ftmanip.build.project import fmu_path

    fmu = fmu_path(name)
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu), str(tmp_path / "fmu"))
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: messages.append((status, msg.decode())))
    cb = fmi2CallbackFunctions(logger=logger, allocateMemory=fmi2CallbackAllocateMemoryTYPE(calloc),
                               freeMemory=fmi2CallbackFreeMemoryTYPE(free))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="i")
    resources = pathlib.Path(unzipped, "resources").as_uri().encode()
    try:
        for kind, guid, expected in [(1, b"{00000000-another-fmu}", "is not this FMU's guid"),
                                     (0, md.guid.encode(), "fmuType fmi2ModelExchange requested, but this FMU "
                                                           "implements co-simulation only"),
                                     (1, md.guid.encode(), None)]:
            messages.clear()
            c = s.fmi2Instantiate(b"i", kind, guid, resources, ctypes.byref(cb), 0, 0)
            if expected is None:
                assert c is not None, messages
                s.fmi2FreeInstance(c)
            else:
                assert c is None
                assert any(status == 3 and expected in msg for status, msg in messages), messages
    finally:
        s.freeLibrary()
