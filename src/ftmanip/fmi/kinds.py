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
        self.model = kind.model(unflatten(kind.params, self.get))
        VR = self.VR

        def where(s):
            vr = getattr(VR, s.name)
            return vr if s.size == 0 else span(vr)

        direct = kind.direct()
        self._k_inputs = [where(s) for s in kind.inputs]
        self._k_eager = [(where(s), s.attribute) for s in kind.outputs if s.name in direct and not s.lazy]
        self._k_lazy = [(where(s), s.attribute) for s in kind.outputs if s.lazy]
        self._k_state = [(where(s), s.attribute) for s in kind.state_outputs()]
        # without direct outputs a set input does not mark the outputs stale: sample at every step
        self._k_always = bool(self._k_inputs) and not direct
        self._k_fresh = False
        self.compute_outputs()
        self._publish(self._k_state)

    def _sample(self, t):
        v = self.values
        self.model.output(t, *[v[i] for i in self._k_inputs])
        self._k_fresh = True

    def _publish(self, outputs):
        v, m = self.values, self.model
        for i, name in outputs:
            v[i] = getattr(m, name)

    def compute_outputs(self):
        self._sample(self.time)
        self._publish(self._k_eager)

    def compute_lazy_outputs(self):
        self._publish(self._k_lazy)

    def step(self, t, h):
        if self._k_always or not self._k_fresh or self.outputs_stale:
            # the sample of t_k (the master's t_k: the plant integrates from it), also when no output was read
            self._sample(t)
        self.model.advance(h)
        self._k_fresh = False
        if self._k_state:
            self._publish(self._k_state)

    def get_internal_state(self):
        return self.model.get_state()

    def set_internal_state(self, state):
        self.model.set_state(state)
        self._k_fresh = False
