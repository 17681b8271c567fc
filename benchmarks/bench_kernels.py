"""Kernel costs behind two design choices (run: python benchmarks/bench_kernels.py).

1. Pure-Python scalar arithmetic against numpy for the 3x3 dynamics (ftmanip.models.dynamics).
2. The plant's RK4 sub-step against scipy's solve_ivp over one communication step (ftmanip.models.plant).
3. The plant's right-hand side written out against the same through the model's primitives
   (forward_dynamics and the disturbance); tests/models/test_plant.py pins the two together.
"""

import timeit

import numpy as np
from scipy.integrate import solve_ivp

from ftmanip.models.finite_time import FiniteTimeController
from ftmanip.models.dynamics import ManipulatorModel
from ftmanip.models.plant import Plant
from ftmanip.systems.scenarios import CORRECTED
from ftmanip.models.trajectory import Trajectory


def best_us(stmt, number):
    return 1e6 * min(timeit.repeat(stmt, number=number, repeat=5)) / number


def main():
    m = ManipulatorModel()
    x, v, tau, td = [0.1, 0.3, 1.0], [0.2, 2.0, -3.0], [30.0, 0.5, -0.2], [1.0, 1.0, 1.0]

    def numpy_forward():
        Mx = np.array(m.mass_matrix(x))
        h = np.array([0.0, *m.coriolis(x[2], v[1], v[2])])
        return np.linalg.solve(Mx, np.array(tau) - h - np.array(m.G(x)) - np.array(td))

    assert np.allclose(numpy_forward(), m.forward_dynamics(x, v, tau, td))
    plant = Plant()

    def rhs(t, y):
        return plant._rhs(t, y, 30.0, 0.5, -0.2)

    y0 = list(plant.y)

    def rhs_via_model():
        xs, vs = y0[0:3], y0[3:6]
        return (*vs, *plant.model.forward_dynamics(xs, vs, tau, plant.dist(0.3, xs)))

    ctrl = FiniteTimeController(CORRECTED.controller)
    traj = Trajectory()
    ref = traj.evaluate(0.3)

    def ctrl_sample():
        ctrl.output(0.3, x, *ref)
        ctrl.advance(1e-4)

    rows = [
        ("forward dynamics, pure Python (ftmanip.models.dynamics)", best_us(lambda: m.forward_dynamics(x, v, tau, td), 20000)),
        ("forward dynamics, numpy (array build + solve)", best_us(numpy_forward, 5000)),
        ("plant step h = 1e-4 s: one RK4 sub-step (ftmanip.models.plant)", best_us(lambda: plant.step(0.0, 1e-4, tau), 5000)),
        ("plant right-hand side, written out (Plant._rhs)", best_us(lambda: rhs(0.3, y0), 20000)),
        ("plant right-hand side, through the model's forward_dynamics", best_us(rhs_via_model, 20000)),
        ("plant step h = 1e-4 s: solve_ivp RK45 rtol 1e-10", best_us(lambda: solve_ivp(rhs, (0.0, 1e-4), plant.y, rtol=1e-10, atol=1e-12), 50)),
        ("controller sample away from the sliding set: output + advance", best_us(ctrl_sample, 5000)),
        ("trajectory evaluate", best_us(lambda: traj.evaluate(0.3), 20000)),
    ]
    print("| kernel | us per call |\n|---|---|")
    for name, us in rows:
        print(f"| {name} | {us:.2f} |")


if __name__ == "__main__":
    main()
