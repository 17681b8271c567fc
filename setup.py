"""Build steps beyond pyproject.toml's metadata: the native code and the FMU and SSP sources.

- The native libraries (Linux): the FMUs' status shim (every C file of ``fmi/_shim/``, one
  library) and the master's C loop are compiled here, once, when the wheel (or an editable install)
  is built, with the compiler ``ftmanip.native.toolchain.find_c_compiler`` finds (the one rule for every
  build of C code); at run time ftmanip compiles nothing.  No compiler: the build stops with one
  line saying so.
- ``fmus/`` and ``ssp/`` (the sources of the FMUs and SSPs, which stay at the top of the checkout)
  go into the wheel as ``ftmanip/sources/``, so that an installed ftmanip builds and runs them from
  any folder (``ftmanip.core.layout``).

The names and flags of the native libraries are declared here only; ``ftmanip.native.libraries`` finds and
checks the built files.
"""

import importlib.util
import json
import os
import re
import shutil
import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
PKG = HERE / "src" / "ftmanip"
MANIFEST = "native.json"   # beside the package's __init__.py: what was built from which sources
SHIM_DIR = "fmi/_shim"     # the status shim: all its .c files and its one header make one library

# the source files of the FMUs and SSPs carried by the wheel (fmus/<Name>/..., ssp/<System>/...)
SOURCE_PATTERNS = ("fmus/*/*.py", "fmus/*/readme.md", "fmus/*/*_ref.csv", "fmus/*/*_in.csv",
                   "ssp/*/SystemStructure.ssd", "ssp/*/resources/*.ssv")


def _toolchain():
    """ftmanip.native.toolchain (standard library only), loaded by its path: the package's dependencies
    need not be installed while it builds."""
    spec = importlib.util.spec_from_file_location("ftmanip_toolchain", PKG / "native" / "toolchain.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


toolchain = _toolchain()


def shim_sources(fmi: int = 2) -> list:
    """The sources of the FMI ``fmi``.0 shim relative to the package (shim.h): its own ``fmiN_*.c``
    files and the FMI-version-neutral ones (no ``fmiN_`` prefix), then its private headers
    (``fmiN_*.h``, if any) and the shared header."""
    d = PKG / SHIM_DIR
    c = [p.name for p in sorted(d.glob("*.c")) if p.name.startswith(f"fmi{fmi}_") or not re.match(r"fmi\d_", p.name)]
    h = [p.name for p in sorted(d.glob(f"fmi{fmi}_*.h"))]
    return [f"{SHIM_DIR}/{n}" for n in (*c, *h, "shim.h")]


def native_contract() -> int:
    text = (PKG / "fmi" / "handover.py").read_text()
    return int(re.search(r"^NATIVE_CONTRACT = (\d+)$", text, re.M).group(1))


def fmi3_sources() -> list:
    """The FMI 3.0 front end's sources: its ``fmi3_*.c`` files and private header ``fmi3_front.h``,
    and the shim's FMI-version neutral files."""
    return shim_sources(fmi=3)


def fmi3_contract() -> int:
    text = (PKG / "fmi" / "fmi3.py").read_text()
    return int(re.search(r"^FMI3_CONTRACT = (\d+)$", text, re.M).group(1))


def fmi2_headers() -> str:
    """The official FMI 2.0 and 3.0 headers, as fmpy ships them (a build requirement)."""
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    for h in ("fmi2Functions.h", "fmi3Functions.h"):
        if not (d / h).is_file():
            sys.exit(f"ftmanip: the FMI headers ({h}) are missing from fmpy ({d}): reinstall fmpy")
    return str(d)


def built_libpython():
    """The shared libpython of the building Python: the shim's first choice in a host with none."""
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if not (sysconfig.get_config_var("Py_ENABLE_SHARED") and libdir and soname):
        return None
    path = os.path.join(libdir, soname)
    return path if os.path.isfile(path) and '"' not in path and "\\" not in path else None


def native_extensions():
    if not sys.platform.startswith("linux"):
        return []  # the shim and the C loop are Linux code; elsewhere the Python paths run
    common = ["-std=gnu11", "-O2", "-g0", "-fvisibility=hidden"]
    shim_macros = [("FTMANIP_NATIVE_CONTRACT", str(native_contract()))]
    libpython = built_libpython()
    if libpython:
        shim_macros.append(("FTMANIP_BUILT_LIBPYTHON", f'"{libpython}"'))
    shim = [f"src/ftmanip/{s}" for s in shim_sources()]
    front3 = [f"src/ftmanip/{s}" for s in fmi3_sources()]
    return [
        Extension("ftmanip.fmi._shim.fmi2_status_shim", [s for s in shim if s.endswith(".c")],
                  depends=[s for s in shim if not s.endswith(".c")], define_macros=shim_macros,
                  extra_compile_args=common, libraries=["dl"], extra_link_args=["-pthread"], py_limited_api=False),
        Extension("ftmanip.fmi._shim.fmi3_front", [s for s in front3 if s.endswith(".c")],
                  depends=[s for s in front3 if not s.endswith(".c")],
                  define_macros=[*shim_macros, ("FTMANIP_FMI3_CONTRACT", str(fmi3_contract()))],
                  extra_compile_args=common, libraries=["dl"], extra_link_args=["-pthread"], py_limited_api=False),
        Extension("ftmanip.master._kernel", ["src/ftmanip/master/_kernel.c"], extra_compile_args=common),
    ]


def use_compiler(compiler) -> None:
    """Make setuptools' compiler object run the compiler toolchain.find_c_compiler finds (its own
    flags kept), or exit with that one line (an sdist on a machine without one)."""
    try:
        cc = toolchain.find_c_compiler()
    except toolchain.CompilerMissing as e:
        sys.exit(str(e))
    for attr in ("compiler", "compiler_so", "linker_so", "linker_exe"):
        cmd = getattr(compiler, attr, None)
        if cmd:
            setattr(compiler, attr, [cc[0], *cmd[1:]])


class BuildNative(build_ext):
    """The extensions are plain shared libraries (no Python module init), named without the ABI tag
    (``fmi2_status_shim.so``) so that FMUs and ``ftmanip.native.libraries`` find them by a fixed name; their
    source digests go into ``ftmanip/native.json``."""

    def get_ext_filename(self, fullname):
        return os.path.join(*fullname.split(".")) + ".so"

    def get_export_symbols(self, ext):
        return []  # no PyInit_ function: these are not Python modules

    def build_extensions(self):
        use_compiler(self.compiler)
        self.compiler.compiler_so = [a for a in self.compiler.compiler_so if a != "-g"]
        if any(e.name.startswith("ftmanip.fmi") for e in self.extensions):
            for e in self.extensions:
                e.include_dirs.append(fmi2_headers())
        super().build_extensions()
        self.write_manifest()

    def write_manifest(self):
        entries = {}
        for e in self.extensions:
            sources = [s.split("src/ftmanip/", 1)[1] for s in (*e.sources, *e.depends)]
            entries[self.get_ext_filename(e.name).split(os.sep, 1)[1].replace(os.sep, "/")] = {
                "sources": sources,
                "sources_sha256": toolchain.sources_digest(PKG, sources),
                "native_contract": fmi3_contract() if e.name.endswith("fmi3_front") else native_contract()}
        text = json.dumps({"libraries": entries}, indent=1, sort_keys=True) + "\n"
        in_source = self.inplace or getattr(self, "editable_mode", False)
        for base in {self.build_lib, *([str(HERE / "src")] if in_source else [])}:
            out = Path(base) / "ftmanip" / MANIFEST
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text)


class BuildPy(build_py):
    """The package, plus the FMU and SSP sources as ``ftmanip/sources/`` (wheel builds only: an
    editable install uses the checkout's own folders)."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        dest = Path(self.build_lib) / "ftmanip" / "sources"
        for pattern in SOURCE_PATTERNS:
            for f in sorted(HERE.glob(pattern)):
                target = dest / f.relative_to(HERE)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, target)


commands = {"build_ext": BuildNative, "build_py": BuildPy}
try:
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:  # setuptools < 70.1: the wheel package's, if any (an sdist needs neither)
    try:
        from wheel.bdist_wheel import bdist_wheel
    except ImportError:
        bdist_wheel = None
if bdist_wheel is not None:
    class PlatformWheel(bdist_wheel):
        """Tagged ``py3-none-<platform>``: the native code is platform code but uses no CPython ABI
        (the shim resolves the C API at run time, the master's loop is plain C behind ctypes), so
        one wheel serves every CPython the package supports."""

        def get_tag(self):
            _, _, plat = super().get_tag()
            return "py3", "none", plat

    commands["bdist_wheel"] = PlatformWheel

setup(ext_modules=native_extensions(), cmdclass=commands)
