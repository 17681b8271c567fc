"""Build a pythonfmu 0.7.0 FMU that carries its own copy of ftmanip's runtime.

    from ftmanip.build.fmu import build_fmu
    fmu = build_fmu(Path("fmus/Toy/Toy.py"), Path("build/fmus"))

What build_fmu does (in-process, pythonfmu's FmuBuilder library API):
1. bundles the runtime part of the ftmanip package (:func:`runtime_files`: the import closure of
   the project's slave scripts; default: the imported package's files) as resources/ftmanip and
   bakes a build id ``<__version__>+<sha256[:16] of the bundled files>`` into
   resources/ftmanip/_fmu_build_id.txt;
2. ships the slave script unchanged as resources/<Name>_ftimpl.py and generates the slave module
   resources/<Name>.py = guard (ftmanip/fmi/_guard.py pasted verbatim, module constant
   FTMANIP_BUILD_ID) + ``from <Name>_ftimpl import *`` + a call wrapping the class __init__. At FMU
   load the guard imports the bundled copy if no ftmanip is imported yet, and otherwise requires
   the imported ftmanip to have the same build id; instantiation fails (fmi2Instantiate returns
   NULL, message logged with fmi2Fatal) naming both ids;
3. runs FmuBuilder.build_FMU with canGetAndSetFMUstate/canSerializeFMUstate true; the
   modelDescription comes from FtSlave.to_xml (units, min/max, ModelStructure, ...);
4. post-processes the zip: modelDescription options, DefaultExperiment override, and on linux64
   puts the status shim (compiled from the C files of _shim/ by the build backend into one library
   of the package, ``ftmanip.native.libraries.SHIM``; _shim/shim.h says which file does what) in front of the pythonfmu binary so that fmi2Error and
   fmi2Warning reach the importer (see the shim's header).  Nothing is compiled here.
"""
from __future__ import annotations

import ast
import os
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Optional, Sequence, Tuple
from xml.dom.minidom import parseString
import xml.etree.ElementTree as ET

from ftmanip.core import layout
from ftmanip.fmi import _guard
from ftmanip.native import libraries as native
from ftmanip.core.files import atomic_path

FMI_DIR = Path(__file__).resolve().parents[1] / "fmi"   # the FMI glue the FMUs bundle
SHIM_DIR = FMI_DIR / "_shim"   # the shim's C files and header, compiled by setup.py (in a checkout and the sdist)
# the FMI 2.0 shim's C files: fmi2_*.c and the FMI-version-neutral ones (_shim/shim.h; setup.py)
SHIM_SOURCES = tuple(p for p in sorted(SHIM_DIR.glob("*.c"))
                     if p.name.startswith("fmi2_") or not re.match(r"fmi\d_", p.name))
SHIM_HEADER = SHIM_DIR / "shim.h"
REAL_LIB_NAME = "pythonfmu-export.so"
# The pythonfmu whose C++ wrapper and slave interface the shim was verified against (pyproject pins
# it): its findClass leaks, exit-time double free and Py_Initialize are what the shim works around.
PYTHONFMU_VERSION = "0.7.0"


def require_pythonfmu() -> None:
    """An OSError in one line unless the pythonfmu that builds is the verified one."""
    import pythonfmu

    found = getattr(pythonfmu, "__version__", "unknown")
    if found != PYTHONFMU_VERSION:
        raise OSError(f"pythonfmu {found} is installed, but the FMUs' native code is verified against pythonfmu "
                      f"{PYTHONFMU_VERSION} only: pip install pythonfmu=={PYTHONFMU_VERSION}")


def default_package_dir() -> Path:
    import ftmanip
    return Path(ftmanip.__file__).resolve().parent


def package_version(package_dir: Path) -> str:
    m = re.search(r"""^__version__\s*=\s*['"]([^'"]+)['"]""", (package_dir / "__init__.py").read_text(), re.M)
    return m.group(1) if m else "0+unknown"


def compute_build_id(package_dir: Path, files=None) -> str:
    """version + digest of the runtime ``files`` of package_dir (default: :func:`runtime_files`)."""
    package_dir = Path(package_dir)
    files = runtime_files(package_dir) if files is None else files
    return f"{package_version(package_dir)}+{_guard.ftmanip_source_hash(str(package_dir), files)}"


# what the FMI 3.0 front end imports by name (fmi/_shim/fmi3_front.c), besides the slave scripts
FRONT_END_IMPORTS = "import ftmanip.fmi.fmi3"


def slave_scripts() -> list[Path]:
    """The project's slave scripts, fmus/<Name>/<Name>.py."""
    return sorted(p for p in layout.fmu_dir().glob("*/*.py") if p.stem == p.parent.name)


def runtime_files(package_dir: Path, scripts=None) -> list[str]:
    """The files an FMU bundles: the import closure of the slave scripts (default: the project's)
    and of the FMI 3.0 front end, the package's ``__init__`` and the guard (pasted into every slave
    module).  One list for every FMU, so that FMUs built together share one build id."""
    package_dir = Path(package_dir)
    scripts = slave_scripts() if scripts is None else [Path(s) for s in scripts]
    # the closure is parsed once per state of the sources (``ftmanip build`` asks for every FMU)
    key = (str(package_dir), *map(_stamp, sorted(package_dir.rglob("*.py"))), None, *map(_stamp, scripts))
    if key not in _RUNTIME_FILES:
        closure = runtime_closure([*(s.read_text() for s in scripts), FRONT_END_IMPORTS], package_dir)
        _RUNTIME_FILES.clear()
        _RUNTIME_FILES[key] = sorted(closure | {"__init__.py", "fmi/_guard.py"})
    return list(_RUNTIME_FILES[key])


_RUNTIME_FILES: dict = {}


def _stamp(path: Path) -> tuple:
    st = path.stat()
    return str(path), st.st_mtime_ns, st.st_size


def ftmanip_imports(source: str, module: str = "") -> set[str]:
    """The ftmanip modules a Python source imports anywhere (top level or in functions), by name:
    ``ftmanip.x`` for ``from ftmanip import x`` where x is a module, else the imported module.
    ``module`` is the source's own dotted name, for relative imports."""
    tree = ast.parse(source)
    package = module.rsplit(".", 1)[0] if module and not module.endswith("__init__") else module
    package = package.removesuffix(".__init__")
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "ftmanip"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(p for p in (*parts, base) if p)
            if base.split(".")[0] == "ftmanip":
                found.add(base)
                found |= {f"{base}.{a.name}" for a in node.names}
    return found


def runtime_closure(sources, package_dir: Path) -> set[str]:
    """The files (relative to package_dir, '/'-separated) of the ftmanip modules that ``sources``
    (Python source texts) import, directly or through each other, with their packages' __init__."""
    package_dir = Path(package_dir)

    def file_of(name):
        rel = "/".join(name.split(".")[1:])
        for cand in (f"{rel}.py", f"{rel}/__init__.py" if rel else "__init__.py"):
            if (package_dir / cand).is_file():
                return cand
        return None  # a name imported from a module (a function, a class): its module counts

    todo = [name for src in sources for name in ftmanip_imports(src)]
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # the packages on the way
        rel = file_of(name)
        if rel is None or rel in seen:
            continue
        seen.add(rel)
        todo += ftmanip_imports((package_dir / rel).read_text(), name + (".__init__" if rel.endswith("__init__.py") else ""))
    return seen


def _guarded_script(script: Path, build_id: str, impl_module: str) -> str:
    """The FMU's slave module: guard + ``from <impl_module> import *``. The user's script is shipped
    unchanged as <impl_module>.py. pythonfmu re-executes the slave module's source at every
    instantiation (findClass); with the class living in the impl module that re-execution creates
    no new class objects, and it binds only a stub class, so that what findClass leaks (a list of
    each bound class's MRO, an extra Py_DECREF of the module dict) holds nothing of the FMU: its
    modules can be freed once the FMU is gone (tests/fmi/test_load_unload.py, docs/notes/fmi-glue.md)."""
    guard_src = (FMI_DIR / "_guard.py").read_text()
    return (
        "# ---- ftmanip FMU slave module: generated by ftmanip.build.fmu, do not edit ----\n"
        "_ftmanip_first_load = 'FTMANIP_BUILD_ID' not in globals()\n"
        "if not _ftmanip_first_load:\n"
        "    # pythonfmu 0.7.0's findClass() re-executes this source at every instantiation, then\n"
        "    # Py_DECREFs the module dict it only borrowed: the reference it drops.\n"
        "    ftmanip_incref(globals())\n"
        f"FTMANIP_BUILD_ID = {build_id!r}\n"
        f"FTMANIP_IMPL_MODULE = {impl_module!r}\n"
        f"{guard_src}\n"
        "_FTMANIP_RESOURCES = _ft_os.path.dirname(_ft_os.path.abspath(__file__))\n"
        "if _ftmanip_first_load:\n"
        "    ftmanip_guard(FTMANIP_BUILD_ID, _FTMANIP_RESOURCES)\n"
        f"    from {impl_module} import *  # noqa: F401,F403  (the slave class)\n"
        "    ftmanip_guard_classes(vars(_ft_sys.modules[FTMANIP_IMPL_MODULE]), FTMANIP_BUILD_ID, _FTMANIP_RESOURCES)\n"
        "    _FTMANIP_SLAVE_NAME = ftmanip_slave_name(_ft_sys.modules[FTMANIP_IMPL_MODULE])\n"
        "elif _FTMANIP_SLAVE_NAME:\n"
        "    # findClass keeps (leaks) a list of the MRO of every class bound here: let it see a stub\n"
        "    # under the slave's name (it then takes the class of that name from the module)\n"
        "    locals()[_FTMANIP_SLAVE_NAME] = ftmanip_find_class_stub()\n"
    )


def shim_library() -> Path | None:
    """The package's compiled status shim (None off Linux, where FMUs carry pythonfmu's binary
    alone).  Without it an FMU would silently lose its documented statuses (fmi2Error for a bad
    parameter, ...), so a missing one is an OSError in one line, not an FMU without the shim."""
    return native.library(native.SHIM) if native.supported() else None


def _postprocess_md(xml_bytes: bytes, default_experiment: Optional[Tuple[float, float, float]]) -> bytes:
    root = ET.fromstring(xml_bytes)
    for el in root.iter():
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    cs = root.find("CoSimulation")
    cs.set("canGetAndSetFMUstate", "true")
    cs.set("canSerializeFMUstate", "true")
    if default_experiment is not None:
        de = root.find("DefaultExperiment")
        if de is None:
            de = ET.Element("DefaultExperiment")
            # schema order: ... LogCategories?, DefaultExperiment?, VendorAnnotations?, ModelVariables
            root.insert(list(root).index(root.find("ModelVariables")), de)
        start, stop, step = default_experiment
        de.attrib.update(startTime=repr(float(start)), stopTime=repr(float(stop)), stepSize=repr(float(step)))
    return parseString(ET.tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def build_fmu(script: Path, dest_dir: Path, project_files: Sequence[Path] = (), *,
              package_dir: Optional[Path] = None,
              default_experiment: Optional[Tuple[float, float, float]] = None,
              shim: bool = True, documentation_folder: Optional[Path] = None) -> Path:
    """Build ``<modelIdentifier>.fmu`` from a slave script into dest_dir and return its path.

    project_files: extra files/directories copied into resources/ (next to the script).
    package_dir: the ftmanip package directory to bundle (default: the imported ftmanip).
    default_experiment: (start, stop, step) written to DefaultExperiment (overrides the class's).
    shim: put the package's status shim in front of the linux64 pythonfmu binary.
    """
    import pythonfmu
    from pythonfmu import FmuBuilder

    require_pythonfmu()
    if not (Path(pythonfmu.__file__).parent / "resources" / "binaries").is_dir():
        raise RuntimeError(f"pythonfmu was imported from {Path(pythonfmu.__file__).parent}, a copy bundled in an "
                           "FMU (no binaries): build FMUs in a process that imports pythonfmu before loading FMUs")

    script = Path(script).resolve()
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    package_dir = Path(package_dir).resolve() if package_dir else default_package_dir()
    runtime = runtime_files(package_dir)
    outside = runtime_closure([script.read_text()], package_dir) - set(runtime)
    if outside:
        raise OSError(f"{script.name} imports ftmanip modules that FMUs do not carry ({', '.join(sorted(outside))}): "
                      "an FMU bundles ftmanip's runtime only (the import closure of the slave scripts under fmus/)")
    build_id = compute_build_id(package_dir, runtime)
    stem = script.stem
    path_before = list(sys.path)
    env_before = os.environ.get(_guard.FTMANIP_BUILD_ENV)
    with tempfile.TemporaryDirectory(prefix="ftmanip_fmu_") as td:
        td = Path(td)
        src = td / "src"
        src.mkdir()
        impl = f"{stem}_ftimpl"
        (src / script.name).write_text(_guarded_script(script, build_id, impl))
        shutil.copy2(script, src / f"{impl}.py")
        pkg = td / "bundle" / "ftmanip"
        for rel in runtime:
            (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(package_dir / rel, pkg / rel)
        (pkg / _guard.FTMANIP_BUILD_ID_FILE).write_text(build_id + "\n")
        out = td / "out"
        sys.modules.pop(stem, None)
        sys.modules.pop(impl, None)
        os.environ[_guard.FTMANIP_BUILD_ENV] = "1"
        try:
            raw = FmuBuilder.build_FMU(src / script.name, dest=out,
                                       project_files=[pkg, src / f"{impl}.py", *map(Path, project_files)],
                                       documentation_folder=documentation_folder,
                                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        finally:
            if env_before is None:
                os.environ.pop(_guard.FTMANIP_BUILD_ENV, None)
            else:
                os.environ[_guard.FTMANIP_BUILD_ENV] = env_before
            sys.modules.pop(stem, None)          # pythonfmu imported the script by name
            sys.modules.pop(impl, None)
            sys.path[:] = path_before            # ... and left its folder on sys.path
        raw = Path(raw)
        model_id = raw.stem
        shim_so = shim_library() if shim else None
        final = dest_dir / raw.name
        tmp_final = td / ("final_" + raw.name)
        with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(tmp_final, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = _postprocess_md(data, default_experiment)
                elif shim_so is not None and item.filename == f"binaries/linux64/{model_id}.so":
                    zout.writestr(f"binaries/linux64/{REAL_LIB_NAME}", data)
                    data = shim_so.read_bytes()
                zout.writestr(item.filename, data)
        with atomic_path(final) as part:  # a concurrent reader never sees half an FMU
            shutil.copyfile(tmp_final, part)
    return final
