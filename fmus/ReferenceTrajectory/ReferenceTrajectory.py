"""ReferenceTrajectory: x_d = amplitude sin(omega t + phase) + offset per joint, with exact v_d and a_d
(Section V of Chen et al. (2018): x_d = [sin 8t, cos 8t, 0.5 cos 8t]).  The model is
ftmanip.models.trajectory; this file names its kind (ftmanip.models.trajectory.REFERENCE_TRAJECTORY)."""

from ftmanip.fmi.kind_slave import KindSlave
from ftmanip.models.trajectory import REFERENCE_TRAJECTORY


class ReferenceTrajectory(KindSlave):
    KIND = REFERENCE_TRAJECTORY
