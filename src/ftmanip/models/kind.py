"""A component kind: what an FMU of ours is, declared once and independent of the FMI version.

A :class:`Kind` names the FMU, its parameter class and model class, its input and output
:class:`Connector` s (vectors with a size and a quantity or unit, never expanded here), their direct
feedthrough and the default experiment.  The FMU's variables, ``setup``, ``step`` and
modelDescription derive from it (ftmanip.fmi.kind_slave for FMI 2.0, ftmanip.fmi.fmi3 for FMI
3.0), and so does the in-process loop (ftmanip.systems.loop).  Every model class follows
:class:`Model`.  Each component module of ftmanip.models declares its kind beside its parameters
and its model; ftmanip.models.registry lists them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any, Dict, Optional, Protocol, Tuple

from ftmanip.models.parameters import JOINT_UNITS

__all__ = ["Model", "Connector", "Dependency", "Kind", "inp", "out", "dense"]


class Model(Protocol):
    """The protocol every model class of a kind follows (the laws, the plant, the sensors).

    A model is built from its parameter set, ``Model(params)``.  Per communication step t_k:

    1. :meth:`output` samples the inputs at t_k; afterwards every output of the kind is the
       model attribute of the same name (``Connector.attr``; ``Connector.offset``: a part of it).  It does not change the state: it may be
       called again at the same t_k with other inputs (a master iterating, an importer setting an
       input twice) and the last call counts.
    2. :meth:`advance` commits the sample and moves the state from t_k (the master's: a plant
       integrates from it) to t_k + h with the inputs held.  Afterwards the outputs that depend
       on no input (the state outputs, e.g. the plant's x) are those of t_k + h; the others wait
       for the next :meth:`output`.  A model without inputs needs no :meth:`output` before it.

    :meth:`get_state` returns every evolving state as JSON-able fresh objects (floats round-trip
    exactly through repr); :meth:`set_state` restores it bit for bit (a sample taken before it is
    dropped).
    """

    def output(self, t: float, *inputs) -> Any:
        """Sample the inputs (each a list of the signal's values, in the kind's input order) at t."""

    def advance(self, h: float, t: float | None = None) -> None:
        """Commit the sample and move from t (default: the sample's) to t + h, inputs held."""

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable."""

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state`."""


@dataclass(frozen=True)
class Connector:
    """One input or output of a kind: a vector of ``size`` values (a scalar when ``size`` is 0).

    Attributes
    ----------
    name : str
        The connector name (a system connects ``component.name``); the FMI 2.0 edition names the
        elements ``name[1]`` .. ``name[size]``.
    causality : str
        ``input`` or ``output``.
    quantity : str, optional
        A key of ftmanip.models.parameters.JOINT_UNITS: the elements get the units of the three joints.
    unit : str, optional
        The unit of every element (when there is no ``quantity``).
    description : str
        May contain ``{i}``, the 1-based element index.
    start : float or tuple, optional
        Start value (inputs default to 0).
    lazy : bool
        An output a master reads only when recording (diagnostics): published when read.
    attr : str, optional
        The model's attribute holding it (default ``name``).
    offset : int, optional
        The signal is a view: elements ``offset`` .. ``offset + size - 1`` of the longer vector
        ``attr`` (outputs held together, published as one slice when their value references
        are consecutive too).
    """

    name: str
    causality: str
    quantity: Optional[str] = None
    unit: Optional[str] = None
    description: str = ""
    size: int = 3
    start: Any = None
    lazy: bool = False
    attr: Optional[str] = None
    offset: Optional[int] = None

    def __post_init__(self):
        if self.causality not in ("input", "output"):
            raise ValueError(f"signal {self.name}: causality {self.causality!r} must be input or output")
        if self.quantity is not None and self.quantity not in JOINT_UNITS:
            raise ValueError(f"signal {self.name}: quantity {self.quantity!r} is not one of {', '.join(JOINT_UNITS)}")

    @property
    def units(self) -> tuple:
        """The unit of each element (one for a scalar)."""
        n = max(self.size, 1)
        if self.quantity is not None:
            return tuple(JOINT_UNITS[self.quantity][:n])
        return (self.unit,) * n

    @property
    def attribute(self) -> str:
        return self.attr or self.name

    def reader(self):
        """model -> the signal's value (a list, or a float for a scalar)."""
        get = attrgetter(self.attribute)
        if self.offset is None:
            return get
        a, b = self.offset, self.offset + max(self.size, 1)
        return (lambda m: get(m)[a]) if self.size == 0 else (lambda m: get(m)[a:b])


def inp(name: str, quantity: str | None = None, description: str = "", **kw) -> Connector:
    """An input signal (start 0 unless given)."""
    kw.setdefault("start", 0.0)
    return Connector(name, "input", quantity, description=description, **kw)


def out(name: str, quantity: str | None = None, description: str = "", **kw) -> Connector:
    """An output signal."""
    return Connector(name, "output", quantity, description=description, **kw)


@dataclass(frozen=True)
class Dependency:
    """Direct feedthrough: ``output`` depends at the same instant on ``inputs``; ``elementwise``:
    element j on element j of each input only, else every element on every element."""

    output: str
    inputs: Tuple[str, ...]
    elementwise: bool = False


@dataclass(frozen=True)
class Kind:
    """A component kind: everything an FMU of it is, declared once.

    Attributes
    ----------
    name : str
        The FMU's name (model identifier, folder ``fmus/<name>``).
    description : str
        The modelDescription's description (and the readme's subject).
    params : type
        The parameter class (ftmanip.models.parameters.Parameters); its fields are the FMU's parameters.
    model : type
        The model class, following :class:`Model`; built as ``model(params)``.
    connectors : tuple of Connector
        Inputs and outputs in declaration order (the FMI 2.0 value references follow it).
    feedthrough : tuple of Dependency
        The direct dependencies; an output not listed depends on no input.
    default_experiment : (start, stop, step)
    author : str
    """

    name: str
    description: str
    params: type
    model: type
    connectors: Tuple[Connector, ...]
    feedthrough: Tuple[Dependency, ...] = ()
    default_experiment: Tuple[float, float, float] = (0.0, 10.0, 1e-3)
    author: str = "ftmanip"
    _index: Dict[str, Connector] = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        index = {s.name: s for s in self.connectors}
        if len(index) != len(self.connectors):
            raise ValueError(f"kind {self.name}: duplicate signal names")
        for d in self.feedthrough:
            if d.output not in index or index[d.output].causality != "output":
                raise ValueError(f"kind {self.name}: feedthrough of {d.output!r}, which is not an output")
            bad = [i for i in d.inputs if i not in index or index[i].causality != "input"]
            if bad:
                raise ValueError(f"kind {self.name}: {d.output} depends on {', '.join(bad)}, not inputs")
        object.__setattr__(self, "_index", index)

    @property
    def inputs(self) -> Tuple[Connector, ...]:
        return tuple(s for s in self.connectors if s.causality == "input")

    @property
    def outputs(self) -> Tuple[Connector, ...]:
        return tuple(s for s in self.connectors if s.causality == "output")

    def connector(self, name: str) -> Connector:
        return self._index[name]

    def direct(self) -> Dict[str, Tuple[str, ...]]:
        """{output: the inputs it depends on directly}, outputs with none left out."""
        return {d.output: d.inputs for d in self.feedthrough}

    def state_outputs(self) -> Tuple[Connector, ...]:
        """The outputs that depend on no input and are published every step (not lazy)."""
        direct = self.direct()
        return tuple(s for s in self.outputs if s.name not in direct and not s.lazy)


def dense(outputs, inputs) -> tuple:
    """Every element of each of ``outputs`` depends on every element of ``inputs``."""
    return tuple(Dependency(o, tuple(inputs)) for o in outputs)
