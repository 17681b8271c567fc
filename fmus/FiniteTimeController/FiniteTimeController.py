"""FiniteTimeController: the nonlinear sliding-mode controller of Chen et al. (2018) with its
finite-time disturbance observer (9) and a finite-time velocity observer, fed back with joint
positions only.  The model is ftmanip.controller; this file only declares the interface.

Per communication step: the outputs at t_k are computed from the inputs set at t_k (direct
feedthrough x -> u, no delay); doStep(t_k, h) then advances every observer state by h with u_k held.
"""

from pythonfmu import DefaultExperiment

from ftmanip.controller import DISCRETIZATIONS, VELOCITY_OBSERVERS, ControllerParams, FiniteTimeController as Law
from ftmanip.fmi.slave import FtSlave, Var, joints, span as _span

_C = ControllerParams()


def _p(name, unit=None, description="", **kw):
    return Var(name, "parameter", start=getattr(_C, name), unit=unit, description=description, **kw)


def _pj(name, quantity, description, **kw):
    return joints(name, "parameter", quantity, start=getattr(_C, name), description=description, **kw)


_INPUTS = ("x", "xd", "vd", "ad")
_OUTPUTS = ("u", "tau", "x_hat", "v_hat", "taud_hat", "s", "omega")


class FiniteTimeController(FtSlave):
    description = ("Finite-time sliding-mode trajectory tracking controller with finite-time disturbance and "
                   "velocity observers (Chen et al., IEEE Access 2018, eqs (7), (9), (11)-(16)); position feedback only")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-4)
    VARIABLES = [
        *joints("x", "input", "position", start=0.0, description="measured position of joint {i}"),
        *joints("xd", "input", "position", start=0.0, description="reference position of joint {i}"),
        *joints("vd", "input", "velocity", start=0.0, description="reference velocity of joint {i}"),
        *joints("ad", "input", "acceleration", start=0.0, description="reference acceleration of joint {i}"),
        *joints("u", "output", "force", description="saturated command of joint {i}, eq (7), applied from t on"),
        *joints("tau", "output", "force", description="command of joint {i} before saturation, (12) or c_tau of (16)"),
        *joints("x_hat", "output", "position", description="velocity observer's position estimate, joint {i}"),
        *joints("v_hat", "output", "velocity", description="velocity estimate of joint {i}"),
        *joints("taud_hat", "output", "force", description="filtered disturbance estimate of joint {i}"),
        *joints("s", "output", "none", description="sliding variable s = w + Phi + tau_s of (11)/(22), joint {i} "
                "(no unit: as printed it adds w, a velocity, to tau_s, an acceleration)"),
        *joints("omega", "output", "velocity", description="disturbance-observer variable w = z - e_v of (9), joint {i}"),
        _p("m1", "kg", "internal model: mass of link 1 (> 0)", min=0.0),
        _p("m2", "kg", "internal model: mass of link 2 (> 0)", min=0.0),
        _p("m3", "kg", "internal model: mass of link 3 (> 0)", min=0.0),
        _p("l2", "m", "internal model: length of link 2 (> 0)", min=0.0),
        _p("l3", "m", "internal model: length of link 3 (> 0)", min=0.0),
        _p("g", "m/s2", "internal model: gravity", min=0.0),
        _p("varpi_x", None, "exponent varpi_x of (11), 0 < varpi_x < 1", min=0.0, max=1.0),
        _p("epsilon", "1/s", "gain epsilon of tau_s in (12) (> 0)", min=0.0),
        _p("varsigma", None, "gain varsigma of tau_s in (12) (> 0)", min=0.0),
        _p("c", None, "exponent c of (9) and (12), 0 < c < 1", min=0.0, max=1.0),
        _p("gamma", None, "gain gamma of (9) (> 0)", min=0.0),
        _p("k", "1/s", "gain K = diag(k) of (9) (> 0)", min=0.0),
        _p("beta0", "N", "beta0 >= ||tau_d|| of (2) (> 0)", min=0.0),
        _p("beta1", "N/s", "beta1 >= ||d tau_d / dt|| of (2) (> 0)", min=0.0),
        Var("velocity_observer", "parameter", start=VELOCITY_OBSERVERS.index(_C.velocity_observer), min=0, max=1,
            description="0: super-twisting (Davila, Fridman, Levant 2005); 1: eq (14) as printed (E2)"),
        _p("sigma0", None, "sigma0 of (14) (> 0)", min=0.0),
        _p("sigma2", None, "sigma2 of (14) (> 0)", min=0.0),
        _p("sigma3", None, "sigma3 of (14) (> 0)", min=0.0),
        _p("xi", None, "exponent xi of (14), 0 < xi < 1", min=0.0, max=1.0),
        _p("kappa", None, "velocity bound kappa >= ||v|| of (13) (> 0)", min=0.0),
        *_pj("sto_L", "acceleration", "super-twisting bound L of joint {i} (> 0)", min=0.0),
        Var("discretization", "parameter", start=DISCRETIZATIONS.index(_C.discretization), min=0, max=1,
            description="0: explicit Euler; 1: implicit Euler of the sliding-mode terms (E4)"),
        _p("per_joint_bounds", None, "switching bounds per joint instead of beta0 lambda_max(M^-1) (E4)"),
        _p("filtered_tau_s", None, "use the filtered disturbance estimate in tau_s (E4)"),
        _p("delta_u_feedback", None, "subtract the previous sample's u - tau in (12) as printed (E5)"),
        _p("filter_time", "s", "time constant of the disturbance-estimate filter (> 0)", min=0.0),
        _p("t_switch", "s", "switch time Tc of (16): c_tau before, (12) after", min=0.0),
        *_pj("hold_kp", "stiffness", "c_tau of (16): stiffness holding joint {i} at x(0)", min=0.0),
        *_pj("hold_kd", "damping", "c_tau of (16): damping of joint {i} on v_hat", min=0.0),
        *_pj("u_upper", "force", "upper actuator limit of joint {i}, eq (7) (>= 0)", min=0.0),
        *_pj("u_lower", "force", "lower actuator limit of joint {i}: u >= -u_lower, eq (7) (>= 0)", min=0.0),
        *_pj("x_hat0", "position", "initial position estimate of joint {i}"),
        *_pj("v_hat0", "velocity", "initial velocity estimate of joint {i}"),
        *_pj("omega0", "velocity", "initial w = z - e_v of (9), joint {i}"),
    ]
    FEEDTHROUGH = {f"{o}[{j}]": [f"{i}[{k}]" for i in _INPUTS for k in (1, 2, 3)]
                   for o in _OUTPUTS for j in (1, 2, 3)}
    # only u is connected; the diagnostics are published when read (recording), not every step
    LAZY_OUTPUTS = tuple(f"{o}[{j}]" for o in _OUTPUTS[1:] for j in (1, 2, 3))

    def setup(self):
        g = self.get
        kw = {}
        for name in ControllerParams.__dataclass_fields__:
            if name in ("velocity_observer", "discretization"):
                continue
            first = f"{name}[1]"
            if first in self._spec.index:
                kw[name] = tuple(g(f"{name}[{j}]") for j in (1, 2, 3))
            else:
                kw[name] = g(name)
        kw["velocity_observer"] = _choice("velocity_observer", g("velocity_observer"), VELOCITY_OBSERVERS)
        kw["discretization"] = _choice("discretization", g("discretization"), DISCRETIZATIONS)
        self.law = Law(ControllerParams(**kw))
        VR = self.VR
        self.inputs = [_span(VR.x), _span(VR.xd), _span(VR.vd), _span(VR.ad)]
        self.outputs = [_span(getattr(VR, name)) for name in _OUTPUTS]
        self.compute_outputs()

    def compute_outputs(self):
        v = self.values
        ix, ixd, ivd, iad = self.inputs
        law = self.law
        law.output(self._time, v[ix], v[ixd], v[ivd], v[iad])
        v[self.outputs[0]] = law.u
        self._dirty = False

    def compute_lazy_outputs(self):
        v = self.values
        law = self.law
        _, itau, ixh, ivh, itd, isl, iom = self.outputs
        v[itau] = law.tau
        v[ixh] = law.x_hat
        v[ivh] = law.v_hat
        v[itd] = law.taud_hat
        v[isl] = law.s
        v[iom] = law.omega

    def step(self, t, h):
        if self._dirty or self.law._cache is None:
            self.compute_outputs()
        self.law.advance(h)

    def get_internal_state(self):
        return self.law.get_state()

    def set_internal_state(self, state):
        self.law.set_state(state)


def _choice(name, value, allowed):
    if value not in range(len(allowed)):
        raise ValueError(f"{name} = {value!r} is out of range: must be one of "
                         + ", ".join(f"{i} ({a})" for i, a in enumerate(allowed)))
    return allowed[value]
