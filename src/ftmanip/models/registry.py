"""Every component kind: the :class:`~ftmanip.models.kind.Kind` each module of ftmanip.models
declares beside its parameters and its model, found by reading the package (a new component
module is registered by being there)."""

from __future__ import annotations

import importlib
import pkgutil

from ftmanip.models.kind import Kind


def _discover() -> dict:
    """{FMU name: kind} of the kinds declared in the modules of ftmanip.models (a kind belongs to
    the module of its model class), in module order."""
    import ftmanip.models as package

    found = {}
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        for value in vars(module).values():
            if isinstance(value, Kind) and value.model.__module__ == module.__name__:
                if value.name in found:
                    raise ValueError(f"kind {value.name} is declared twice: {found[value.name].model.__module__} "
                                     f"and {module.__name__}")
                found[value.name] = value
    return found


# every kind, by FMU name
KINDS: dict = _discover()


def get(name: str) -> Kind:
    """The kind of an FMU by its name; ValueError naming the known ones."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"FMU {name!r} has no kind: must be one of {', '.join(KINDS)}") from None
