"""The closed loop's signals by role (:class:`Signals`, :data:`SIGNALS`): the one place the names
of the components and of their vector outputs are written, for the cross-check experiments of the
kinds (ftmanip.models.kind), the systems (ftmanip.systems.catalogue) and whatever reads a result (metrics, sweeps,
the CLI, plots).  Standard library only: it is part of the FMUs' runtime."""

from __future__ import annotations

from dataclasses import dataclass

from ftmanip.core import names


class _Signal:
    """A vector signal of :class:`Signals`: the output ``variable`` of the component in ``role``."""

    def __init__(self, role: str, variable: str, doc: str):
        self.role, self.variable, self.__doc__ = role, variable, doc

    def __get__(self, signals, owner=None):
        return self if signals is None else f"{getattr(signals, self.role)}.{self.variable}"


@dataclass(frozen=True)
class Signals:
    """The closed loop's signals by role, for whatever reads a result (metrics, sweeps, the CLI,
    the cross-check, plots): each a 3-vector output of one component, whose result columns are
    ``<component>.<variable>[j]``, j = 1, 2, 3.  The fields are the components' names, the rest
    derives from them: ``SIGNALS.x == "plant.x"``, ``SIGNALS.column(SIGNALS.x, 1) == "plant.x[1]"``.
    A system's own names: :attr:`SystemDescription.signals`."""

    plant: str = "plant"
    trajectory: str = "trajectory"
    controller: str = "controller"

    x = _Signal("plant", "x", "joint positions x (m, rad)")
    v = _Signal("plant", "v", "joint velocities v")
    tau_d = _Signal("plant", "tau_d", "the disturbance tau_d acting on the arm, (1)")
    tau_ext = _Signal("plant", "tau_ext", "the plant's external torque input")
    xd = _Signal("trajectory", "xd", "the reference x_d")
    vd = _Signal("trajectory", "vd", "its velocity")
    ad = _Signal("trajectory", "ad", "its acceleration")
    u = _Signal("controller", "u", "the applied command: tau limited by the actuator, (7)")
    tau = _Signal("controller", "tau", "the law's torque before the limits")
    x_hat = _Signal("controller", "x_hat", "the velocity observer's position estimate, (13)-(15)")
    v_hat = _Signal("controller", "v_hat", "the velocity estimate, (13)-(15)")
    taud_hat = _Signal("controller", "taud_hat", "the disturbance estimate, (9)")
    s = _Signal("controller", "s", "the sliding variable, (11)")
    omega = _Signal("controller", "omega", "the disturbance observer's w = z - e_v, (9)")

    @staticmethod
    def column(signal: str, j: int) -> str:
        """The result column of joint ``j`` (1, 2, 3) of ``signal``."""
        return names.element(signal, j)

    @staticmethod
    def columns(signal: str) -> tuple:
        return tuple(names.elements(signal))

    @staticmethod
    def has(result, signal: str) -> bool:
        """Whether ``result`` (a structured array) records ``signal`` (a law without the
        estimate, a component swapped for another: not every signal is there)."""
        return f"{signal}[1]" in (result.dtype.names or ())

    @staticmethod
    def of(component: str, variable: str) -> str:
        """A variable of a component, as SSP overrides and sweep factors name it (``controller.beta0``)."""
        return f"{component}.{variable}"


SIGNALS = Signals()  # the names of every system of this module (:func:`closed_loop`)
