"""ComputedTorquePIDController: computed-torque (inverse-dynamics) PID control with
conditional-integration anti-windup, a baseline for Chen et al. (2018), with the same inputs,
outputs, velocity observer, start-up hold (16) and saturation (7) as FiniteTimeController.  The
model is ftmanip.models.computed_torque_pid; this file names its kind (ftmanip.models.computed_torque_pid.COMPUTED_TORQUE_PID_CONTROLLER).

Per communication step: u at t_k is computed from the inputs set at t_k (direct feedthrough
x -> u); doStep(t_k, h) then advances the velocity observer and the integral by h with u_k held.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.computed_torque_pid import COMPUTED_TORQUE_PID_CONTROLLER


class ComputedTorquePIDController(KindSlave):
    KIND = COMPUTED_TORQUE_PID_CONTROLLER
