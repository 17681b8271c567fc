"""The Dask cluster a sweep runs on: a local one that admits only its owner, or a trusted one.

:func:`local_cluster` starts worker processes on this machine behind Dask's temporary TLS
credentials (``security=True``): only this process holds them, so another local user can neither
reach the scheduler nor have the workers run code.  A scheduler given by address, and its
workers, can run code in this process (results are pickles): trusted clusters only.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sys


def local_cluster(workers: int | None, scratch: str):
    """A ``LocalCluster`` of ``workers`` processes (default: one per core) that admits only its
    owner: Dask's temporary TLS credentials (``security=True``), held by this process only, so
    another local user cannot connect to the scheduler or the workers and have them run code.
    The workers unpack into ``scratch``; they do not take the terminal's stop signals (the
    client stops them)."""
    import warnings

    import dask
    from dask.distributed import LocalCluster

    _workers_import_this_ftmanip()

    # the HTTP servers (not behind TLS) answer health checks only: no pages about the work
    health = ["distributed.http.health"]
    with dask.config.set({"distributed.scheduler.http.routes": health, "distributed.worker.http.routes": health,
                          "distributed.worker.preload": [__name__], "temporary-directory": scratch}), \
            warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
        return LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=logging.ERROR, local_directory=scratch,
                            security=True)


def _workers_import_this_ftmanip() -> None:
    """Spawned workers start with this process's ``sys.path``.  Where FMUs were loaded here first,
    pythonfmu has put their ``resources/`` folders in front, and a worker would import the copy of
    ftmanip an FMU bundles: its runtime only, without this module or the sweep.  The folder this
    ftmanip was imported from goes first."""
    import ftmanip

    home = os.path.dirname(os.path.dirname(os.path.abspath(ftmanip.__file__)))
    if not sys.path or sys.path[0] != home:
        sys.path.insert(0, home)


def dask_setup(worker=None):
    """Dask's preload hook, run in each local worker process as it starts: the terminal's Ctrl-C
    (and a hang-up) reach the whole process group, but stopping is the client's to do (it keeps
    the finished rows, then closes the workers), so the workers ignore SIGINT and SIGHUP."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)


@contextlib.contextmanager
def cluster(workers, scheduler, security, release=None):
    """(client, scratch folder of the local cluster or None): a local cluster of ``workers``
    (:func:`local_cluster`), or the client of ``scheduler`` with ``security``.  Closed, and the
    scratch folder removed, however the block ends; the teardown itself is not interrupted (a
    signal during it is raised after it).  ``release()`` runs on every worker first."""
    import tempfile

    import dask
    from dask.distributed import Client

    from ftmanip.core.interrupt import Deferred

    local = client = None
    scratch = tempfile.mkdtemp(prefix="ftmanip-sweep-") if scheduler is None else None
    # the workers' statistical profiler samples every thread's stack every 10 ms, under the GIL the
    # FMUs' Python code needs: off (bench_sweep.py measures the difference)
    config = {"distributed.worker.profile.enabled": False, **({"temporary-directory": scratch} if scratch else {})}
    try:
        with dask.config.set(config):
            with Deferred() as starting:  # a half-started cluster cannot be closed: start it whole first
                try:
                    if scheduler is None:
                        local = local_cluster(workers, scratch)
                        client = Client(local)
                    else:
                        client = Client(scheduler, security=security)
                except Exception:
                    if starting.signum is None:
                        raise  # else the signal (SIGTERM to the group) is why the workers did not start
            starting.raise_pending()
            yield client, scratch
    finally:
        with Deferred() as late:
            if client is not None:
                if release is not None:
                    with contextlib.suppress(Exception):  # workers already gone
                        client.run(release)  # e.g. the workers' unpacked FMUs
                with contextlib.suppress(Exception):
                    client.close()
            if local is not None:
                with contextlib.suppress(Exception):
                    local.close()
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)
        if sys.exc_info()[0] is None:
            late.raise_pending()
