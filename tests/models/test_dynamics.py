"""Tests of ftmanip.models.dynamics: the P-R-R model of eqs (1)-(6) of Chen et al. (2018).

Reference quantities are computed here with numpy, independently of the model's scalar code:
the mass matrix is re-transcribed from eq (4), the Coriolis/centrifugal vector is derived from
the Lagrangian (Christoffel symbols of numerically differentiated M), and matrix inverses and
eigenvalues come from numpy.linalg.  E1 (the sign of C[3,2]) is checked both ways.
"""
import math

import numpy as np
import pytest

from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams

RNG_SEED = 20180725

# Default parameters of Section V and a deliberately asymmetric set, so that a swapped
# m2/m3 or l2/l3 in the model cannot go unnoticed.
PARAM_SETS = [
    ManipulatorParams(),
    ManipulatorParams(m1=0.7, m2=1.9, m3=0.45, l2=0.35, l3=0.12, g=9.81),
]


def _ids(p):
    return f"m=({p.m1},{p.m2},{p.m3}) l=({p.l2},{p.l3})"


def sample_x(rng, n=200):
    """Random configurations, plus the singular-looking points x3 = 0, pi/2, pi, -pi."""
    xs = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-2 * math.pi, 2 * math.pi, n),
                          rng.uniform(-2 * math.pi, 2 * math.pi, n)])
    extra = np.array([[0.0, 0.0, x3] for x3 in (0.0, math.pi / 2, math.pi, -math.pi, 3 * math.pi / 2)])
    return np.vstack([xs, extra])


def M_eq4(p, x):
    """Eq (4) transcribed independently of the model."""
    c3 = math.cos(x[2])
    m11 = p.m1 + p.m2 + p.m3
    m22 = p.m2 * p.l2 ** 2 / 3 + p.m3 * p.l3 ** 2 / 3 + p.m3 * p.l2 ** 2 + p.l2 * p.l3 * p.m3 * c3
    m23 = p.l2 * p.l3 * p.m3 * c3 / 2 + p.m3 * p.l3 ** 2 / 3
    m33 = p.m3 * p.l3 ** 2 / 3
    return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])


def Mnp(model, x):
    return np.array(model.mass_matrix(list(x)), dtype=float)


def dM_dx(model, x, eps=1e-5):
    """dM/dx_k, k = 1..3, by central differences of the model's mass matrix: shape (3, 3, 3),
    index [k, i, j] = d M_ij / d x_k."""
    x = np.asarray(x, dtype=float)
    out = np.empty((3, 3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        out[k] = (Mnp(model, x + e) - Mnp(model, x - e)) / (2 * eps)
    return out


def christoffel(model, x):
    """Gamma[k, i, j] = 1/2 (dM_ki/dx_j + dM_kj/dx_i - dM_ij/dx_k) (first kind)."""
    D = dM_dx(model, x)  # D[k, i, j] = dM_ij/dx_k
    G = np.empty((3, 3, 3))
    for k in range(3):
        for i in range(3):
            for j in range(3):
                G[k, i, j] = 0.5 * (D[j, k, i] + D[i, k, j] - D[k, i, j])
    return G


def lagrangian_coriolis(model, x, v):
    """h_k = sum_ij Gamma_kij v_i v_j = (M' v - 1/2 d/dx (v' M v))_k: the Euler-Lagrange
    velocity terms of T = 1/2 v' M(x) v."""
    return np.einsum("kij,i,j->k", christoffel(model, x), v, v)


def christoffel_N(model, x, v):
    """Coriolis matrix N_kj = sum_i Gamma_kij v_i (N v = h, M' - 2N skew-symmetric)."""
    return np.einsum("kij,i->kj", christoffel(model, x), v)


def Mdot(model, x, v):
    return np.einsum("kij,k->ij", dM_dx(model, x), v)


def N_from_BC(model, x, v):
    """A Coriolis matrix built from the model's own B and C matrices: each row k of
    B<v,v> + C v^2 is the quadratic form v' Q_k v with the symmetric Q_k
    (Q_k[i,i] = C[k,i], Q_k[i,j] = Q_k[j,i] = B[k, pair(i,j)] / 2); N_kj = (Q_k v)_j.
    If the model's h is the Lagrangian one this is exactly the Christoffel matrix."""
    B = np.array(model.B(list(x)), dtype=float)
    C = np.array(model.C(list(x)), dtype=float)
    pairs = [(0, 1), (0, 2), (1, 2)]  # <v,v> = [v1 v2, v1 v3, v2 v3]
    N = np.zeros((3, 3))
    for k in range(3):
        Q = np.diag(C[k])
        for col, (i, j) in enumerate(pairs):
            Q[i, j] += 0.5 * B[k, col]
            Q[j, i] += 0.5 * B[k, col]
        N[k] = Q @ v
    return N


def model_h(model, x, v):
    h2, h3 = model.coriolis(x[2], v[1], v[2])
    return np.array([0.0, h2, h3])


@pytest.fixture
def rng():
    return np.random.default_rng(RNG_SEED)


# --- mass matrix -----------------------------------------------------------------------------
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_mass_matrix_matches_eq4(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng, 50):
        np.testing.assert_allclose(Mnp(model, x), M_eq4(params, x), rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_mass_matrix_symmetric_positive_definite(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng):
        M = Mnp(model, x)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
    # and on a regular grid of x3 (M depends on x3 only)
    for x3 in np.linspace(-math.pi, math.pi, 361):
        assert np.linalg.eigvalsh(Mnp(model, [0.0, 0.0, x3])).min() > 0.0


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_lambda_max_inv_mass_is_max_eigenvalue_of_inverse(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng):
        lam = np.linalg.eigvalsh(np.linalg.inv(Mnp(model, x))).max()
        assert model.lambda_max_inv_mass(float(x[2])) == pytest.approx(lam, rel=1e-9)


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_inverse_mass_matches_numpy_inverse(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng):
        P = np.linalg.inv(Mnp(model, x))
        p11, p22, p23, p33 = model.inverse_mass(float(x[2]))
        got = np.array([[p11, 0.0, 0.0], [0.0, p22, p23], [0.0, p23, p33]])
        np.testing.assert_allclose(got, P, rtol=1e-10, atol=1e-12 * np.abs(P).max())


# --- Coriolis / Christoffel, E1 --------------------------------------------------------------
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_coriolis_equals_lagrangian(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        ref = lagrangian_coriolis(model, x, v)
        np.testing.assert_allclose(model_h(model, x, v), ref, rtol=0, atol=1e-7)


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_coriolis_as_printed_is_not_lagrangian(params, rng):
    """E1 evidence: the printed C[3,2] = -l2 l3 m3 sin(x3)/2 gives a row 3 that differs from
    the Lagrangian by l2 l3 m3 sin(x3) v2^2 (row 2 is unaffected)."""
    printed = ManipulatorModel(params, c32_as_printed=True)
    a = params.l2 * params.l3 * params.m3
    x, v = np.array([0.1, 0.3, 1.0]), np.array([0.0, 2.0, -3.0])
    ref = lagrangian_coriolis(printed, x, v)  # M does not depend on the flag
    got = model_h(printed, x, v)
    assert got[1] == pytest.approx(ref[1], abs=1e-7)
    assert abs(got[2] - ref[2]) == pytest.approx(a * math.sin(1.0) * 4.0, rel=1e-6)
    assert abs(got[2] - ref[2]) > 1e-3
    n_checked = 0
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        if abs(math.sin(x[2]) * v[1] ** 2) < 1e-2:
            continue  # sin(x3) v2^2 ~ 0: the two signs coincide there
        n_checked += 1
        assert not np.allclose(model_h(printed, x, v), lagrangian_coriolis(printed, x, v),
                               rtol=0, atol=1e-7)
    assert n_checked > 80


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_christoffel_N_is_model_N_and_Mdot_minus_2N_skew(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        Nc = christoffel_N(model, x, v)
        Nm = N_from_BC(model, x, v)
        # the matrix built from the model's B and C is the Christoffel matrix ...
        np.testing.assert_allclose(Nm, Nc, rtol=0, atol=1e-7)
        # ... and reproduces the model's Coriolis vector exactly
        np.testing.assert_allclose(Nm @ v, model_h(model, x, v), rtol=1e-12, atol=1e-13)
        # M' - 2N skew-symmetric (M' = dM/dt analytically: only x3 enters M)
        a = params.l2 * params.l3 * params.m3
        s3 = math.sin(x[2])
        Md = np.array([[0, 0, 0], [0, -a * s3 * v[2], -0.5 * a * s3 * v[2]],
                       [0, -0.5 * a * s3 * v[2], 0]])
        np.testing.assert_allclose(Md, Mdot(model, x, v), rtol=0, atol=1e-8)
        S = Md - 2 * Nm
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-12)
        # factorisation-independent form of the same property: v'(M' v - 2h) = 0
        assert abs(v @ (Md @ v) - 2 * v @ model_h(model, x, v)) < 1e-12


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_Mdot_minus_2N_not_skew_with_printed_c32(params):
    """E1: with the printed sign, M' - 2N is not skew-symmetric for the N of B and C, and the
    spurious power v'(M' v - 2h)/2 = l2 l3 m3 sin(x3) v2^2 v3 is not zero (no factorisation N
    of the printed h can be skew)."""
    printed = ManipulatorModel(params, c32_as_printed=True)
    a = params.l2 * params.l3 * params.m3
    x, v = np.array([0.1, 0.3, 1.0]), np.array([0.0, 2.0, -3.0])
    S = Mdot(printed, x, v) - 2 * N_from_BC(printed, x, v)
    assert np.abs(S + S.T).max() > 1e-2
    power = 0.5 * (v @ Mdot(printed, x, v) @ v) - v @ model_h(printed, x, v)
    assert power == pytest.approx(a * math.sin(1.0) * v[1] ** 2 * v[2], rel=1e-6)


def test_c32_flag_only_changes_sign_of_C32():
    x = [0.2, -0.4, 0.9]
    good, printed = ManipulatorModel(), ManipulatorModel(c32_as_printed=True)
    Cg, Cp = np.array(good.C(x)), np.array(printed.C(x))
    assert Cg[2, 1] == pytest.approx(+0.5 * good.a * math.sin(0.9), rel=1e-15)
    assert Cp[2, 1] == pytest.approx(-0.5 * good.a * math.sin(0.9), rel=1e-15)
    Cg[2, 1] = Cp[2, 1] = 0.0
    assert np.array_equal(Cg, Cp)
    assert np.array_equal(np.array(good.B(x)), np.array(printed.B(x)))


# --- B, C matrices vs the hot path --------------------------------------------------------------
@pytest.mark.parametrize("c32_as_printed", [False, True])
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_B_C_matrices_match_coriolis(params, c32_as_printed, rng):
    model = ManipulatorModel(params, c32_as_printed=c32_as_printed)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        B = np.array(model.B(list(x)))
        C = np.array(model.C(list(x)))
        vv = np.array([v[0] * v[1], v[0] * v[2], v[1] * v[2]])
        lhs = B @ vv + C @ v ** 2
        h2, h3 = model.coriolis(float(x[2]), float(v[1]), float(v[2]))
        np.testing.assert_allclose(lhs, [0.0, h2, h3], rtol=1e-13, atol=1e-14)


def test_G_is_weight_on_joint1():
    p = PARAM_SETS[1]
    model = ManipulatorModel(p)
    assert model.G([0.3, 1.0, 2.0]) == pytest.approx([(p.m1 + p.m2 + p.m3) * p.g, 0.0, 0.0], rel=1e-15)


# --- forward / inverse dynamics, f --------------------------------------------------------------
@pytest.mark.parametrize("c32_as_printed", [False, True])
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_forward_inverse_dynamics_roundtrip(params, c32_as_printed, rng):
    model = ManipulatorModel(params, c32_as_printed=c32_as_printed)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        acc = rng.uniform(-50.0, 50.0, 3)
        tau_d = rng.uniform(-3.0, 3.0, 3)
        tau = model.inverse_dynamics(list(x), list(v), list(acc), list(tau_d))
        acc2 = model.forward_dynamics(list(x), list(v), tau, list(tau_d))
        np.testing.assert_allclose(acc2, acc, rtol=1e-10, atol=1e-10 * np.abs(acc).max())
        # and inverse_dynamics is eq (1) evaluated with numpy
        M = Mnp(model, x)
        B, C, G = (np.array(model.B(list(x))), np.array(model.C(list(x))), np.array(model.G(list(x))))
        vv = np.array([v[0] * v[1], v[0] * v[2], v[1] * v[2]])
        ref = M @ acc + B @ vv + C @ v ** 2 + G + tau_d
        np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_forward_dynamics_matches_numpy_solve(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        tau = rng.uniform(-40.0, 40.0, 3)
        tau_d = rng.uniform(-3.0, 3.0, 3)
        G = np.array([(params.m1 + params.m2 + params.m3) * params.g, 0.0, 0.0])
        ref = np.linalg.solve(M_eq4(params, x), tau - lagrangian_coriolis(model, x, v) - G - tau_d)
        got = model.forward_dynamics(list(x), list(v), list(tau), list(tau_d))
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("c32_as_printed", [False, True])
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_f_is_free_acceleration(params, c32_as_printed, rng):
    """f(x, v) = -p (B<v,v> + C v^2) - p G of (5): the acceleration with tau = tau_d = 0."""
    model = ManipulatorModel(params, c32_as_printed=c32_as_printed)
    for x in sample_x(rng, 100):
        v = rng.uniform(-5.0, 5.0, 3)
        f = np.array(model.f(list(x), list(v)))
        fd = np.array(model.forward_dynamics(list(x), list(v), [0.0] * 3, [0.0] * 3))
        np.testing.assert_allclose(f, fd, rtol=1e-12, atol=1e-12 * np.abs(fd).max())
        P = np.linalg.inv(Mnp(model, x))
        ref = -P @ model_h(model, x, v) - P @ np.array(model.G(list(x)))
        np.testing.assert_allclose(f, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


# --- energy -------------------------------------------------------------------------------------
@pytest.mark.parametrize("params", PARAM_SETS, ids=_ids)
def test_energy_is_kinetic_plus_potential(params, rng):
    model = ManipulatorModel(params)
    for x in sample_x(rng, 50):
        v = rng.uniform(-5.0, 5.0, 3)
        ref = 0.5 * v @ M_eq4(params, x) @ v + (params.m1 + params.m2 + params.m3) * params.g * x[0]
        assert model.energy(list(x), list(v)) == pytest.approx(ref, rel=1e-12, abs=1e-12)


# --- parameter validation -----------------------------------------------------------------------
@pytest.mark.parametrize("name,value", [("m2", -1), ("l3", 0), ("m1", 0.0), ("l2", -0.5),
                                        ("m3", float("nan"))])
def test_params_must_be_positive(name, value):
    with pytest.raises(ValueError) as ei:
        ManipulatorParams(**{name: value})
    msg = str(ei.value)
    assert name in msg
    assert repr(value) in msg
    if not (isinstance(value, float) and math.isnan(value)):
        assert "0 < value" in msg


def test_m2_negative_message():
    with pytest.raises(ValueError, match=r"m2.*-1.*0 < value"):
        ManipulatorParams(m2=-1)


def test_l3_zero_message():
    with pytest.raises(ValueError, match=r"l3.*0.*0 < value"):
        ManipulatorParams(l3=0)


def test_g_may_be_zero_but_not_negative():
    ManipulatorParams(g=0.0)
    with pytest.raises(ValueError, match=r"g.*-9\.81.*>= 0"):
        ManipulatorParams(g=-9.81)
