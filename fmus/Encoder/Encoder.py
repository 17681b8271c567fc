"""Encoder: the position sensor between the plant and a position-feedback controller --
quantization, additive Gaussian noise with a seed, and a delay of whole samples.  The model is
ftmanip.models.encoder; this file names its kind (ftmanip.models.encoder.ENCODER).

Per communication step: y at t_k is the measurement of the x set at t_k (direct feedthrough when
there is no delay); doStep(t_k, h) then moves the delay line and draws the next noise sample.
"""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.encoder import ENCODER


class Encoder(KindSlave):
    KIND = ENCODER
