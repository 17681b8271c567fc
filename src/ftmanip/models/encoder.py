"""Position encoder: what a position-only controller really sees of the joint positions.

Placed between the plant's x[1..3] and the controller's x[1..3].  Discrete time, the same
protocol as :class:`ftmanip.models.finite_time.FiniteTimeController`:

* :meth:`Encoder.output` at t_k, from the true x(t_k), returns the measurement published at t_k:
  m_k = Q(x(t_k) + n_k), delayed by ``delay`` samples (direct feedthrough when ``delay`` = 0);
* :meth:`Encoder.advance` commits m_k to the delay line and draws n_{k+1}.

Q is a per-joint mid-tread quantizer, n_k per-joint Gaussian noise from a seeded generator.
An ideal encoder (zero resolution, zero noise, no delay) returns x bit for bit.  Pure Python,
standard library only: the module runs inside the FMUs' Python.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass

from ftmanip.models.parameters import Parameters, param
from ftmanip.models.kind import Dependency, Kind, inp, out

MAX_DELAY = 10000  # samples: bounds the memory of the delay line (3 floats a sample)
MAX_SEED = 1e15    # every whole number up to here is exact as a float (an FMI Real)


def resolution_from_counts(counts_per_rev) -> float:
    """The quantization step, in rad, of a rotary encoder with ``counts_per_rev`` counts.

    Parameters
    ----------
    counts_per_rev : int or float
        Counts per revolution (after any interpolation/quadrature), > 0.

    Returns
    -------
    float
        2 pi / counts_per_rev, the value of :attr:`EncoderParams.resolution` for joints 2-3.
        For the prismatic joint 1 the resolution is given directly in metres per count.
    """
    c = float(counts_per_rev)
    if not (math.isfinite(c) and c > 0.0):
        raise ValueError(f"counts_per_rev = {counts_per_rev!r} is out of range: must be > 0 and finite")
    return 2.0 * math.pi / c


def _whole(name, value):
    if value != math.floor(value):
        raise ValueError(f"{name} = {value!r} is out of range: must be a whole number")


@dataclass(frozen=True)
class EncoderParams(Parameters):
    """Parameters of the position encoder; the defaults are an ideal encoder.

    ``resolution`` is one uniform quantum per joint in joint units: metres per count for the
    prismatic joint 1, radians per count for the revolute joints 2-3, where an encoder with N
    counts per revolution has 2 pi / N (:func:`resolution_from_counts`).  ``seed`` and ``delay``
    are whole numbers held as Reals (the FMI parameters are Real or Boolean, see
    :mod:`ftmanip.models.parameters`); a fraction is refused.
    """

    resolution: tuple = param((0.0, 0.0, 0.0), quantity="position", min=0.0,
                              description="quantization step (m per count for the prismatic joint 1, "
                                          "rad per count for joints 2-3); 0: none")
    noise_std: tuple = param((0.0, 0.0, 0.0), quantity="position", min=0.0,
                             description="standard deviation of additive Gaussian noise")
    seed: float = param(0.0, min=0.0, max=MAX_SEED, description="seed of the noise generator (a whole number)")
    delay: float = param(0.0, min=0.0, max=float(MAX_DELAY),
                         description="delay in whole samples (communication steps)")

    def __post_init__(self):
        super().__post_init__()
        _whole("seed", self.seed)
        _whole("delay", self.delay)


def quantize(value: float, q: float) -> float:
    """Mid-tread quantization: the multiple of ``q`` nearest to ``value``, ``q * round(value / q)``.

    Parameters
    ----------
    value : float
        The (noisy) position.
    q : float
        The step, >= 0; 0 returns ``value`` itself (bit for bit).

    Returns
    -------
    float
        Ties (``value / q`` exactly half-way) go to the even count (Python's ``round``, IEEE
        round-half-even), so a symmetric input has no bias.  A non-finite ``value / q`` (NaN,
        infinite, or overflowing) returns ``value`` unchanged.
    """
    if q == 0.0:
        return value
    r = value / q
    if not math.isfinite(r):
        return value
    return q * round(r)


class Encoder:
    """Quantizing, noisy, delaying position sensor of the three joints.

    Sample k (time t_k): :meth:`output` returns ``y_k = m_{k-d}`` with ``m_i = Q(x(t_i) + n_i)``
    and ``d = delay``.  For k < d, before the line is full, it returns the first measurement
    m_0 (the sensor's first reading is held, rather than an invented value such as 0).
    :meth:`output` does not change the state (it may be called again at the same sample, with the
    same or a new x, and uses the same n_k); :meth:`advance` commits m_k and moves on.

    The noise n_k is drawn once per sample from ``random.Random(seed)`` (Mersenne Twister):
    three standard normals in joint order 1, 2, 3, scaled by ``noise_std``, whenever any
    ``noise_std`` is nonzero, so joint j's sequence depends only on the seed and k.  A joint
    with zero noise and zero resolution passes its position through unchanged (no ``+ 0.0``,
    which would turn -0.0 into 0.0).

    Parameters
    ----------
    params : EncoderParams, optional
        Default: an ideal encoder.
    """

    def __init__(self, params: EncoderParams | None = None):
        self.params = p = params or EncoderParams()
        self._q = tuple(p.resolution)
        self._std = tuple(p.noise_std)
        self._noisy = any(s > 0.0 for s in self._std)
        self._delay = int(p.delay)
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(self):
        """Back to sample 0: empty delay line, generator re-seeded, n_0 drawn."""
        self.sample = 0
        self._line: deque = deque(maxlen=self._delay or None)  # m_{k-d} .. m_{k-1}
        self._rng = random.Random(int(self.params.seed)) if self._noisy else None
        self._noise = self._draw()
        self._cache = None  # m_k, set by output()

    def _draw(self):
        if self._rng is None:
            return [0.0, 0.0, 0.0]
        g = self._rng.gauss
        z = [g(0.0, 1.0), g(0.0, 1.0), g(0.0, 1.0)]  # all three, in a fixed order
        s = self._std
        return [s[0] * z[0], s[1] * z[1], s[2] * z[2]]

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable (floats round-trip exactly through repr).

        Returns
        -------
        dict
            ``sample`` (int), ``line`` (list of [m1, m2, m3], oldest first), ``noise`` (n_k) and
            ``rng``: the generator's ``getstate()`` as [version, [625 ints], gauss_next] (None
            when there is no noise).
        """
        rng = None
        if self._rng is not None:
            version, internal, gauss_next = self._rng.getstate()
            rng = [version, list(internal), gauss_next]
        return {"sample": self.sample, "line": [list(m) for m in self._line],
                "noise": list(self._noise), "rng": rng}

    def set_state(self, state: dict):
        """Restore a :meth:`get_state` (also after a JSON round trip); the outputs that follow
        are those of the original run, bit for bit.  Raises ValueError on a state that does not
        fit these parameters."""
        try:
            line = [tuple(float(v) for v in m) for m in state["line"]]
            noise = [float(v) for v in state["noise"]]
            sample = int(state["sample"])
            rng = state["rng"]
            if len(noise) != 3 or any(len(m) != 3 for m in line) or len(line) > self._delay:
                raise ValueError("shape")
            if (rng is None) == self._noisy:
                raise ValueError("generator")
            gen = None
            if rng is not None:
                version, internal, gauss_next = rng
                gen = random.Random()
                gen.setstate((int(version), tuple(int(v) for v in internal),
                              None if gauss_next is None else float(gauss_next)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"encoder state does not fit these parameters ({exc})") from None
        self.sample = sample
        self._line = deque(line, maxlen=self._delay or None)
        self._noise = noise
        self._rng = gen
        self._cache = None

    # --- the sample -------------------------------------------------------------------------
    def measure(self, x) -> list:
        """m_k = Q(x + n_k) per joint, undelayed; x passes through where resolution and noise are 0."""
        q, n, s = self._q, self._noise, self._std
        m = [0.0, 0.0, 0.0]
        for j in range(3):
            v = float(x[j])
            if s[j] != 0.0:
                v = v + n[j]
            m[j] = quantize(v, q[j])
        return m

    def output(self, t, x) -> list:
        """The measurement published at t_k from the true position x(t_k); also the attribute ``y``.

        Parameters
        ----------
        t : float
            t_k (unused: the encoder counts samples); the model protocol of ftmanip.models.kind.
        x : sequence of 3 floats
            The joint positions at t_k.

        Returns
        -------
        list of 3 floats
            m_{k-d}; m_0 while k < d; m_k itself when d = 0.
        """
        m = self.measure(x)
        self._cache = m
        line = self._line
        self.y = y = list(line[0]) if line else list(m)
        return y

    def advance(self, h=None, t=None):
        """Commit m_k (from the last :meth:`output` of this sample) and move to sample k + 1.

        Parameters
        ----------
        h, t : float, optional
            The step and t_k; unused (the encoder counts samples, not time), taken for the common
            protocol of the models.
        """
        if self._cache is None:
            raise RuntimeError("Encoder.advance() needs output(x) at this sample first")
        if self._delay:
            self._line.append(tuple(self._cache))
        self._noise = self._draw()
        self.sample += 1
        self._cache = None


ENCODER = Kind(
    "Encoder",
    "Joint position encoder: quantization per joint, additive Gaussian noise with a seed, "
    "a delay of whole samples (the sensor of a position-feedback controller)",
    EncoderParams, Encoder,
    (inp("x", "position", "true position of joint {i}"),
     out("y", "position", "measured position of joint {i}")),
    (Dependency("y", ("x",), elementwise=True),),
    (0.0, 10.0, 1e-4)
)
