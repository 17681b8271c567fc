"""What every build of C code uses: the C compiler, and the digest of a native library's sources.

Standard library only: ``setup.py`` loads this file by its path at build time (when the package's
dependencies may not be installed), ``ftmanip.native.libraries`` checks the built libraries with the same
digest, and the tests and benchmarks that compile C code (hosts, stand-ins) find the compiler here.
At run time ftmanip compiles nothing.
"""
from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import sysconfig
from pathlib import Path
from typing import Iterable, List

__all__ = ["CompilerMissing", "find_c_compiler", "sources_digest"]

# tried in this order when neither $CC nor the compiler Python was built with is on PATH
FALLBACKS = ("cc", "gcc", "clang")


class CompilerMissing(OSError):
    """No C compiler: the message is one line saying what to install."""


def find_c_compiler() -> List[str]:
    """The C compiler's command: ``$CC`` if set, else the compiler this Python was built with
    (sysconfig's ``CC``) if it is on PATH, else the first of cc, gcc, clang on PATH.

    The first word is resolved to its path; further words (``CC="ccache gcc"``) are kept.

    Raises
    ------
    CompilerMissing
        one line: which compiler was looked for, and how to get one.
    """
    env = os.environ.get("CC", "").strip()
    if env:
        words = shlex.split(env)
        found = shutil.which(words[0])
        if found is None:
            raise CompilerMissing(f"ftmanip: no C compiler found (CC={env!r}: {words[0]!r} is not on PATH): "
                                  "building ftmanip compiles its native code (the FMUs' status shim, the master's "
                                  "C loop); install gcc (or set CC), or install a prebuilt ftmanip wheel")
        return [found, *words[1:]]
    built = shlex.split(sysconfig.get_config_var("CC") or "")
    candidates = [built] if built else []
    candidates += [[name] for name in FALLBACKS]
    for words in candidates:
        found = shutil.which(words[0])
        if found is not None:
            return [found, *words[1:]]
    tried = ", ".join(dict.fromkeys(w[0] for w in candidates))
    raise CompilerMissing(f"ftmanip: no C compiler found ({tried}: none is on PATH): building ftmanip compiles its "
                          "native code (the FMUs' status shim, the master's C loop); install gcc (or set CC), or "
                          "install a prebuilt ftmanip wheel")


def sources_digest(root: Path, sources: Iterable[str]) -> str:
    """sha256 over the sources of one library (paths relative to ``root``, '/'-separated, in the
    given order), each as its path, a NUL, its bytes and a NUL: what ``native.json`` records."""
    h = hashlib.sha256()
    for rel in sources:
        h.update(rel.encode() + b"\0")
        h.update((Path(root) / rel).read_bytes())
        h.update(b"\0")
    return h.hexdigest()
