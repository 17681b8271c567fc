"""ftmanip sweep: the spec, the samples, and real sweeps on Dask (a LocalCluster of worker
processes, and a scheduler and worker started on localhost)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ftmanip.analysis import sweep
from ftmanip.analysis.cluster import local_cluster
from ftmanip.core import layout

BIN = Path(sys.executable).parent
SPEC = """
samples = {samples}
seed = 3
stop_time = {stop}

[[factor]]
name = "plant masses"
variables = ["plant.m1", "plant.m2", "plant.m3"]
uniform = [0.9, 1.1]
relative = true

[[factor]]
variable = "plant.dist_amp"
grid = [1.0, 2.0]
"""


def write_spec(tmp_path, samples=2, stop=0.3, extra=""):
    p = tmp_path / "spec.toml"
    p.write_text(SPEC.format(samples=samples, stop=stop) + extra)
    return p


def cli(*args, timeout=600, **kw):
    return subprocess.run([sys.executable, "-m", "ftmanip.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)


def table(path):
    return pq.read_table(path)


def test_samples_are_reproducible_relative_and_stable(built, tmp_path):
    spec = sweep.load_spec(write_spec(tmp_path, samples=3))
    s = sweep.samples(spec)
    assert len(s) == 6 and [x["id"] for x in s] == list(range(6))
    assert s == sweep.samples(sweep.load_spec(write_spec(tmp_path, samples=3)))    # reproducible
    for x in s:
        f = x["factors"]["plant masses"]
        assert 0.9 <= f <= 1.1
        assert x["set"]["plant.m1"] == x["set"]["plant.m2"] == x["set"]["plant.m3"] == f * 1.0  # relative to 1 kg
        assert x["set"]["plant.dist_amp"] == x["factors"]["plant.dist_amp"]                   # absolute
    more = sweep.samples(sweep.load_spec(write_spec(tmp_path, samples=5)))
    assert more[:6] == s          # more draws extend the same sweep: the first samples are unchanged
    assert sweep.load_spec(write_spec(tmp_path, samples=5)).digest == spec.digest


@pytest.mark.parametrize("extra, message", [
    ("\nbogus = 1\n", "unknown key(s) bogus"),
    ("\n[[factor]]\nvariable = \"m1\"\ngrid = [1]\n", "factor 3: give variable"),
    ("\n[[factor]]\nvariable = \"plant.m1\"\nuniform = [2, 1]\n", "needs low < high"),
    ("\n[[factor]]\nvariable = \"plant.m1\"\ngrid = [1]\nuniform = [1, 2]\n", "exactly one of grid, uniform, normal"),
])
def test_bad_specs_are_refused_in_one_line(tmp_path, extra, message):
    r = cli("sweep", write_spec(tmp_path, extra=extra), "--output", tmp_path / "out.parquet")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and message in lines[0], r.stderr
    assert not (tmp_path / "out.parquet").exists()


def test_local_cluster_sweep_rows_metadata_resume_and_failures(built, tmp_path):
    spec = write_spec(tmp_path, samples=2, extra='\n[[factor]]\nvariable = "plant.l2"\ngrid = [0.2, -1.0]\n')
    out = tmp_path / "out.parquet"
    r = cli("sweep", spec, "--output", out, "--workers", "2", "--csv")
    assert r.returncode == 0, r.stderr
    t = table(out)
    rows = t.to_pylist()
    assert [x["id"] for x in rows] == list(range(8))
    bad = [x for x in rows if x["factor: plant.l2"] == -1.0]
    good = [x for x in rows if x["factor: plant.l2"] == 0.2]
    assert all(x["status"] == "failed" and "plant.l2" in x["reason"] and "out of the FMU's range" in x["reason"]
               for x in bad)
    assert all(x["status"] == "ok" and x["tracking_max"] > 0 and x["peak_u[1]"] > 0 for x in good)
    meta = t.schema.metadata
    assert meta[b"ftmanip.sweep.spec"].decode() == spec.read_text()
    assert all(v for v in json.loads(meta[b"ftmanip.fmu_build_ids"]).values())
    assert out.with_suffix(".csv").read_text().count("\n") == 9
    # the same output again with more draws: the 8 finished rows are kept as they were, 4 added
    r = cli("sweep", spec, "--output", out, "--workers", "1", "--samples", "3")
    assert r.returncode == 0, r.stderr
    again = table(out).to_pylist()
    assert len(again) == 12 and again[:8] == rows


def test_output_of_another_sweep_is_refused(built, tmp_path):
    out = tmp_path / "out.parquet"
    assert cli("sweep", write_spec(tmp_path, samples=1), "--output", out, "--workers", "1").returncode == 0
    before = out.read_bytes()
    r = cli("sweep", write_spec(tmp_path, samples=1, stop=0.2), "--output", out, "--workers", "1")
    assert r.returncode == 1 and "holds the results of another sweep" in r.stderr
    assert out.read_bytes() == before


def test_ctrl_c_keeps_the_finished_rows(built, tmp_path):
    spec = write_spec(tmp_path, samples=40, stop=0.5)
    out = tmp_path / "out.parquet"
    p = subprocess.Popen([sys.executable, "-m", "ftmanip.cli", "sweep", str(spec), "--output", str(out),
                          "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    line = ""
    while "samples," not in line:          # the first progress line: a row is done
        assert time.monotonic() < deadline and p.poll() is None
        line = p.stderr.readline()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    rows = table(out).to_pylist()
    assert 1 <= len(rows) < 80
    assert all(x["status"] == "ok" for x in rows)


@pytest.fixture
def scheduler(tmp_path):
    """``dask scheduler`` and one ``dask worker`` on localhost."""
    info = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_TEMPORARY_DIRECTORY=str(tmp_path / "scratch"))
    sched = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(info)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             env=env)
    procs = [sched]
    try:
        deadline = time.monotonic() + 60
        while not info.exists():
            assert time.monotonic() < deadline and sched.poll() is None
            time.sleep(0.1)
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", "--scheduler-file", str(info), "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard", "--local-directory", str(tmp_path / "w")], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, env=env))
        yield json.loads(info.read_text())["address"]
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_sweep_on_an_existing_scheduler(built, tmp_path, scheduler):
    out = tmp_path / "out.parquet"
    r = cli("sweep", write_spec(tmp_path, samples=1), "--output", out, "--scheduler", scheduler)
    assert r.returncode == 0, r.stderr
    rows = table(out).to_pylist()
    assert len(rows) == 2 and all(x["status"] == "ok" for x in rows)


def test_a_sample_equals_the_same_run_by_hand(built, tmp_path):
    """The sweep's row is the master's run with the same overrides: the metrics of one sample
    recomputed from ftmanip.master.simulate."""
    import numpy as np

    from ftmanip.analysis import metrics
    from ftmanip.master import Override, simulate

    spec = sweep.load_spec(write_spec(tmp_path, samples=1))
    s = sweep.samples(spec)[1]
    row = sweep.run_sample(s, str(layout.ssp_dir() / "Manipulator_corrected.ssp"), spec.stop_time, spec.window, spec.tolerance)
    sweep.release()
    r = simulate(layout.ssp_dir() / "Manipulator_corrected.ssp", stop_time=spec.stop_time,
                 overrides=[Override(*k.split(".", 1), repr(v), "test") for k, v in s["set"].items()],
                 warn=lambda _: None)
    e = metrics.errors(r)["tracking"]
    t = r["time"]
    assert row["tracking_max"] == float(e[t >= t[-1]].max())
    assert row["peak_u[1]"] == float(np.abs(r["controller.u[1]"][t >= 0.25]).max())


def test_the_local_cluster_admits_only_its_owner(tmp_path):
    """Dask's temporary TLS credentials: the scheduler and the workers listen on tls:// and take
    only a client holding this cluster's certificate; another local user's client (no
    credentials, or credentials of its own) cannot connect, so cannot have the workers run code."""
    import asyncio
    import operator

    from distributed import Client, Security
    from distributed.comm import connect

    cluster = local_cluster(1, str(tmp_path))
    try:
        with Client(cluster) as client:  # the owner's
            assert client.submit(operator.add, 1, 1).result() == 2
            addresses = [cluster.scheduler_address, *client.scheduler_info()["workers"]]
        assert all(a.startswith("tls://127.0.0.1:") for a in addresses), addresses
        stranger = Security.temporary()  # a valid certificate, of another authority
        owner = cluster.security.get_connection_args("client")

        async def hello(address, **args):
            comm = await connect(address, timeout=2, **args)
            await comm.close()

        for address in addresses:
            asyncio.run(hello(address, **owner))  # the same call works with the owner's credentials
            for args in ({}, stranger.get_connection_args("client")):
                with pytest.raises(Exception) as e:
                    asyncio.run(hello(address, **args))
                assert not isinstance(e.value, AssertionError)
            with pytest.raises(Exception):  # plain TCP to the same port
                asyncio.run(hello(address.replace("tls://", "tcp://")))
        with pytest.raises(Exception):
            Client(cluster.scheduler_address, security=stranger, timeout=2)
    finally:
        cluster.close()


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_to_the_process_group_leaves_nothing(built, tmp_path, sig, code):
    """Ctrl-C (the terminal signals the whole group) or SIGTERM to the group: one line, no
    worker traceback, the finished rows kept, and nothing left in the temp folder."""
    spec = write_spec(tmp_path, samples=20, stop=0.3)
    out = tmp_path / "out.parquet"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen([sys.executable, "-m", "ftmanip.cli", "sweep", str(spec), "--output", str(out),
                          "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, TMPDIR=str(tmp)), start_new_session=True)
    deadline = time.monotonic() + 120
    line = ""
    while "samples," not in line:          # the first progress line: a row is done
        assert time.monotonic() < deadline and p.poll() is None, p.stderr.read()
        line = p.stderr.readline()
    os.killpg(p.pid, sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == f"ftmanip sweep: interrupted by {sig.name}", err
    assert 1 <= len(table(out).to_pylist()) < 40
    time.sleep(0.5)  # the workers' processes are gone
    assert os.listdir(tmp) == []


GOOD = 'stop_time = 0.3\n[[factor]]\nvariable = "plant.dist_amp"\ngrid = [1.0, 2.0]\n'


def sweep_in_process(tmp_path, monkeypatch, capsys, spec_text, *extra):
    """``ftmanip sweep`` of ``spec_text`` in this process with a private temp folder; (exit code,
    stderr lines)."""
    from ftmanip.cli import main as cli

    (tmp_path / "tmp").mkdir(exist_ok=True)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    monkeypatch.setattr("tempfile.tempdir", None)
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text)
    code = cli.main(["sweep", str(spec), "--output", str(tmp_path / "out.parquet"), *map(str, extra)])
    return code, [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


SIX = "".join(f'[[factor]]\nvariable = "plant.m{i % 3 + 1}"\nname = "f{i}"\ngrid = {list(range(1, 21))}\n'
              for i in range(6))


@pytest.mark.parametrize("text, message", [
    ("samples = 1e8\n" + GOOD, "samples = 100000000.0 is out of range: must be a whole number in [1, 100,000]"),
    ("samples = 100000000\n" + GOOD, "samples = 100000000 is out of range"),
    ("samples = inf\n" + GOOD, "samples = inf is out of range"),
    ("samples = true\n" + GOOD, "samples = True is out of range"),
    ('samples = 60000\nsystems = ["Manipulator_corrected", "Manipulator_robust"]\n'
     + GOOD.replace("grid = [1.0, 2.0]", "uniform = [1.0, 2.0]"),
     "120,000 samples (60,000 on each of 2 system(s)): the limit is 100,000 samples per sweep"),
    (SIX, "the grid has 64,000,000 points: the limit is 100,000 samples per sweep"),
    ("window = [1.0]\n" + GOOD, "window = [1.0]: must be [start, end] in s"),
    ("window = [0.2, 0.5]\n" + GOOD, "window = [0.2, 0.5] is out of range: must be 0 <= start < end <= stop_time 0.3"),
    ("seed = -1\n" + GOOD, "seed = -1 is out of range"),
    ("tolerance = 0\n" + GOOD, "tolerance = 0 is out of range: must be a finite positive number"),
    ("stop_time = nan\n" + GOOD.replace("stop_time = 0.3\n", ""), "stop_time = nan is out of range"),
    ("stop_time = inf\n" + GOOD.replace("stop_time = 0.3\n", ""), "stop_time = inf is out of range"),
    ("stop_time = -1\n" + GOOD.replace("stop_time = 0.3\n", ""), "stop_time = -1 is out of range"),
    ('stop_time = "10"\n' + GOOD.replace("stop_time = 0.3\n", ""), "stop_time = '10' is out of range"),
    (GOOD.replace("grid = [1.0, 2.0]", "uniform = 5"), "factor 1: uniform = 5: must be a non-empty list of numbers"),
    (GOOD.replace("grid = [1.0, 2.0]", "uniform = [1.0, 2.0, 3.0]"), "uniform takes two numbers, got 3"),
    (GOOD.replace("grid = [1.0, 2.0]", 'grid = [1.0, "x"]'), "factor 1: grid[1] = 'x' is out of range"),
    (GOOD.replace("grid = [1.0, 2.0]", "normal = [1.0, -1.0]"), "normal = [mean, sd] needs sd > 0"),
    ("stop_time = 0.3\nfactor = 5\n", "factor = 5: give each factor as a [[factor]] table"),
    ("stop_time = 0.3\nfactor = [5]\n", "factor 1 = 5: must be a table"),
    (GOOD.replace('"plant.dist_amp"', '"step"').replace("[1.0, 2.0]", "[0.0, 1e-3]"),
     "the communication step takes grid or uniform values > 0"),
    (GOOD.replace('"plant.dist_amp"', '"step"').replace("[1.0, 2.0]", "[1e-12]"), "the limit is 1e+09 steps per run"),
    ('ssp = "Nope"\n' + GOOD, "system 'Nope' is not a shipped system"),
    ('ssp = "sub/missing.ssp"\n' + GOOD, "sub/missing.ssp: no such file"),
    ('ssp = "bad.ssp"\n' + GOOD, "bad.ssp: not an SSP (not a zip archive)"),
    (GOOD.replace('"plant.dist_amp"', '"plant.bogus"'),
     "factor 'plant.bogus': variable 'plant.bogus' is not declared by any FMU of Manipulator_corrected"),
    (GOOD.replace('"plant.dist_amp"', '"nobody.m1"'), "variable 'nobody.m1' is not declared by any FMU"),
    (GOOD.replace('"plant.dist_amp"', '"plant.x[1]"'), "plant.x[1] is a Real output of Manipulator_corrected"),
    ('seed = "' + "y" * 100_000 + '"\n' + GOOD, "seed = 'yyyy"),  # a bounded prefix of a 100 KB value
    ("bogus = 1\n" + GOOD, "unknown key(s) bogus"),
])
def test_every_bad_spec_is_refused_before_anything_runs(built, tmp_path, monkeypatch, capsys, text, message):
    """One line naming the key and the range, exit 2, nothing written (no table, no temp folder),
    in well under the time of one sample."""
    (tmp_path / "bad.ssp").write_text("not a zip")
    t0 = time.perf_counter()
    code, lines = sweep_in_process(tmp_path, monkeypatch, capsys, text)
    assert code == 2 and len(lines) == 1 and message in lines[0], lines
    assert len(lines[0]) < 600
    assert time.perf_counter() - t0 < 5
    assert not (tmp_path / "out.parquet").exists() and os.listdir(tmp_path / "tmp") == []


def test_systems_by_name_or_relative_to_the_spec(built, tmp_path):
    from ftmanip.build import ssp as ssp_module

    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "spec.toml").write_text('systems = ["Manipulator_robust", "../mine.ssp", "local/A.ssp"]\n')
    spec = sweep.load_spec(tmp_path / "sub" / "spec.toml")
    assert spec.systems == (ssp_module.ssp_path("Manipulator_robust"), tmp_path / "sub" / "../mine.ssp",
                            tmp_path / "sub" / "local" / "A.ssp")
    shipped = sweep.load_spec(Path(__file__).parents[2] / "studies" / "friction.toml")
    assert [p.name for p in shipped.systems] == ["Manipulator_corrected.ssp", "Manipulator_robust.ssp",
                                                  "Manipulator_baseline.ssp", "Manipulator_pid.ssp",
                                                  "Manipulator_adrc.ssp"]
    assert all(p.is_file() for p in shipped.systems)


def _resumable(tmp_path, rows, ssp="Manipulator_corrected"):
    """A spec and a table of ``rows`` written for it, as a finished run would leave them."""
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(f'ssp = "{ssp}"\n' + GOOD)
    spec = sweep.load_spec(spec_path)
    sweep.write_table(rows, tmp_path / "out.parquet", spec)
    return spec_path.read_text()


def _row(i, **kw):
    return {"system": kw.pop("system", "Manipulator_corrected"), "id": i, "status": "ok", "tracking_max": 1e-3,
            "success": True, **kw}


@pytest.mark.parametrize("case, message", [
    ("duplicate ids", "sample 1 of Manipulator_corrected appears twice"),
    ("no id column", "a row has sample id None"),
    ("string ids", "a row has sample id '0'"),
    ("negative id", "a row has sample id -1"),
    ("unknown system", "of system 'Other'"),
    ("older table", "does not record the SSPs and FMU builds its rows come from"),
    ("replaced SSP", "its rows of mine were computed with other inputs (the SSP's contents differ)"),
    ("huge declared size", "the limits are 100,000 rows and 10,000 bytes"),
    ("not parquet", "not a readable Parquet table"),
])
def test_a_table_that_does_not_match_is_not_resumed(built, tmp_path, monkeypatch, capsys, case, message):
    """Refused in one line before any sample runs, the table left as it was."""
    from ftmanip.analysis.sweep import storage

    ssp = "Manipulator_corrected"
    rows = [_row(0), _row(1)]
    if case == "duplicate ids":
        rows.append(_row(1))
    elif case == "no id column":
        rows = [{k: v for k, v in r.items() if k != "id"} | {"id": None} for r in rows]
    elif case == "string ids":
        rows = [_row(str(r["id"])) for r in rows]
    elif case == "negative id":
        rows = [_row(-1)]
    elif case == "unknown system":
        rows = [_row(0, system="Other")]
    elif case == "replaced SSP":
        shutil.copy(layout.ssp_dir() / "Manipulator_corrected.ssp", tmp_path / "mine.ssp")
        ssp, rows = "mine.ssp", [_row(0, system="mine")]
    elif case == "huge declared size":
        monkeypatch.setattr(storage, "MAX_TABLE_BYTES", 10_000)
        rows = [_row(0, note="x" * 50_000)]
    text = _resumable(tmp_path, rows, ssp) if case != "no id column" else None
    out = tmp_path / "out.parquet"
    if case == "no id column":
        text = _resumable(tmp_path, [_row(0)], ssp)
        t = pq.read_table(out)
        pq.write_table(t.drop(["id"]).replace_schema_metadata(t.schema.metadata), out)
    elif case == "older table":
        t = pq.read_table(out)
        meta = {k: v for k, v in t.schema.metadata.items() if k != storage.INPUTS_KEY}
        pq.write_table(t.replace_schema_metadata(meta), out)
    elif case == "replaced SSP":  # another system under the same path
        shutil.copy(layout.ssp_dir() / "Manipulator_baseline.ssp", tmp_path / "mine.ssp")
    elif case == "not parquet":
        out.write_bytes(b"PAR1 but not really")
    before = out.read_bytes()
    code, lines = sweep_in_process(tmp_path, monkeypatch, capsys, text)
    assert code == 1 and len(lines) == 1 and message in lines[0], lines
    assert out.read_bytes() == before and os.listdir(tmp_path / "tmp") == []


def test_a_matching_table_is_resumed_as_it_is(built, tmp_path, monkeypatch, capsys):
    """The control of the test above: the same table, untouched, is taken (both samples done,
    nothing runs, the rows come back unchanged)."""
    rows = [_row(0), _row(1)]
    text = _resumable(tmp_path, rows)
    code, lines = sweep_in_process(tmp_path, monkeypatch, capsys, text)
    assert code == 0, lines
    assert [(r["id"], r["tracking_max"]) for r in table(tmp_path / "out.parquet").to_pylist()] == [(0, 1e-3), (1, 1e-3)]


@pytest.mark.parametrize("args, message", [
    (["--output", "{t}/x.csv", "--csv"], "--csv would write {t}/x.csv over the table {t}/x.csv"),
    (["--output", "{t}/out.parquet", "--csv"], "output {t}/out.csv is a folder"),
    (["--output", "{t}/spec.toml"], "is the input {t}/spec.toml"),
    (["--output", "{t}/mine.ssp"], "is the input"),
    (["--workers", "0"], "argument --workers: '0' is out of range: must be a whole number >= 1"),
    (["--samples", "1_000"], "argument --samples: '1_000' is out of range"),
    (["--tls-cert", "x.pem"], "--tls-cert need(s) --scheduler"),
    (["--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", "{t}/missing.pem"], "--tls-ca-file {t}/missing.pem: no such file"),
    (["--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", "{t}/spec.toml"], "needs --tls-ca-file and --tls-cert"),
])
def test_outputs_and_options_are_checked_before_the_run(built, tmp_path, monkeypatch, capsys, args, message):
    from ftmanip.cli import main as cli

    shutil.copy(layout.ssp_dir() / "Manipulator_corrected.ssp", tmp_path / "mine.ssp")
    (tmp_path / "out.csv").mkdir()
    (tmp_path / "tmp").mkdir()
    spec = tmp_path / "spec.toml"
    spec.write_text('ssp = "mine.ssp"\n' + GOOD)
    before = {p.name: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    monkeypatch.setattr("tempfile.tempdir", None)
    argv = ["sweep", str(spec), *[a.format(t=tmp_path) for a in args]]
    if "--output" not in args:
        argv += ["--output", str(tmp_path / "new.parquet")]
    with pytest.raises(SystemExit) if message.startswith("argument") else contextlib.nullcontext():
        assert cli.main(argv) in (1, 2)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and message.format(t=tmp_path) in lines[0], lines
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == before
    assert os.listdir(tmp_path / "tmp") == []


@pytest.fixture
def tiny_checkout(built, tmp_path):
    """A checkout (FTMANIP_ROOT) whose docs hold one sweep block of a tiny spec and one crosscheck
    block, both stale; its fmus/ and ssp/ are the real ones (linked, built)."""
    root = tmp_path / "checkout"
    (root / "docs").mkdir(parents=True)
    (root / "studies").mkdir()
    for d in ("fmus", "ssp"):
        (root / d).symlink_to(layout.ssp_dir().parent / d)
    (root / "studies" / "tiny.toml").write_text('samples = 1\nstop_time = 0.05\n[[factor]]\nvariable = "plant.m1"\n'
                                                'grid = [1.0, 1.1]\n')
    (root / "docs" / "tiny.md").write_text("<!-- ftmanip docs: sweep studies/tiny.toml -->\nstale\n<!-- end -->\n"
                                           "<!-- ftmanip docs: crosscheck -->\nstale\n<!-- end -->\n")
    (tmp_path / "tmp").mkdir()
    return root


def listing(*folders):
    """Every path under ``folders`` (links followed once) with its size and modification time."""
    out = {}
    for folder in folders:
        for p in sorted(Path(folder).resolve().rglob("*")):
            st = p.stat()
            out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


def test_docs_check_writes_nothing(tiny_checkout, monkeypatch, capsys):
    """``ftmanip docs --check`` regenerates the stale blocks, reports them and writes no table,
    figure or Parquet file anywhere in the checkout (nor in the temp folder)."""
    from ftmanip.cli import main as cli

    root = tiny_checkout
    tmp = root.parent / "tmp"
    monkeypatch.setenv("FTMANIP_ROOT", str(root))
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr("tempfile.tempdir", None)
    monkeypatch.chdir(root)
    before = listing(root, root / "fmus", root / "ssp")
    assert cli.main(["docs", "--check"]) == 1
    out = capsys.readouterr().out
    assert "block 'sweep studies/tiny.toml' is stale" in out and "block 'crosscheck' is stale" in out
    assert listing(root, root / "fmus", root / "ssp") == before
    assert os.listdir(tmp) == []
    # the control: without --check the same blocks write the table, the figures and the docs
    assert cli.main(["docs", "--only", "sweep studies/tiny.toml"]) == 0
    assert (root / "results" / "tiny.parquet").is_file()
    assert sorted(p.name for p in (root / "docs" / "figures" / "robustness" / "tiny").iterdir()) == [
        "Manipulator_corrected_sweep_error_distribution.png", "Manipulator_corrected_sweep_success_map.png"]
    text = (root / "docs" / "tiny.md").read_text()
    assert "(figures/robustness/tiny/Manipulator_corrected_sweep_success_map.png)" in text
    # and --check now finds that block current, the links the same though drawn elsewhere
    capsys.readouterr()
    assert cli.main(["docs", "--check", "--only", "sweep studies/tiny.toml"]) == 0, capsys.readouterr()


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_docs_leaves_nothing(tiny_checkout, sig, code):
    root = tiny_checkout
    tmp = root.parent / "tmp"
    p = subprocess.Popen([sys.executable, "-m", "ftmanip.cli", "docs", "--only", "sweep studies/tiny.toml"],
                         cwd=root, env=dict(os.environ, FTMANIP_ROOT=str(root), TMPDIR=str(tmp)),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while not any(n.startswith("ftmanip-sweep-") for n in os.listdir(tmp)):
        assert time.monotonic() < deadline and p.poll() is None, p.communicate()
        time.sleep(0.05)
    time.sleep(1.0)  # the cluster starting or the samples running
    os.killpg(p.pid, sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == f"ftmanip docs: interrupted by {sig.name}", err
    time.sleep(0.5)
    assert os.listdir(tmp) == []
    assert (root / "docs" / "tiny.md").read_text().count("stale") == 2


def test_more_workers_than_cpus_is_warned(built, tmp_path, monkeypatch, capsys):
    many = (os.cpu_count() or 1) + 1
    code, lines = sweep_in_process(tmp_path, monkeypatch, capsys, GOOD.replace("plant.dist_amp", "plant.bogus"),
                                   "--workers", many)
    assert code == 2 and len(lines) == 2, lines  # the warning, then the spec's error: nothing started
    assert lines[0] == (f"ftmanip: warning: --workers {many} is more than the {os.cpu_count()} CPU(s) here: each "
                        "worker is a process of its own (memory) and they share the cores (no speed-up)")
    code, lines = sweep_in_process(tmp_path, monkeypatch, capsys, GOOD.replace("plant.dist_amp", "plant.bogus"),
                                   "--workers", 1)
    assert code == 2 and len(lines) == 1 and "warning" not in lines[0], lines


def test_success_maps_plot_the_varying_factors_of_most_influence(tmp_path):
    """A setting (the same value in every sample) is never an axis; of the varying factors, the
    two of most influence on the error are."""
    import numpy as np

    from ftmanip.analysis.plot import map_axes

    rng = np.random.default_rng(0)
    rows = []
    for i in range(30):
        c, b = float(rng.uniform(0, 1)), float(rng.uniform(0, 1))
        rows.append({"id": i, "status": "ok", "tracking_max": 1e-4 * 10 ** (3 * c) * (1 + 0.01 * b),
                     "factor: velocity": 0.01, "factor: noise": float(rng.uniform(0, 1)),
                     "factor: weak": b, "factor: strong": c})
    rows[0].update(status="failed", tracking_max=None, **{"factor: strong": 1.0})  # a failure is the worst
    factors = ["factor: velocity", "factor: noise", "factor: weak", "factor: strong"]
    axes = map_axes(rows, factors)
    assert axes[0] == "factor: strong" and "factor: velocity" not in axes and len(axes) == 2
    assert map_axes(rows, ["factor: velocity", "factor: strong"]) == ["factor: strong"]
    assert map_axes(rows, ["factor: velocity"]) == []


WORKERS_AFTER_FMUS = r"""
import sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
import ftmanip
from ftmanip.analysis.cluster import local_cluster
from distributed import Client
path = sys.argv[1]
md = read_model_description(path)
d = extract(path, tempfile.mkdtemp(dir=sys.argv[2]))
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
s.instantiate()   # pythonfmu puts the FMU's resources/ (a runtime-only ftmanip) in front of sys.path
assert sys.path[0].startswith(str(d)), sys.path[:2]
cluster = local_cluster(1, sys.argv[2])
try:
    with Client(cluster) as c:
        print(c.submit(lambda: __import__("ftmanip.analysis.sweep").analysis.sweep.__file__).result() ==
              ftmanip.__file__.replace("__init__.py", "analysis/sweep/__init__.py"))
finally:
    cluster.close()
s.freeInstance()
"""


def test_local_workers_import_the_clients_ftmanip_after_fmus_were_loaded(built, tmp_path):
    """A process that loaded an FMU (its bundled, runtime-only ftmanip first on sys.path) and then
    starts the local cluster: the spawned workers import the client's ftmanip, sweep included."""
    from ftmanip.build.project import fmu_path

    r = subprocess.run([sys.executable, "-c", WORKERS_AFTER_FMUS, str(fmu_path("ReferenceTrajectory")), str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip().splitlines()[-1] == "True", r.stdout + r.stderr[-3000:]
