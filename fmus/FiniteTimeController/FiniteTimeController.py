"""FiniteTimeController: the nonlinear sliding-mode controller of Chen et al. (2018) with its
finite-time disturbance observer (9) and a finite-time velocity observer, fed back with joint
positions only.  The model is ftmanip.models.finite_time; this file names its kind (ftmanip.models.finite_time.FINITE_TIME_CONTROLLER).

Per communication step: the outputs at t_k are computed from the inputs set at t_k (direct
feedthrough x -> u, no delay); doStep(t_k, h) then advances every observer state by h with u_k held.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.finite_time import FINITE_TIME_CONTROLLER


class FiniteTimeController(KindSlave):
    KIND = FINITE_TIME_CONTROLLER
