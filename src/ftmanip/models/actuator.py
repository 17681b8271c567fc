"""The joint actuator between controller and plant: bandwidth, rate limit and torque limits.

Chen et al. (2018) apply the controller's saturated command (7) to the arm at once; a real drive
delivers it through a current loop of finite bandwidth.  Per joint j, with the command u_j held
over each communication step [t_k, t_k + h] (zero-order hold, as every master here holds it):

- torque limits: c_j = min(max(u_j, -u_lower[j]), u_upper[j]), the saturation (7) of the laws
  (ftmanip.models.control.saturate; 0: none);
- a first-order lag T_a[j] x_j' = c_j - x_j, discretised exactly for the held c_j (zero-order
  hold): x_j(t_k + h) = c_j + (x_j(t_k) - c_j) exp(-h / T_a[j]), so a unit step of u from x = 0
  gives exactly x(t_k) = 1 - exp(-t_k / T_a) at every sample;
- a rate limit: |x_j(t_k + h) - x_j(t_k)| <= rate_limit[j] h (0: none).

The output tau_j(t_k), held by the master over [t_k, t_k + h], is the mean of x_j over that step,
c_j + (x_j(t_k) - c_j) (T_a / h) (1 - exp(-h / T_a)): the plant then receives exactly the impulse
the lag delivers in the step, tau tends to c as T_a -> 0 (no step's delay appears), and it depends
directly on u(t_k).  h is the last step taken (the communication step; before the first step the
output is x(t_0)); where the rate limit acts on the step the mean is that of the ramp,
(x(t_k) + x(t_k + h)) / 2.  A joint with T_a = 0 delivers c_j(t_k) itself, within the rate limit of
its last output (x(t_0) before the first step, when it has a rate limit).  With T_a = 0, no rate limit and no torque limits (the defaults) the actuator
passes u through bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftmanip.models.control import saturate
from ftmanip.models.parameters import Parameters, param
from ftmanip.models.kind import Dependency, Kind, inp, out

_exp = math.exp
_INF = math.inf


@dataclass(frozen=True)
class ActuatorParams(Parameters):
    """Parameters of the actuator, per joint; the defaults are an ideal actuator."""

    T_a: tuple = param((0.0, 0.0, 0.0), unit="s", min=0.0,
                       description="time constant of the first-order lag (1 / bandwidth); 0: none")
    rate_limit: tuple = param((0.0, 0.0, 0.0), quantity="force rate", min=0.0,
                              description="largest rate of change of the delivered torque; 0: none")
    u_upper: tuple = param((0.0, 0.0, 0.0), quantity="force", min=0.0,
                           description="upper torque limit; 0: none", eq="(7)")
    u_lower: tuple = param((0.0, 0.0, 0.0), quantity="force", min=0.0,
                           description="lower torque limit, tau >= -u_lower; 0: none", eq="(7)")
    tau0: tuple = param((0.0, 0.0, 0.0), quantity="force", description="delivered torque at the start")


class Actuator:
    """The actuators of the three joints, in the protocol of ftmanip.models.kind.Model.  Output after
    :meth:`output`: ``tau`` (list of 3), the torque delivered over [t_k, t_k + h]; ``x``: the lag's
    state x(t_k)."""

    def __init__(self, params: ActuatorParams | None = None):
        self.params = p = params or ActuatorParams()
        self._T = tuple(p.T_a)
        self._r = tuple(r if r > 0.0 else _INF for r in p.rate_limit)
        self._hi = tuple(u if u > 0.0 else _INF for u in p.u_upper)
        self._lo = tuple(u if u > 0.0 else _INF for u in p.u_lower)
        self._h = None   # the step of the cached factors
        self._a = self._g = (0.0, 0.0, 0.0)
        self.reset()

    def reset(self):
        self.x = list(self.params.tau0)  # x(t_k): the lag's state; the last output where T_a = 0
        self.h_prev = _INF               # no step taken yet
        self.tau = list(self.x)
        self._c = None

    def get_state(self) -> dict:
        return {"x": list(self.x), "h_prev": None if self.h_prev == _INF else self.h_prev}

    def set_state(self, state: dict):
        self.x = [float(v) for v in state["x"]]
        h = state["h_prev"]
        self.h_prev = _INF if h is None else float(h)
        self._c = None

    def _factors(self, h):
        """exp(-h / T_a) and the step mean's (T_a / h) (1 - exp(-h / T_a)) per joint, cached per h."""
        if h != self._h:
            a = tuple(_exp(-h / T) if T > 0.0 else 0.0 for T in self._T)
            g = tuple(-(T / h) * math.expm1(-h / T) if T > 0.0 and h < _INF else 0.0 for T in self._T)
            self._h, self._a, self._g = h, a, g
        return self._a, self._g

    def _next(self, j, c, x, a, h):
        """x_j(t_k + h): the exact lag, within the rate limit."""
        dmax = self._r[j] * h
        return min(max(c + (x - c) * a, x - dmax), x + dmax)

    def output(self, t, u):
        """tau over [t_k, t_k + h] from the command u(t_k); does not change the state."""
        T, x, hp = self._T, self.x, self.h_prev
        c = saturate(u, self._hi, self._lo)
        a, g = self._factors(hp)
        tau = [0.0, 0.0, 0.0]
        for j in range(3):
            if T[j] == 0.0:  # no lag: the limited command, within the rate limit of the last output
                r = self._r[j]
                dmax = r * hp if hp < _INF or r == _INF else 0.0  # rate-limited, before a step: x(t_0)
                tau[j] = min(max(c[j], x[j] - dmax), x[j] + dmax)
            elif hp == _INF:  # before the first step: no h to average over
                tau[j] = x[j]
            else:
                nxt = self._next(j, c[j], x[j], a[j], hp)
                if nxt == c[j] + (x[j] - c[j]) * a[j]:
                    tau[j] = c[j] + (x[j] - c[j]) * g[j]
                else:  # the rate limit acts: a ramp
                    tau[j] = 0.5 * (x[j] + nxt)
        self._c = c
        self.tau = tau
        return tau

    def advance(self, h, t=None):
        """Commit the sample and move the lag to t_k + h with u(t_k) held (exact, zero-order hold)."""
        c, T, x, tau = self._c, self._T, self.x, self.tau
        a, _ = self._factors(h)
        self.x = [tau[j] if T[j] == 0.0 else self._next(j, c[j], x[j], a[j], h) for j in range(3)]
        self.h_prev = h
        self._c = None


ACTUATOR = Kind(
    "Actuator",
    "Joint actuator between controller and plant: per joint a first-order lag with time constant T_a "
    "(exact zero-order-hold discretisation), a rate limit and torque limits; ideal by default",
    ActuatorParams, Actuator,
    (inp("u", "force", "commanded force/torque of joint {i}"),
     out("tau", "force", "force/torque of joint {i} delivered over the step: the lag's mean over it"),
     out("tau_lag", "force", "the lag's state at t of joint {i}", attr="x")),
    (Dependency("tau", ("u",), elementwise=True),),
    (0.0, 10.0, 1e-3)
)
