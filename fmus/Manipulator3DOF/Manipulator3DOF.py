"""Manipulator3DOF: the P-R-R arm of Chen et al. (2018), eqs (1)-(6), with the bounded disturbance
of Section V, as an FMI 2.0 co-simulation slave.  The model is ftmanip.models.plant; this file names its kind
(ftmanip.models.plant.PLANT)."""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.plant import PLANT


class Manipulator3DOF(KindSlave):
    KIND = PLANT
