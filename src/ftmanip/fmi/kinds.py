"""The FMI 2.0 edition of a component kind (ftmanip.kinds): its variables, feedthrough and slave.

A signal ``x`` of size 3 becomes the ScalarVariables ``x[1]``, ``x[2]``, ``x[3]`` (the units of
the three joints when it has a quantity), a scalar signal one variable ``x``; the parameters
follow the signals, from the kind's parameter class.  An FMU script is then::

    from ftmanip.fmi.kinds import KindSlave
    from ftmanip.kinds import ENCODER

    class Encoder(KindSlave):
        KIND = ENCODER
"""

from __future__ import annotations

from operator import itemgetter
from typing import Dict, List

from pythonfmu import DefaultExperiment

from .parameters import parameter_variables, unflatten
from .slave import FtSlave
from .variables import Var, span

__all__ = ["signal_variables", "variables", "feedthrough", "lazy_outputs", "KindSlave"]


def _elements(s) -> List[str]:
    return [s.name] if s.size == 0 else [f"{s.name}[{i}]" for i in range(1, s.size + 1)]


def signal_variables(s) -> List[Var]:
    """The ScalarVariables of one signal of a kind."""
    starts = list(s.start) if isinstance(s.start, (list, tuple)) else [s.start] * max(s.size, 1)
    units = s.units
    if s.size == 0:
        return [Var(s.name, s.causality, start=starts[0], unit=units[0], description=s.description or None)]
    return [Var(f"{s.name}[{i}]", s.causality, start=starts[i - 1], unit=units[i - 1],
                description=s.description.format(i=i) if s.description else None)
            for i in range(1, s.size + 1)]


def variables(kind, defaults=None) -> List[Var]:
    """The interface table of ``kind``: its signals, then its parameters (starts: ``defaults``,
    default the parameter class's)."""
    return [*(v for s in kind.signals for v in signal_variables(s)), *parameter_variables(kind.params, defaults)]


def feedthrough(kind) -> Dict[str, List[str]]:
    """FEEDTHROUGH of FtSlave: {output element: the input elements it depends on directly}."""
    out: Dict[str, List[str]] = {}
    for d in kind.feedthrough:
        o = kind.signal(d.output)
        ins = [kind.signal(n) for n in d.inputs]
        for j, name in enumerate(_elements(o)):
            out[name] = [_elements(i)[j] for i in ins] if d.elementwise else [e for i in ins for e in _elements(i)]
    return out


def lazy_outputs(kind) -> tuple:
    return tuple(e for s in kind.outputs if s.lazy for e in _elements(s))


class KindSlave(FtSlave):
    """The slave of a kind (``KIND``): built from its parameters at setup, per communication step
    the model protocol of ftmanip.kinds.Model -- the outputs at t_k from the inputs set at t_k,
    then doStep(t_k, h) advances the model by h with them held."""

    KIND = None

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        kind = cls.__dict__.get("KIND")
        if kind is None:
            return
        cls.description = kind.description
        cls.author = kind.author
        cls.default_experiment = DefaultExperiment(*kind.default_experiment)
        cls.VARIABLES = variables(kind)
        cls.FEEDTHROUGH = feedthrough(kind)
        cls.LAZY_OUTPUTS = lazy_outputs(kind)

    def setup(self):
        kind = self.KIND
        model = self.model = kind.model(unflatten(kind.params, self.get))
        VR = self.VR

        def where(s):
            vr = getattr(VR, s.name)
            return vr if s.size == 0 else span(vr)

        def publisher(signals):  # values[i] = model.<attribute> for each, or None for none
            pairs = [(where(s), s.attribute) for s in signals]
            return tuple(pairs) or None

        direct = kind.direct()
        ins = [where(s) for s in kind.inputs]
        # the inputs as one tuple of slices of values (itemgetter takes slices)
        get_in = (lambda v: ()) if not ins else (lambda v, g=itemgetter(ins[0]): (g(v),)) if len(ins) == 1 \
            else itemgetter(*ins)
        outs = kind.outputs
        self._k = (model, get_in,
                   publisher([s for s in outs if s.name in direct and not s.lazy]),
                   publisher([s for s in outs if s.lazy]),
                   publisher(kind.state_outputs()),
                   # without direct outputs a set input does not mark the outputs stale: sample every step
                   bool(ins) and not direct, bool(ins))
        self._k_fresh = False
        self.compute_outputs()
        self._publish(self._k[4])

    def _publish(self, pairs):
        if pairs:
            v, m = self.values, self._k[0]
            for i, name in pairs:
                v[i] = getattr(m, name)

    def compute_outputs(self):
        k, v = self._k, self.values
        model = k[0]
        model.output(self._time, *k[1](v))
        self._k_fresh = True
        eager = k[2]
        if eager:
            for i, name in eager:
                v[i] = getattr(model, name)

    def compute_lazy_outputs(self):
        self._publish(self._k[3])

    def step(self, t, h):
        model, get_in, _, _, state, always, has_inputs = self._k
        if has_inputs and (always or not self._k_fresh or self.outputs_stale):
            model.output(t, *get_in(self.values))  # the sample of t_k, also when no output was read
        model.advance(h, t)  # from the master's t_k: a plant integrates from it
        self._k_fresh = False
        if state:
            v = self.values
            for i, name in state:
                v[i] = getattr(model, name)

    def get_internal_state(self):
        return self.model.get_state()

    def set_internal_state(self, state):
        self.model.set_state(state)
        self._k_fresh = False
