"""The joint actuator between controller and plant: bandwidth, rate limit and torque limits.

Chen et al. (2018) apply the controller's saturated command (7) to the arm at once; a real drive
delivers it through a current loop of finite bandwidth.  Per joint j, with the command u_j held
over each communication step [t_k, t_k + h] (zero-order hold, as every master here holds it):

- torque limits: c_j = min(max(u_j, -u_lower[j]), u_upper[j]), the saturation of (7) (0: none);
- a first-order lag T_a[j] tau_j' = c_j - tau_j, discretised exactly for the held c_j
  (zero-order hold): tau_j(t_k + h) = c_j + (tau_j(t_k) - c_j) exp(-h / T_a[j]), so the response
  to a step of u from tau = 0 is exactly 1 - exp(-t_k / T_a) at every sample (to rounding);
- a rate limit: |tau_j(t_k + h) - tau_j(t_k)| <= rate_limit[j] h (0: none).

The delivered torque at t_k is tau_j(t_k): it depends on u(t_k) only when T_a[j] = 0, where it is
c_j(t_k) itself (within the rate limit of the previous output).  With T_a = 0, no rate limit and
no torque limits (the defaults) the actuator passes u through bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .parameters import Parameters, param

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
    """The actuators of the three joints, in the protocol of ftmanip.kinds.Model.  Output after
    :meth:`output`: ``tau`` (list of 3), the torque delivered from t_k on."""

    def __init__(self, params: ActuatorParams | None = None):
        self.params = p = params or ActuatorParams()
        self._T = tuple(p.T_a)
        self._r = tuple(r if r > 0.0 else _INF for r in p.rate_limit)
        self._hi = tuple(u if u > 0.0 else _INF for u in p.u_upper)
        self._lo = tuple(-u if u > 0.0 else -_INF for u in p.u_lower)
        self._a = None  # exp(-h / T_a) of the last step size, per joint
        self._h_a = None
        self.reset()

    def reset(self):
        self.state = list(self.params.tau0)  # tau(t_k) of the lagging joints, the last output of the others
        self.h_prev = _INF                   # no rate limit before the first step
        self.tau = list(self.state)
        self._c = None

    def get_state(self) -> dict:
        return {"state": list(self.state), "h_prev": None if self.h_prev == _INF else self.h_prev}

    def set_state(self, state: dict):
        self.state = [float(v) for v in state["state"]]
        h = state["h_prev"]
        self.h_prev = _INF if h is None else float(h)
        self._c = None

    def output(self, t, u):
        """tau(t_k) from the command u(t_k); does not change the state."""
        hi, lo, T, s = self._hi, self._lo, self._T, self.state
        c = [min(max(u[0], lo[0]), hi[0]), min(max(u[1], lo[1]), hi[1]), min(max(u[2], lo[2]), hi[2])]
        tau = list(s)
        hp = self.h_prev
        for j in range(3):
            if T[j] == 0.0:  # no lag: the limited command, within the rate limit of the last output
                dmax = self._r[j] * hp
                tau[j] = min(max(c[j], s[j] - dmax), s[j] + dmax)
        self._c = c
        self.tau = tau
        return tau

    def advance(self, h):
        """Commit the sample and move the lag to t_k + h with u(t_k) held (exact, zero-order hold)."""
        c, T, s = self._c, self._T, self.state
        if h != self._h_a:
            self._a = tuple(_exp(-h / Tj) if Tj > 0.0 else 0.0 for Tj in T)
            self._h_a = h
        a = self._a
        new = list(self.tau)
        for j in range(3):
            if T[j] > 0.0:
                x = c[j] + (s[j] - c[j]) * a[j]
                dmax = self._r[j] * h
                new[j] = min(max(x, s[j] - dmax), s[j] + dmax)
        self.state = new
        self.tau = list(new)  # the lagging joints' output at t_k + h (the others wait for output())
        self.h_prev = h
        self._c = None
