"""Files that are written whole or not at all, and output paths checked before any work.

Every file ftmanip writes (results, figures, FMUs, SSPs) goes through
:func:`atomic_path`: it is written to a fresh temporary name in the destination's folder, flushed
to disk and renamed over the destination.  A writer that fails, runs out of space or is
interrupted leaves the previous file as it was and no temporary file behind; concurrent writers
never share a temporary name.  A folder that is one output (the cross-check export) is built the
same way, beside its destination, by :func:`atomic_dir`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path


class OutputError(OSError):
    """An output path that cannot be written; the message is one line naming it."""


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path: Path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(dest, mode: int | None = None, commit=None):
    """Yield a temporary path beside ``dest``; if the block succeeds, flush it and rename it onto
    ``dest``.  On any exception (including KeyboardInterrupt) the temporary file is removed and
    ``dest`` is untouched.  ``mode`` defaults to 0o666 minus the umask, as ``open`` would give.
    ``commit()``, if given, runs just before the rename and may raise to keep ``dest`` as it was
    (a stop signal that arrived while the file was written)."""
    dest = Path(dest)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, (0o666 & ~_umask()) if mode is None else mode)
        _fsync(tmp)
        if commit is not None:
            commit()
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    with contextlib.suppress(OSError):  # the rename itself to disk; not all file systems allow it
        _fsync(dest.parent)


@contextlib.contextmanager
def atomic_dir(dest):
    """Yield a fresh empty folder beside ``dest``; if the block succeeds it replaces ``dest`` (an
    existing ``dest`` is moved aside, the new folder renamed onto it, then the old one removed).
    On any exception the new folder is removed and ``dest`` is untouched.  Between the two renames
    ``dest`` is briefly absent; the old folder is then still whole under a ``.<name>.*.old`` name."""
    dest = Path(dest)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp"))
    old = None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0o700 is for the build, not the result
        if dest.exists():
            old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".old"))
            os.replace(dest, old / dest.name)
        os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and not dest.exists():  # put the old folder back
            with contextlib.suppress(OSError):
                os.replace(old / dest.name, dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_output_file(path, inputs=()) -> Path:
    """``path`` as a file that can be (over)written, checked before any work is done.

    Creates its missing parent folders and proves the folder writable by creating and removing a
    temporary file there.  Raises :class:`OutputError` naming the path if it is a folder or another
    non-regular file, lies under a file, is one of ``inputs``, or its folder is not writable."""
    path = Path(path)
    where = f"output {path}"
    if path.is_dir():
        raise OutputError(f"{where} is a folder: give a file name")
    if path.exists() and not stat.S_ISREG(path.stat().st_mode):
        raise OutputError(f"{where} exists and is not a regular file")
    for other in inputs:
        if other is not None and Path(other).exists() and path.exists() and os.path.samefile(path, other):
            raise OutputError(f"{where} is the input {other}: refusing to overwrite it")
    check_output_dir(path.parent, what=where)
    return path


def check_output_dir(path, what: str | None = None) -> Path:
    """``path`` as a folder that files can be written into (created if missing); raises
    :class:`OutputError` naming it otherwise."""
    path = Path(path)
    where = what or f"output folder {path}"
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{where}: {parent} is not a folder")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".ftmanip-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{where}: cannot write into {path} ({exc.strerror or exc})") from None
    return path


class Untrusted(OSError):
    """A location that someone other than this user could have written."""


def private_dir(path) -> Path:
    """``path`` created 0700 if missing (parents too); an existing one must be a real folder (not a
    symbolic link) of this user's that no one else can write.  Raises :class:`Untrusted`."""
    path = Path(path)
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = os.lstat(path)
    if not stat.S_ISDIR(st.st_mode):
        raise Untrusted(f"{path} is not a folder (a symbolic link?)")
    if st.st_uid != os.geteuid():
        raise Untrusted(f"{path} is owned by uid {st.st_uid}, not by this user")
    if st.st_mode & 0o022:
        raise Untrusted(f"{path} is writable by others (mode {stat.S_IMODE(st.st_mode):o})")
    return path
