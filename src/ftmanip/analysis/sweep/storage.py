"""A sweep's table: one Parquet file of rows (atomically rewritten as rows arrive, optionally a CSV
beside it), with the spec and what the rows were computed from (the SSPs' digests, the FMUs' build
ids) as metadata, and the checks before a rerun resumes one."""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

from ftmanip.core.validation import quoted
from ftmanip.analysis.sweep.spec import MAX_SAMPLES, ResumeError, Spec, system_name

INPUTS_KEY = b"ftmanip.sweep.inputs"
MAX_TABLE_BYTES = 256 * 2**20  # a resumed table, as its metadata declares it uncompressed


def build_ids(ssp) -> dict:
    """{FMU in the SSP: the ftmanip build id it bundles (or its GUID)}; read once per SSP file.
    Several SSPs: their FMUs together (an FMU of the same name in two SSPs under ``SSP:FMU``
    when its ids differ)."""
    if isinstance(ssp, (tuple, list)):
        out = {}
        for one in ssp:
            for k, v in build_ids(one).items():
                out[k if out.get(k, v) == v else f"{system_name(one)}:{k}"] = v
        return out
    st = os.stat(ssp)
    return _build_ids(str(ssp), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=8)
def _build_ids(ssp: str, mtime_ns: int, size: int) -> dict:
    import io
    import zipfile

    from fmpy import read_model_description

    out = {}
    with zipfile.ZipFile(ssp) as z:
        for n in z.namelist():
            if n.endswith(".fmu"):
                data = io.BytesIO(z.read(n))
                with zipfile.ZipFile(data) as f:
                    try:
                        out[n] = f.read("resources/ftmanip/_fmu_build_id.txt").decode().strip()
                    except KeyError:
                        out[n] = read_model_description(data).guid
    return out


def write_table(rows: list, path, spec, csv: bool = False, sources: dict | None = None) -> None:
    """All rows so far, sorted by id, as Parquet (atomically; metadata: the spec, the build ids
    and ``sources``, :func:`inputs` of ``spec`` by default); ``csv``: also as CSV
    beside it (:func:`csv_path`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ftmanip import __version__
    from ftmanip.core.files import atomic_path

    order = {system_name(p): i for i, p in enumerate(spec.systems)}
    rows = sorted(rows, key=lambda r: (order.get(r.get("system"), len(order)), r["id"]))
    names = list(dict.fromkeys(k for r in rows for k in r))
    table = pa.Table.from_pylist([{k: r.get(k) for k in names} for r in rows])
    sources = inputs(spec, build_ids) if sources is None else sources
    meta = {b"ftmanip.sweep.spec": spec.text.encode(), b"ftmanip.sweep.digest": spec.digest.encode(),
            b"ftmanip.sweep.samples": str(spec.samples).encode(), b"ftmanip.version": __version__.encode(),
            b"ftmanip.fmu_build_ids": json.dumps(build_ids(list(spec.systems))).encode(),
            INPUTS_KEY: json.dumps(sources).encode()}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    if csv:
        import pyarrow.csv as pc

        with atomic_path(csv_path(path)) as tmp:
            pc.write_csv(table, tmp)


def csv_path(output) -> Path:
    """Where ``--csv`` writes the table: beside the Parquet file, with the suffix .csv."""
    return Path(output).with_suffix(".csv")


def check_outputs(spec, output, csv: bool = False) -> None:
    """The table (and its CSV) can be written and is none of the sweep's inputs (the spec, an
    SSP): OutputError in one line, before anything runs."""
    from ftmanip.core.files import OutputError, check_output_file

    ins = [spec.source, *spec.systems]
    out = check_output_file(output, inputs=ins)
    if csv:
        if csv_path(out).resolve() == out.resolve():
            raise OutputError(f"--csv would write {csv_path(out)} over the table {out}: give --output a .parquet name")
        check_output_file(csv_path(out), inputs=ins)


def finished(path, spec, sources: dict | None = None) -> list:
    """The rows of an earlier run of the same sweep at ``path`` (empty if none), checked
    (:func:`read_table`): ResumeError if they cannot be resumed."""
    return read_table(path, spec, inputs(spec, build_ids) if sources is None else sources)


def inputs(spec: Spec, build_ids) -> dict:
    """{system name: {"ssp_sha256": the SSP file's digest, "fmu_build_ids": ``build_ids(ssp)``}}:
    what a table's rows were computed from (:func:`write_table` keeps it as metadata)."""
    out = {}
    for p in spec.systems:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            while chunk := f.read(1 << 20):
                h.update(chunk)
        out[system_name(p)] = {"ssp_sha256": h.hexdigest(), "fmu_build_ids": build_ids(p)}
    return out


def read_table(path, spec: Spec, now: dict) -> list:
    """The rows of an earlier run of this sweep at ``path`` ([] if there is none), after checking
    that it can be resumed: a Parquet table of at most :data:`MAX_SAMPLES` rows and
    :data:`MAX_TABLE_BYTES` (as its metadata declares them, before any column is read), written
    for the same spec (digest), its rows computed from the same SSP contents and FMU builds as
    ``now`` (:func:`inputs`), with unique, well-formed keys (a system of the spec, an id >= 0).
    ResumeError in one line otherwise."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        return []
    where = f"{path} (to resume)"
    try:
        pf = pq.ParquetFile(path)
        md = pf.metadata
        declared = sum(md.row_group(i).column(j).total_uncompressed_size
                       for i in range(md.num_row_groups) for j in range(md.num_columns))
        if md.num_rows > MAX_SAMPLES or declared > MAX_TABLE_BYTES:
            raise ResumeError(f"{where}: declares {md.num_rows:,} rows and {declared:,} bytes: the limits are "
                            f"{MAX_SAMPLES:,} rows and {MAX_TABLE_BYTES:,} bytes")
        meta = pf.schema_arrow.metadata or {}
        digest = meta.get(b"ftmanip.sweep.digest", b"").decode("utf-8", "replace")
        if digest != spec.digest:
            raise ResumeError(f"{path} holds the results of another sweep (spec digest {quoted(digest or 'none', 20, True)}, "
                            f"this one {spec.digest}): give another --output, or remove it")
        try:
            then = json.loads(meta[INPUTS_KEY])
        except (KeyError, ValueError):
            then = None
        if not isinstance(then, dict):
            raise ResumeError(f"{path} does not record the SSPs and FMU builds its rows come from (an older ftmanip): "
                            "give another --output, or remove it")
        rows = pf.read().to_pylist()
    except (OSError, pa.ArrowException) as exc:
        raise ResumeError(f"{where}: not a readable Parquet table ({quoted(' '.join(str(exc).split()), 120, True)})") from None
    first = system_name(spec.systems[0])
    seen = set()
    for r in rows:
        i, s = r.get("id"), r.get("system") or first
        if not isinstance(i, int) or isinstance(i, bool) or i < 0 or s not in now:
            raise ResumeError(f"{where}: a row has sample id {quoted(i)} of system {quoted(s)}: ids are whole numbers "
                            f">= 0 of the systems {', '.join(now)}")
        if (s, i) in seen:
            raise ResumeError(f"{where}: sample {i} of {s} appears twice: the table was edited; remove it")
        seen.add((s, i))
    for s in sorted({s for s, _ in seen}):
        was, now_s = then.get(s) or {}, now[s]
        for key, what in (("ssp_sha256", "the SSP's contents"), ("fmu_build_ids", "the FMU build ids")):
            if was.get(key) != now_s[key]:
                raise ResumeError(f"{path}: its rows of {s} were computed with other inputs ({what} differ): resuming "
                                "would mix two systems in one table; give another --output, or remove it")
    return rows
