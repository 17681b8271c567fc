"""Actuator: the joint drives between the controller and the plant -- per joint a first-order lag
with time constant T_a, a rate limit and torque limits; ideal (u passed through bit for bit) by
default.  The model is ftmanip.models.actuator; this file names its kind (ftmanip.models.actuator.ACTUATOR).

Per communication step: tau at t_k is the lag's state at t_k (or, where T_a = 0, the limited
command u(t_k): direct feedthrough); doStep(t_k, h) then moves the lag to t_k + h with u(t_k) held.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.actuator import ACTUATOR


class Actuator(KindSlave):
    KIND = ACTUATOR
