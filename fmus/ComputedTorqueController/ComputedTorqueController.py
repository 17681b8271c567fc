"""ComputedTorqueController: computed-torque (inverse-dynamics) PD control, the baseline against
which Chen et al. (2018) set their design, with the same inputs, outputs, velocity observer,
start-up hold (16) and saturation (7) as FiniteTimeController.  The model is ftmanip.models.computed_torque;
this file names its kind (ftmanip.models.computed_torque.COMPUTED_TORQUE_CONTROLLER).

Per communication step: u at t_k is computed from the inputs set at t_k (direct feedthrough
x -> u); doStep(t_k, h) then advances the velocity observer by h with u_k held.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.computed_torque import COMPUTED_TORQUE_CONTROLLER


class ComputedTorqueController(KindSlave):
    KIND = COMPUTED_TORQUE_CONTROLLER
