"""The TLS credentials of ``ftmanip sweep --scheduler``: the --tls-* files, or Dask's configuration."""

from __future__ import annotations

from pathlib import Path

from ftmanip.cli.errors import CliError


def security(a):
    """The Security for --scheduler: the --tls-* files, else Dask's configuration; None for the
    local cluster (which makes its own credentials)."""
    files = {"--tls-ca-file": a.tls_ca_file, "--tls-cert": a.tls_cert, "--tls-key": a.tls_key}
    given = {k: v for k, v in files.items() if v}
    if a.scheduler is None:
        if given:
            raise CliError(f"{', '.join(given)} need(s) --scheduler: the local cluster makes its own credentials", 2)
        return None
    for k, v in given.items():
        if not Path(v).is_file():
            raise CliError(f"{k} {v}: no such file", 2)
    from distributed import Security

    if not given:
        return Security()  # distributed.comm.tls.* of Dask's configuration, if any
    if not (a.tls_ca_file and a.tls_cert):
        raise CliError("--scheduler with TLS needs --tls-ca-file and --tls-cert (and --tls-key unless the "
                       "certificate file holds the key)", 2)
    return Security(tls_ca_file=a.tls_ca_file, tls_client_cert=a.tls_cert, tls_client_key=a.tls_key,
                    require_encryption=True)
