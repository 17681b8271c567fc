"""FiniteTimeController: the nonlinear sliding-mode controller of Chen et al. (2018) with its
finite-time disturbance observer (9) and a finite-time velocity observer, fed back with joint
positions only.  The model is ftmanip.controller; this file only declares the interface.

Per communication step: the outputs at t_k are computed from the inputs set at t_k (direct
feedthrough x -> u, no delay); doStep(t_k, h) then advances every observer state by h with u_k held.
"""

from pythonfmu import DefaultExperiment

from ftmanip.controller import ControllerParams, FiniteTimeController as Law
from ftmanip.fmi.interfaces import controller_inputs, controller_outputs, dense
from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, joints, span as _span

_OUTPUTS = ("u", "tau", "x_hat", "v_hat", "taud_hat", "s", "omega")


class FiniteTimeController(FtSlave):
    description = ("Finite-time sliding-mode trajectory tracking controller with finite-time disturbance and "
                   "velocity observers (Chen et al., IEEE Access 2018, eqs (7), (9), (11)-(16)); position feedback only")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-4)
    VARIABLES = [
        *controller_inputs(),
        *controller_outputs(tau="command of joint {i} before saturation, (12) or c_tau of (16)"),
        *joints("taud_hat", "output", "force", description="filtered disturbance estimate of joint {i}"),
        *joints("s", "output", "none", description="sliding variable s = w + Phi + tau_s of (11)/(22), joint {i} "
                "(no unit: as printed it adds w, a velocity, to tau_s, an acceleration)"),
        *joints("omega", "output", "velocity", description="disturbance-observer variable w = z - e_v of (9), joint {i}"),
        *parameter_variables(ControllerParams),
    ]
    FEEDTHROUGH = dense(_OUTPUTS)
    # only u is connected; the diagnostics are published when read (recording), not every step
    LAZY_OUTPUTS = tuple(f"{o}[{j}]" for o in _OUTPUTS[1:] for j in (1, 2, 3))

    def setup(self):
        self.law = Law(unflatten(ControllerParams, self.get))
        VR = self.VR
        self.inputs = [_span(VR.x), _span(VR.xd), _span(VR.vd), _span(VR.ad)]
        self.outputs = [_span(getattr(VR, name)) for name in _OUTPUTS]
        self.compute_outputs()

    def compute_outputs(self):
        v = self.values
        ix, ixd, ivd, iad = self.inputs
        law = self.law
        law.output(self.time, v[ix], v[ixd], v[ivd], v[iad])
        v[self.outputs[0]] = law.u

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
        if self.outputs_stale or not self.law.sampled:
            self.compute_outputs()
        self.law.advance(h)

    def get_internal_state(self):
        return self.law.get_state()

    def set_internal_state(self, state):
        self.law.set_state(state)

