"""The optional dependencies of the commands (pyproject.toml's extras), checked up front so that a
command whose extra is missing says in one line which one to install."""

from __future__ import annotations

import importlib.util

# extra -> the modules it provides (what the commands import)
EXTRAS = {
    "plot": ("matplotlib",),
    "sweep": ("dask", "distributed", "pyarrow", "cryptography", "SALib"),
    "validate": ("fmu_manipulation_toolbox",),
}


class MissingExtra(OSError):
    """An extra whose modules are not installed; the message says what to install."""


def require(*extras: str, what: str = "") -> None:
    """Raise :class:`MissingExtra` naming the first missing extra (and ``what`` needs it, e.g. ``--plot``)."""
    for extra in extras:
        for module in EXTRAS[extra]:
            if importlib.util.find_spec(module) is None:
                raise MissingExtra(f"{what + ': ' if what else ''}the {extra!r} extra is not installed (no module "
                                   f"{module}): pip install 'ftmanip[{extra}]'")
