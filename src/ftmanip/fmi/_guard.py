# Build-id guard for FMUs that bundle the ftmanip package.
#
# This file is self-contained (stdlib only) on purpose: ftmanip.build.fmu pastes its source
# verbatim at the top of every generated slave script, so the guard runs before the slave
# script imports anything from ftmanip and does not depend on whichever ftmanip copy is loaded.
# ftmanip.build.fmu imports the same functions to compute the build id at build time.
import hashlib as _ft_hashlib
import os as _ft_os
import sys as _ft_sys

FTMANIP_BUILD_ID_FILE = "_fmu_build_id.txt"   # written into the bundled package by the builder
FTMANIP_BUILD_ENV = "FTMANIP_FMU_BUILDING"     # set by the builder while pythonfmu imports the script


# An FMU bundles the runtime part of ftmanip only: the import closure of the slave scripts under
# fmus/, computed when the FMU is built (ftmanip.build.fmu.runtime_files), plus this guard.  The
# build id hashes exactly those files; a bundled copy is compared file for file with the imported one.


def ftmanip_package_files(pkg_dir):
    """Paths relative to pkg_dir ('/'-separated, sorted) of the Python files of a bundled copy."""
    out = []
    for base, dirs, files in _ft_os.walk(pkg_dir):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        rel = _ft_os.path.relpath(base, pkg_dir).replace(_ft_os.sep, "/")
        out += [f if rel == "." else f"{rel}/{f}" for f in files if f.endswith(".py")]
    return sorted(out)


def ftmanip_source_hash(pkg_dir, files):
    """sha256 over ``files`` of pkg_dir (relative path + bytes; a missing file counts as missing)."""
    h = _ft_hashlib.sha256()
    for rel in sorted(files):
        f = _ft_os.path.join(pkg_dir, *rel.split("/"))
        h.update(rel.encode() + b"\0")
        if _ft_os.path.isfile(f):
            with open(f, "rb") as fh:
                h.update(fh.read())
        else:
            h.update(b"\1missing")
        h.update(b"\0")
    return h.hexdigest()[:16]


def ftmanip_build_id_of(module, files):
    """Build id of an imported ftmanip module: the baked id of a bundled copy, else computed from
    its copies of ``files`` (the runtime files of the FMU asking; cached on the module per list)."""
    key = tuple(sorted(files))
    cached = getattr(module, "__fmu_build_ids__", None)
    if cached and key in cached:
        return cached[key]
    f = getattr(module, "__file__", None)
    if not f:
        return "unknown (namespace package)"
    pkg = _ft_os.path.dirname(_ft_os.path.abspath(f))
    idf = _ft_os.path.join(pkg, FTMANIP_BUILD_ID_FILE)
    if _ft_os.path.exists(idf):
        with open(idf) as fh:
            bid = fh.read().strip()
    else:
        bid = f"{getattr(module, '__version__', '?')}+{ftmanip_source_hash(pkg, key)}"
    try:
        if cached is None:
            cached = module.__fmu_build_ids__ = {}
        cached[key] = bid
    except Exception:  # noqa: BLE001
        pass
    return bid


def ftmanip_guard(expected, resources_dir):
    """Make sure the ftmanip that the slave will use is the one bundled in resources_dir.

    - nothing imported yet: import the bundled copy explicitly from resources_dir;
    - an ftmanip is already imported (another FMU's copy, or an installed one): its build id
      must equal `expected`, otherwise raise ImportError naming both ids and locations."""
    if _ft_os.environ.get(FTMANIP_BUILD_ENV):
        return
    # pythonfmu inserts the resources folder into sys.path at every instantiation: drop repeats
    while _ft_sys.path.count(resources_dir) > 1:
        _ft_sys.path.reverse()
        _ft_sys.path.remove(resources_dir)
        _ft_sys.path.reverse()
    mod = _ft_sys.modules.get("ftmanip")
    if mod is not None and not _ft_os.path.isdir(_ft_os.path.dirname(_ft_os.path.abspath(getattr(mod, "__file__", "") or "."))):
        # the copy of an FMU whose unpacked folder is gone (fmpy's simulate_fmu removes it after
        # the run): its modules cannot import what they import lazily; use this FMU's copy.
        # Live instances of the other FMU keep the module objects they hold.
        for name in [n for n in _ft_sys.modules if n == "ftmanip" or n.startswith("ftmanip.")]:
            del _ft_sys.modules[name]
        mod = None
    if mod is None:
        import importlib.util as _u
        pkg = _ft_os.path.join(resources_dir, "ftmanip")
        spec = _u.spec_from_file_location("ftmanip", _ft_os.path.join(pkg, "__init__.py"),
                                          submodule_search_locations=[pkg])
        mod = _u.module_from_spec(spec)
        _ft_sys.modules["ftmanip"] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del _ft_sys.modules["ftmanip"]
            raise
    found = ftmanip_build_id_of(mod, ftmanip_package_files(_ft_os.path.join(resources_dir, "ftmanip")))
    if found != expected:
        raise ImportError(
            f"ftmanip build mismatch: this FMU bundles ftmanip {expected} (in {resources_dir}), "
            f"but ftmanip {found} is already imported in this process from "
            f"{getattr(mod, '__file__', '?')}; load FMUs built from the same ftmanip sources, "
            f"or use a separate process")


def ftmanip_guard_classes(namespace, expected, resources_dir):
    """Wrap __init__ of the Fmi2Slave subclasses defined in `namespace` so that the guard also runs
    at every instantiation (pythonfmu re-uses the module imported by the first instance)."""
    modname = namespace.get("__name__")
    for obj in list(namespace.values()):
        if isinstance(obj, type) and obj.__module__ == modname and \
                any(b.__name__ == "Fmi2Slave" for b in obj.__mro__[1:]) and \
                not getattr(obj, "_ftmanip_guarded", False):
            orig = obj.__init__

            def __init__(self, *a, __orig=orig, **kw):
                ftmanip_guard(expected, resources_dir)
                __orig(self, *a, **kw)

            obj.__init__ = __init__
            obj._ftmanip_guarded = True


# pythonfmu 0.7.0's findClass() (run at every instantiation) leaks: an extra Py_DECREF of the slave
# module's dict, and a list of the MRO of every class the slave module's source binds.  Left so,
# each FMU loaded and unloaded kept its whole Python side (its ftmanip and pythonfmu copies,
# hundreds of KiB) for the life of the process.  The slave module binds only the stub below
# under the slave's name (findClass then takes the real class of that name from the module), and
# gives findClass the reference it drops.
FTMANIP_FIND_CLASS_MODULE = "_ftmanip_find_class"


def ftmanip_incref(obj):
    """One reference to obj that nobody owns (findClass drops it).  ctypes, not a list that keeps
    it: a list inside the module dict is a cycle the garbage collector can never free."""
    try:
        import ctypes
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
    except Exception:  # noqa: BLE001  (no ctypes: keep the dict for good rather than free it early)
        _ft_sys.modules.setdefault("_ftmanip_kept_dicts", type(_ft_sys)("_ftmanip_kept_dicts")).__dict__ \
            .setdefault("kept", []).append(obj)


def ftmanip_slave_name(module):
    """The name findClass picks among the classes `from module import *` binds: the one with a class
    named Fmi2Slave deepest in its MRO (the first of them), or None."""
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    best, depth = None, 0
    for n in names:
        obj = getattr(module, n, None)
        if isinstance(obj, type):
            for i, base in enumerate(obj.__mro__):
                if i > depth and base.__name__ == "Fmi2Slave":
                    best, depth = n, i
    return best


def ftmanip_find_class_stub():
    """One class for the whole process that findClass takes for a slave (a base named Fmi2Slave).
    Its metaclass answers findClass's two questions (``__mro__``, ``repr``) with objects made once,
    so that each instantiation leaks the least pythonfmu's code allows (6 small blocks)."""
    m = _ft_sys.modules.get(FTMANIP_FIND_CLASS_MODULE)
    if m is None:
        m = type(_ft_sys)(FTMANIP_FIND_CLASS_MODULE, "stand-in that pythonfmu's findClass inspects")

        class Meta(type):
            __mro__ = property(lambda cls: cls._ft_mro)  # only findClass reads these two

            def __repr__(cls):
                return cls._ft_repr

        base = Meta("Fmi2Slave", (), {"__module__": FTMANIP_FIND_CLASS_MODULE})
        slave = Meta("Slave", (base,), {"__module__": FTMANIP_FIND_CLASS_MODULE})
        for c in (base, slave):
            c._ft_repr = f"<class '{FTMANIP_FIND_CLASS_MODULE}.{type.__getattribute__(c, '__name__')}'>"
        slave._ft_mro = (slave, base)
        base._ft_mro = (base,)
        m.Slave = slave
        _ft_sys.modules[FTMANIP_FIND_CLASS_MODULE] = m
    return m.Slave
