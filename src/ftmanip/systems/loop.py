"""The in-process loop: any system of ftmanip.systems.catalogue, its models (ftmanip.models.kind) wired by its
connections and stepped in the order the co-simulation master steps its FMUs.

Per communication point t_k, as ftmanip.master does it (Gauss-Seidel): in dependency order
(ftmanip.core.graph) every model samples its inputs (:meth:`Model.output`) -- those whose sources come
earlier are already of t_k -- and its outputs are read; then the models that have inputs from
later ones (the plant's u) sample again with those of t_k, and every model advances by h.  Jacobi:
every model first samples the inputs of t_{k-1} (the start values at t_0), then all of t_k.

The times are the masters': a model samples at t_k as an FMU knows it (t_{k-1} + h, the end of its
last doStep) and a model that samples again before it advances does so at the master's t_k = k h,
so that this loop reproduces ``ftmanip run`` bit for bit.  Stdlib only: the ClosedLoop FMU runs it.
"""

from __future__ import annotations

from functools import partial
from operator import itemgetter

from ftmanip.core import graph, names
from ftmanip.models.dynamics import ManipulatorModel

__all__ = ["Loop", "GAUSS_SEIDEL", "JACOBI"]

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"


def _element(var: str) -> tuple:
    """``x[2]`` -> ("x", 1); ``energy`` -> ("energy", None)."""
    if var.endswith("]") and "[" in var:
        name, i = var[:-1].split("[", 1)
        return name, int(i) - 1
    return var, None


def _build(kind, params, c32_as_printed: bool):
    """The model of a component; ``c32_as_printed``: E1's printed sign of C[3,2] in every model
    of the manipulator (the plant's and a controller's internal one)."""
    if not c32_as_printed:
        return kind.model(params)
    try:
        return kind.model(params, c32_as_printed=True)
    except TypeError:
        m = kind.model(params)
        if isinstance(getattr(m, "model", None), ManipulatorModel):
            m.model = ManipulatorModel(params.manipulator, c32_as_printed=True)
        return m


class Loop:
    """The models of ``system`` (a ftmanip.systems.description.SystemDescription) and their wiring.

    Parameters
    ----------
    system : SystemDescription
    algorithm : str
        ``gauss-seidel`` (the default) or ``jacobi``.
    c32_as_printed : bool
        E1's printed sign of C[3,2] in the plant and in the controllers' models.

    Attributes
    ----------
    order : list of str
        The components in stepping order.
    values : dict
        {(component, output): its value as last read}.
    fixed : dict
        {(component, input): value} of the unconnected inputs (their start values; set one to
        drive it from outside, as the ClosedLoop FMU does with plant.tau_ext).
    """

    def __init__(self, system, algorithm: str = GAUSS_SEIDEL, c32_as_printed: bool = False):
        if algorithm not in (GAUSS_SEIDEL, JACOBI):
            raise ValueError(f"algorithm = {algorithm!r} is not allowed: must be 'gauss-seidel' or 'jacobi'")
        self.system = system
        self.kinds = {c.name: c.kind for c in system.components}
        self.models = {c.name: _build(self.kinds[c.name], c.params, c32_as_printed) for c in system.components}
        names = [c.name for c in system.components]
        # (dst, input) -> [(src, output, element or None) per element]
        wires: dict = {}
        for src, sv, dst, dv in system.connections:
            (so, si), (di, dj) = _element(sv), _element(dv)
            sig = self.kinds[dst].connector(di)
            slots = wires.setdefault((dst, di), [None] * max(sig.size, 1))
            slots[dj or 0] = (src, so, si)
        for (dst, di), slots in wires.items():
            if None in slots:
                raise ValueError(f"{system.name}: input {dst}.{di} is connected only in part")
        edges = []
        for (dst, di), slots in wires.items():
            if any(di in d.inputs for d in self.kinds[dst].feedthrough):
                edges += [(s[0], dst) for s in slots]
        if algorithm == GAUSS_SEIDEL:
            order, left = graph.dependency_order(names, edges)
            if left:
                raise ValueError(f"{system.name}: algebraic loop through direct feedthrough between "
                                 f"{', '.join(left)}: run it with algorithm='jacobi'")
        else:
            order = names
        self.order = order
        pos = {n: i for i, n in enumerate(order)}
        self.fixed = {}
        self.values = {}
        self._plan = []  # per component in order: (name, model, [input getters], connected outputs, all outputs, again)
        connected = {(s[0], s[1]) for slots in wires.values() for s in slots}
        for name in order:
            kind, model = self.kinds[name], self.models[name]
            getters, late = [], False
            for s in kind.inputs:
                slots = wires.get((name, s.name))
                if slots is None:
                    start = s.start if isinstance(s.start, (list, tuple)) else [s.start] * max(s.size, 1)
                    self.fixed[(name, s.name)] = list(start) if s.size else start[0]
                    getters.append(("fixed", (name, s.name)))
                    continue
                late = late or any(algorithm == JACOBI or pos[src] >= pos[name] for src, _, _ in slots)
                whole = (len({(a, b) for a, b, _ in slots}) == 1
                         and [e for _, _, e in slots] == (list(range(len(slots))) if s.size else [None]))
                getters.append(("whole", slots[0][:2]) if whole else ("parts", slots))
            outs = [(o.name, o.reader()) for o in kind.outputs]
            conn = [(o, a) for o, a in outs if (name, o) in connected]
            direct = kind.direct()
            # an FMU samples again before its step when an input was set after its outputs were
            # read, or when no output it computes from its inputs was read (and it has inputs)
            again = bool(kind.inputs) and (late or not any(o in direct for o, _ in conn))
            self._plan.append((name, model, getters, conn, outs, again))
        # the inputs' start values stand for outputs not read yet (Jacobi at t_0)
        for name, _, getters, _, _, _ in self._plan:
            for (how, arg), s in zip(getters, self.kinds[name].inputs):
                if how != "fixed":
                    for src, out, e in (arg if how == "parts" else [(*arg, None)]):
                        if (src, out) not in self.values:
                            size = self.kinds[src].connector(out).size
                            self.values[(src, out)] = [0.0] * size if size else 0.0
        self._jacobi = algorithm == JACOBI
        self._connected = sorted(connected, key=lambda k: (pos[k[0]], k[1]))
        # built once: per component (model, output, fetch of its inputs, connected readers, all readers)
        self._run = [(model, model.output, self._fetcher(getters), [((name, o), a) for o, a in conn],
                      [((name, o), a) for o, a in outs]) for name, model, getters, conn, outs, _ in self._plan]
        self._again = [(model.output, self._fetcher(getters)) for _, model, getters, _, _, again in self._plan if again]
        self._advance = [model.advance for _, model, _, _, _, _ in self._plan]
        self._vectors = [k for k in self._connected if self.kinds[k[0]].connector(k[1]).size]
        self._scalars = [k for k in self._connected if not self.kinds[k[0]].connector(k[1]).size]

    def _fetcher(self, getters):
        """fetch(): the inputs of one component (a sequence, in its kind's input order)."""
        values = self.values
        if not getters:
            return tuple
        if all(how == "whole" for how, _ in getters):  # every input a whole output: one C call
            get = itemgetter(*(arg for _, arg in getters))
            return (lambda: (get(values),)) if len(getters) == 1 else partial(get, values)
        return partial(self._inputs, getters)

    def _inputs(self, getters):
        values, fixed = self.values, self.fixed
        out = []
        for how, arg in getters:
            if how == "whole":
                out.append(values[arg])
            elif how == "fixed":
                out.append(fixed[arg])
            else:
                out.append([values[(src, o)][e] if e is not None else values[(src, o)] for src, o, e in arg])
        return out

    def point(self, tf: float, full: bool = False):
        """Sample every model at the point whose FMU time is ``tf`` and read the outputs (all of
        them when ``full``, else the connected ones) into :attr:`values`."""
        values = self.values
        if self._jacobi:
            held = [fetch() for _, _, fetch, _, _ in self._run]
            for (model, output, _, conn, outs), ins in zip(self._run, held):
                output(tf, *ins)
                for key, read in (outs if full else conn):
                    values[key] = read(model)
            return
        for model, output, fetch, conn, outs in self._run:
            output(tf, *fetch())
            for key, read in (outs if full else conn):
                values[key] = read(model)

    def refresh(self, name: str, tf: float) -> dict:
        """Sample one component again with its inputs as they are; {output: value}, all of them."""
        for n, model, getters, _, outs, _ in self._plan:
            if n == name:
                model.output(tf, *self._inputs(getters))
                return {o: a(model) for o, a in outs}
        raise KeyError(name)

    def finite(self) -> bool:
        """True if every connected output as last read is finite (a sum: NaN and inf propagate)."""
        values = self.values
        s = sum(map(sum, map(values.__getitem__, self._vectors))) + sum(map(values.__getitem__, self._scalars))
        return s - s == 0.0

    def advance(self, t: float, h: float):
        """Move every model from the master's t_k = ``t`` to t + h (after :meth:`point`)."""
        for output, fetch in self._again:
            output(t, *fetch())
        for advance in self._advance:
            advance(h, t)

    def row(self):
        """Every output as last read, in component order (of the system) and output order."""
        values = self.values
        out = []
        for c in self.system.components:
            for s in self.kinds[c.name].outputs:
                v = values[(c.name, s.name)]
                if s.size:
                    out.extend(v)
                else:
                    out.append(v)
        return out

    def columns(self) -> tuple:
        """The names of :meth:`row`: ``component.output[j]`` (``component.output`` for a scalar)."""
        return columns(self.system)

    def get_state(self) -> dict:
        return {"models": {n: m.get_state() for n, m in self.models.items()},
                "values": [[n, o, v] for (n, o), v in self.values.items()]}

    def set_state(self, state: dict):
        for n, m in self.models.items():
            m.set_state(state["models"][n])
        for n, o, v in state["values"]:
            self.values[(n, o)] = [float(q) for q in v] if isinstance(v, list) else float(v)


def columns(system) -> tuple:
    """The columns of ``system``'s results, as the master records them (ftmanip.core.results):
    every output element of every component, the connected ones of a component first."""
    recorded = []
    for c in system.components:
        read = {src_var for src, src_var, _, _ in system.connections if src == c.name}
        outputs = [e for s in c.kind.outputs for e in names.elements(s.name, s.size)]
        recorded.append((c.name, names.recorded_order(outputs, read.__contains__)))
    return tuple(names.columns(recorded))
