"""ADRCController: active disturbance rejection control with a linear extended state observer
in Gao's bandwidth parametrisation, the disturbance-rejecting baseline for Chen et al. (2018),
with the same inputs, outputs, start-up hold (16) and saturation (7) as FiniteTimeController; the
extended state observer is its own velocity observer.  The model is ftmanip.models.adrc; this file names its kind
(ftmanip.models.adrc.ADRC_CONTROLLER).

Per communication step: u at t_k is computed from the inputs set at t_k (direct feedthrough
x -> u); doStep(t_k, h) then predicts the observer to t_k + h with u_k held.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.adrc import ADRC_CONTROLLER


class ADRCController(KindSlave):
    KIND = ADRC_CONTROLLER
