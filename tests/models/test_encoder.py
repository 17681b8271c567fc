"""The position encoder: ideal passthrough, quantization, noise, delay, sampling, state, parameters."""

import json
import math
import random
import struct

import pytest

from ftmanip.models.encoder import MAX_DELAY, Encoder, EncoderParams, quantize, resolution_from_counts
from ftmanip.models.parameters import declarations

H = 1e-3


def bits(values):
    """The IEEE bit patterns (distinguishes -0.0 from 0.0, and every NaN payload)."""
    return [struct.pack("<d", v) for v in values]


def flat(rows):
    return [v for row in rows for v in row]


def run(enc, xs):
    """Outputs of ``enc`` along the positions ``xs`` (one sample each)."""
    out = []
    for x in xs:
        out.append(enc.output(0.0, x))
        enc.advance(H)
    return out


def path(n, start=0):
    """A deterministic position history, varied per joint."""
    return [[0.3 * math.sin(0.01 * k), 1.0 + math.cos(0.013 * k), -0.5 * math.sin(0.007 * k + 1.0)]
            for k in range(start, start + n)]


# --- ideal encoder ------------------------------------------------------------------------
EDGE = [-0.0, 0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, -1.7976931348623157e308,
        1e-300, -1e300, 0.1, -math.pi, 1.0 + 2 ** -52, math.inf, -math.inf]


def test_ideal_encoder_passes_positions_through_bit_for_bit():
    enc = Encoder()
    for i in range(len(EDGE)):
        x = [EDGE[i], EDGE[(i + 5) % len(EDGE)], EDGE[(i + 9) % len(EDGE)]]
        for _ in range(2):  # read twice within the sample
            y = enc.output(0.0, x)
            assert bits(y) == bits(x)
        enc.advance(H)
    y = enc.output(0.0, [-0.0, -0.0, -0.0])
    assert all(math.copysign(1.0, v) == -1.0 for v in y)  # -0.0 kept, not turned into 0.0


def test_per_joint_passthrough_where_that_joint_is_ideal():
    """Noise and quantization on joint 1 only leave joints 2-3 untouched, bit for bit."""
    enc = Encoder(EncoderParams(resolution=(1e-6, 0.0, 0.0), noise_std=(1e-5, 0.0, 0.0), seed=3))
    for x in [[0.1, -0.0, 1e-310], [0.2, 1e300, -0.0]]:
        y = enc.output(0.0, x)
        assert bits(y[1:]) == bits(x[1:])
        assert y[0] != x[0]
        enc.advance(H)


def test_output_is_a_new_list():
    enc = Encoder()
    x = [1.0, 2.0, 3.0]
    y = enc.output(0.0, x)
    y[0] = 99.0
    assert x == [1.0, 2.0, 3.0] and enc.output(0.0, x) == [1.0, 2.0, 3.0]


# --- quantization -------------------------------------------------------------------------
def test_counts_per_revolution():
    assert resolution_from_counts(2 ** 18) == 2 * math.pi / 2 ** 18
    assert resolution_from_counts(4096.0) == 2 * math.pi / 4096
    for bad in (0, -5, math.nan, math.inf):
        with pytest.raises(ValueError, match="counts_per_rev"):
            resolution_from_counts(bad)


@pytest.mark.parametrize("q", [resolution_from_counts(2 ** 18), 1e-6, 1e-3, 0.37])
def test_quantization_error_at_most_half_a_step_and_outputs_are_multiples(q):
    rng = random.Random(7)
    enc = Encoder(EncoderParams(resolution=(q, q, q)))
    for _ in range(5000):
        x = [rng.uniform(-4.0, 4.0) for _ in range(3)]
        y = enc.output(0.0, x)
        for xj, yj in zip(x, y):
            # q/2 exactly, plus the rounding of the product q * n (one ulp of the result)
            assert abs(yj - xj) <= q / 2 + math.ulp(yj)
            n = round(yj / q)
            assert yj == q * n  # an integer multiple of q
        enc.advance(H)


def test_quantization_is_mid_tread_and_ties_go_to_even():
    q = 0.25  # a power of two: every value below is exact
    assert quantize(0.1, q) == 0.0  # mid-tread: zero is a level
    assert quantize(-0.1, q) == 0.0
    assert quantize(0.125, q) == 0.0  # tie: 0.5 counts -> 0 (even)
    assert quantize(0.375, q) == 0.5  # tie: 1.5 counts -> 2
    assert quantize(-0.375, q) == -0.5
    assert quantize(0.13, q) == 0.25
    assert quantize(0.1, 0.0) == 0.1
    assert quantize(math.inf, q) == math.inf and math.isnan(quantize(math.nan, q))
    assert quantize(1e308, 1e-10) == 1e308  # x / q overflows: passed through, no exception


# --- noise ----------------------------------------------------------------------------------
def test_noise_mean_and_std_within_statistical_tolerance():
    sigma = (1e-3, 2e-4, 5e-2)
    N = 20000
    enc = Encoder(EncoderParams(noise_std=sigma, seed=12345))
    x = [0.5, -1.0, 2.0]
    ys = run(enc, [x] * N)
    for j in range(3):
        e = [y[j] - x[j] for y in ys]
        mean = sum(e) / N
        std = math.sqrt(sum((v - mean) ** 2 for v in e) / (N - 1))
        # 5 standard errors: sigma / sqrt(N) for the mean, sigma / sqrt(2 N) for the std
        assert abs(mean) < 5 * sigma[j] / math.sqrt(N)
        assert abs(std - sigma[j]) < 5 * sigma[j] / math.sqrt(2 * N)


def test_same_seed_same_sequence_different_seed_different():
    p = EncoderParams(noise_std=(1e-3, 1e-3, 1e-3), seed=1)
    xs = path(200)
    a = run(Encoder(p), xs)
    b = run(Encoder(p), xs)
    c = run(Encoder(p.replace(seed=2)), xs)
    assert bits(flat(a)) == bits(flat(b))
    assert all(ra[j] != rc[j] for ra, rc in zip(a, c) for j in range(3))


def test_joint_noise_depends_only_on_seed_and_sample():
    """Joint 1's sequence does not change when joint 2's noise is switched off."""
    xs = path(100)
    a = run(Encoder(EncoderParams(noise_std=(1e-3, 1e-3, 0.0), seed=9)), xs)
    b = run(Encoder(EncoderParams(noise_std=(1e-3, 0.0, 0.0), seed=9)), xs)
    assert [r[0] for r in a] == [r[0] for r in b]


def test_noise_then_quantization():
    q, sigma = 1e-3, 2e-3
    enc = Encoder(EncoderParams(resolution=(q, q, q), noise_std=(sigma, sigma, sigma), seed=4))
    ref = Encoder(EncoderParams(noise_std=(sigma, sigma, sigma), seed=4))
    for x in path(300):
        y, noisy = enc.output(0.0, x), ref.output(0.0, x)
        assert y == [quantize(v, q) for v in noisy]
        enc.advance(H)
        ref.advance(H)


# --- delay ------------------------------------------------------------------------------
@pytest.mark.parametrize("d", [1, 3, 17])
def test_delay_of_whole_samples(d):
    p = EncoderParams(resolution=(1e-4, 1e-4, 1e-4), noise_std=(1e-4, 1e-4, 1e-4), seed=5)
    xs = path(120)
    undelayed = run(Encoder(p), xs)
    delayed = run(Encoder(p.replace(delay=d)), xs)
    for k in range(len(xs)):
        # k >= d: the measurement of d samples ago; before that the first one, m_0
        assert delayed[k] == undelayed[k - d if k >= d else 0]


def test_delay_holds_m0_at_the_first_samples_even_if_x0_is_reread():
    enc = Encoder(EncoderParams(delay=2))
    assert enc.output(0.0, [1.0, 2.0, 3.0]) == [1.0, 2.0, 3.0]
    assert enc.output(0.0, [4.0, 5.0, 6.0]) == [4.0, 5.0, 6.0]  # re-read at t_0 with a new x: m_0 is that
    enc.advance(H)
    assert enc.output(0.0, [7.0, 8.0, 9.0]) == [4.0, 5.0, 6.0]
    enc.advance(H)
    assert enc.output(0.0, [0.0, 0.0, 0.0]) == [4.0, 5.0, 6.0]  # k = d = 2: m_0
    enc.advance(H)
    assert enc.output(0.0, [0.0, 0.0, 0.0]) == [7.0, 8.0, 9.0]  # k = 3: m_1


# --- the sample -----------------------------------------------------------------------------
def test_output_is_idempotent_within_a_sample_and_advance_moves_on():
    enc = Encoder(EncoderParams(noise_std=(1e-3, 1e-3, 1e-3), seed=11))
    x = [0.1, 0.2, 0.3]
    first = enc.output(0.0, x)
    for _ in range(5):
        assert bits(enc.output(0.0, x)) == bits(first)
    other = enc.output(0.0, [0.4, 0.5, 0.6])  # new inputs at the same sample: the same noise
    assert [o - b for o, b in zip(other, [0.4, 0.5, 0.6])] == pytest.approx(
        [f - a for f, a in zip(first, x)], abs=1e-15)
    enc.advance(H)
    assert enc.output(0.0, x) != first
    assert enc.sample == 1


def test_advance_needs_an_output_first():
    enc = Encoder()
    with pytest.raises(RuntimeError, match="output"):
        enc.advance(H)
    enc.output(0.0, [0.0, 0.0, 0.0])
    enc.advance(H)
    with pytest.raises(RuntimeError, match="output"):
        enc.advance(H)


def test_reset_starts_the_same_run_again():
    p = EncoderParams(noise_std=(1e-3, 1e-3, 1e-3), seed=8, delay=4)
    enc = Encoder(p)
    xs = path(50)
    a = run(enc, xs)
    enc.reset()
    assert run(enc, xs) == a


# --- state ----------------------------------------------------------------------------------
@pytest.mark.parametrize("p", [
    EncoderParams(resolution=(1e-5, resolution_from_counts(2 ** 18), 1e-4), noise_std=(1e-4, 2e-4, 3e-5),
                  seed=2024, delay=7),
    EncoderParams(noise_std=(1e-3, 0.0, 1e-3), seed=1),
    EncoderParams(delay=3),
    EncoderParams(),
])
def test_state_restores_the_future_bit_for_bit(p):
    enc = Encoder(p)
    run(enc, path(100))
    state = json.loads(json.dumps(enc.get_state()))
    xs = path(100, start=100)
    a = run(enc, xs)
    enc.set_state(state)
    b = run(enc, xs)
    assert bits(flat(a)) == bits(flat(b))
    fresh = Encoder(p)  # a new instance restored from the state continues the same way
    fresh.set_state(state)
    assert bits(flat(run(fresh, xs))) == bits(flat(a))


def test_state_at_an_odd_gauss_draw_count_restores_gauss_next():
    """random.gauss draws pairs: the cached second value must be part of the state."""
    enc = Encoder(EncoderParams(noise_std=(1.0, 1.0, 1.0), seed=3))  # 3 draws a sample
    run(enc, path(2))  # n_0, n_1, n_2 drawn: 9 draws, the pair's second value cached
    state = enc.get_state()
    assert state["rng"][2] is not None
    a = run(enc, path(10))
    enc.set_state(json.loads(json.dumps(state)))
    assert run(enc, path(10)) == a


def test_state_that_does_not_fit_is_refused():
    noisy = Encoder(EncoderParams(noise_std=(1e-3, 0.0, 0.0)))
    ideal = Encoder()
    with pytest.raises(ValueError, match="encoder state"):
        ideal.set_state(noisy.get_state())
    with pytest.raises(ValueError, match="encoder state"):
        noisy.set_state(ideal.get_state())
    delayed = Encoder(EncoderParams(delay=3))
    run(delayed, path(5))
    with pytest.raises(ValueError, match="encoder state"):
        Encoder(EncoderParams(delay=2)).set_state(delayed.get_state())
    with pytest.raises(ValueError, match="encoder state"):
        ideal.set_state({"line": []})


# --- parameters -----------------------------------------------------------------------------
@pytest.mark.parametrize("kw, name", [
    ({"resolution": (-1e-3, 0.0, 0.0)}, r"resolution\[1\]"),
    ({"resolution": (0.0, 0.0, math.inf)}, r"resolution\[3\]"),
    ({"noise_std": (0.0, math.nan, 0.0)}, r"noise_std\[2\]"),
    ({"noise_std": (0.0, -1.0, 0.0)}, r"noise_std\[2\]"),
    ({"delay": 1.5}, "delay"),
    ({"delay": -1.0}, "delay"),
    ({"delay": MAX_DELAY + 1}, "delay"),
    ({"delay": math.nan}, "delay"),
    ({"seed": 0.5}, "seed"),
    ({"seed": -3}, "seed"),
    ({"seed": math.inf}, "seed"),
])
def test_bad_parameters_raise_one_line_naming_the_parameter(kw, name):
    with pytest.raises(ValueError, match=rf"^{name} = ") as exc:
        EncoderParams(**kw)
    assert "\n" not in str(exc.value)


def test_parameters_are_fmi_reals_with_joint_units():
    decl = {d.name: d for d in declarations(EncoderParams)}
    assert list(decl) == ["resolution[1]", "resolution[2]", "resolution[3]",
                          "noise_std[1]", "noise_std[2]", "noise_std[3]", "seed", "delay"]
    assert all(d.type == "Real" for d in decl.values())
    assert (decl["resolution[1]"].unit, decl["resolution[2]"].unit, decl["noise_std[3]"].unit) == ("m", "rad", "rad")
    assert decl["delay"].max == MAX_DELAY
    p = EncoderParams(delay=MAX_DELAY, seed=7)
    assert Encoder(p)._delay == MAX_DELAY and isinstance(p.seed, float)
