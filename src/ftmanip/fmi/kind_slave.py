"""The FMI 2.0 edition of a component kind (ftmanip.models.kind): its variables, feedthrough and slave.

A signal ``x`` of size 3 becomes the ScalarVariables ``x[1]``, ``x[2]``, ``x[3]`` (the units of
the three joints when it has a quantity), a scalar signal one variable ``x``; the parameters
follow the signals, from the kind's parameter class.  An FMU script is then::

    from ftmanip.fmi.kind_slave import KindSlave
    from ftmanip.models.encoder import ENCODER

    class Encoder(KindSlave):
        KIND = ENCODER
"""

from __future__ import annotations

from operator import attrgetter, itemgetter
from typing import Dict, List

from pythonfmu import DefaultExperiment

from ftmanip.core import names
from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave
from ftmanip.fmi.variables import Var, span

__all__ = ["connector_variables", "variables", "feedthrough", "lazy_outputs", "KindSlave"]


def _elements(s) -> List[str]:
    return names.elements(s.name, s.size)


def connector_variables(s) -> List[Var]:
    """The ScalarVariables of one connector of a kind."""
    starts = list(s.start) if isinstance(s.start, (list, tuple)) else [s.start] * max(s.size, 1)
    units = s.units
    if s.size == 0:
        return [Var(s.name, s.causality, start=starts[0], unit=units[0], description=s.description or None)]
    return [Var(names.element(s.name, i), s.causality, start=starts[i - 1], unit=units[i - 1],
                description=s.description.format(i=i) if s.description else None)
            for i in range(1, s.size + 1)]


def variables(kind, defaults=None) -> List[Var]:
    """The interface table of ``kind``: its signals, then its parameters (starts: ``defaults``,
    default the parameter class's)."""
    return [*(v for s in kind.connectors for v in connector_variables(s)), *parameter_variables(kind.params, defaults)]


def feedthrough(kind) -> Dict[str, List[str]]:
    """FEEDTHROUGH of FtSlave: {output element: the input elements it depends on directly}."""
    out: Dict[str, List[str]] = {}
    for d in kind.feedthrough:
        o = kind.connector(d.output)
        ins = [kind.connector(n) for n in d.inputs]
        for j, name in enumerate(_elements(o)):
            out[name] = [_elements(i)[j] for i in ins] if d.elementwise else [e for i in ins for e in _elements(i)]
    return out


def lazy_outputs(kind) -> tuple:
    return tuple(e for s in kind.outputs if s.lazy for e in _elements(s))


def _where(VR, s):
    """The value references of signal ``s``: an index, or a slice of the values."""
    vr = getattr(VR, s.name)
    return vr if s.size == 0 else span(vr)


def _nothing():
    pass


def _sampler(output, values, ins):
    """sample(t): ``output(t, *inputs)`` with each input read from ``values`` (index or slice)."""
    if not ins:
        return output
    if len(ins) == 1:
        (a,) = ins
        return lambda t: output(t, values[a])
    if len(ins) == 2:
        a, b = ins
        return lambda t: output(t, values[a], values[b])
    if len(ins) == 4:
        a, b, c, d = ins
        return lambda t: output(t, values[a], values[b], values[c], values[d])
    get = itemgetter(*ins)
    return lambda t: output(t, *get(values))


def _pieces(kind, VR, signals):
    """How to publish ``signals``: [(index or slice of the values, model -> value)].  Signals that
    are views of one attribute (Connector.offset) on consecutive value references go as one slice."""
    runs = []  # [lo, hi, attribute, offset or None, size], merged where possible
    for s in sorted(signals, key=lambda s: _where(VR, s).start if s.size else _where(VR, s)):
        w = _where(VR, s)
        lo, hi = (w.start, w.stop) if s.size else (w, w + 1)
        r = runs[-1] if runs else None
        if (r and s.offset is not None and r[3] is not None and r[2] == s.attribute and r[1] == lo
                and r[3] + r[4] == s.offset):
            r[1], r[4] = hi, r[4] + hi - lo
        else:
            runs.append([lo, hi, s.attribute, s.offset, hi - lo, s])
    pieces = []  # (index or slice of values, model -> value)
    for lo, hi, attr, offset, n, s in runs:
        if offset is None:
            pieces.append((lo if s.size == 0 else slice(lo, hi), s.reader()))
        else:
            get = attrgetter(attr)
            whole = max(t.offset + max(t.size, 1) for t in kind.outputs if t.offset is not None and t.attribute == attr)
            if not (offset == 0 and n == whole):  # a part of the attribute
                get = (lambda g, a, b: lambda m: g(m)[a:b])(get, offset, offset + n)
            pieces.append((slice(lo, hi), get))
    return pieces


def _publish(values, model, pieces):
    """publish(): store the ``pieces`` (of :func:`_pieces`) into ``values``."""
    if not pieces:
        return _nothing

    def publish():
        for i, get in pieces:
            values[i] = get(model)
    return publish


class KindSlave(FtSlave):
    """The slave of a kind (``KIND``): built from its parameters at setup, per communication step
    the model protocol of ftmanip.models.kind.Model -- the outputs at t_k from the inputs set at t_k,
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
        values, VR = self.values, self.VR
        direct = kind.direct()
        ins = [_where(VR, s) for s in kind.inputs]
        outs = kind.outputs
        sample = _sampler(model.output, values, ins)
        eager = _pieces(kind, VR, [s for s in outs if s.name in direct and not s.lazy])
        state = _pieces(kind, VR, kind.state_outputs())
        lazy = _publish(values, model, _pieces(kind, VR, [s for s in outs if s.lazy]))
        publish_state = _publish(values, model, state)
        advance = model.advance
        # without direct outputs a set input does not mark the outputs stale: sample every step
        always = bool(ins) and not direct
        self._k_fresh = False

        # specialised once here, not branched on per step (the hot path of every FMU): one
        # piece to publish (the usual case) is stored inline
        if len(eager) == 1:
            (ei, eget), = eager

            def compute_outputs():
                sample(self._time)
                self._k_fresh = True
                values[ei] = eget(model)
        else:
            publish_eager = _publish(values, model, eager)

            def compute_outputs():
                sample(self._time)
                self._k_fresh = True
                publish_eager()

        if len(state) == 1:
            (si, sget), = state
            if not ins:
                def step(t, h):
                    advance(h, t)  # from the master's t_k: a plant integrates from it
                    values[si] = sget(model)
            else:
                def step(t, h):
                    if always or not self._k_fresh or self.outputs_stale:
                        sample(t)  # the sample of t_k, also when no output was read
                    advance(h, t)
                    self._k_fresh = False
                    values[si] = sget(model)
        elif not ins:
            def step(t, h):
                advance(h, t)
                publish_state()
        else:
            def step(t, h):
                if always or not self._k_fresh or self.outputs_stale:
                    sample(t)
                advance(h, t)
                self._k_fresh = False
                publish_state()

        self.compute_outputs, self.step, self.compute_lazy_outputs = compute_outputs, step, lazy
        compute_outputs()
        publish_state()

    def get_internal_state(self):
        return self.model.get_state()

    def set_internal_state(self, state):
        self.model.set_state(state)
        self._k_fresh = False
