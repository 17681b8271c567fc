"""Element names of vector variables: element j of ``x`` is ``x[j]``, 1-based, as the FMI 2.0
editions, the SSPs and the result columns name them; a scalar keeps its bare name.  And the one
rule for the columns of a result, ``component.output`` (the master's and the in-process loop's)."""

from __future__ import annotations

from typing import Optional, Tuple

JOINTS = (1, 2, 3)  # the element indices of a joint vector


def element(name: str, index: int) -> str:
    """``name[index]``."""
    return f"{name}[{index}]"


def elements(name: str, size: int = 3) -> list:
    """``name[1]`` .. ``name[size]``; ``[name]`` for a scalar (size 0)."""
    return [f"{name}[{i}]" for i in range(1, size + 1)] if size else [name]


def split(name: str) -> Tuple[str, Optional[int]]:
    """(vector name, index) of an element name, (name, None) of a name without an index."""
    if name.endswith("]") and "[" in name:
        base, _, idx = name[:-1].partition("[")
        if idx.isdigit():
            return base, int(idx)
    return name, None


def base(name: str) -> str:
    """The vector an element name belongs to (the name itself when it has no index)."""
    return split(name)[0]


def recorded_order(outputs, connected) -> list:
    """One component's outputs in the order a result records them: those ``connected(output)``
    says a connection reads first, then the others, each group in declaration order."""
    return [o for o in outputs if connected(o)] + [o for o in outputs if not connected(o)]


def columns(components) -> list:
    """The columns besides ``time`` of a result: ``component.output`` for each (component, its
    outputs in :func:`recorded_order`) in component order."""
    return [f"{c}.{o}" for c, outputs in components for o in outputs]
