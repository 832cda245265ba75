"""Wind for the plant (no ROS): a steady vector, Dryden turbulence (MIL-F-8785C) and 1 - cos
gust events, in map ENU [m/s].

Dryden (MIL-F-8785C, sec. 3.7.2): the turbulence components u (along the steady wind's
horizontal direction, map x when there is none), v (horizontal, 90 deg to the left of u) and w
(up) are white noise shaped by

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2
    (H_w as H_v with sigma_w, L_w)

so that their one-sided spectra over omega [rad/s] are Phi_i(omega) = |H_i(j omega)|^2 with
integral sigma_i^2 (``dryden_psd``). V [m/s] is the airspeed of Taylor's frozen turbulence (a
constant here). Each filter is discretised exactly for the step dt (zero-order noise samples of
the continuous process, Van Loan's method), starts in its stationary distribution and is driven
by seeded normal noise: the wind of step k is a deterministic function of the seed and k.

Gust k (``Gust``): w(t) = A_k / 2 (1 - cos(2 pi (t - t_k) / d_k)) for t_k <= t <= t_k + d_k,
else 0 (the full 1 - cos shape: it rises to A_k at mid-gust and returns to 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FT = 0.3048          # m per foot
SEED_STREAM = 1      # the wind's random stream in np.random.default_rng((seed, vehicle, stream))


@dataclass(frozen=True)
class Gust:
    """A 1 - cos gust: peak wind `amplitude` (3, map ENU) [m/s], from `start` [s] for
    `duration` [s]."""

    amplitude: tuple
    start: float
    duration: float

    def __post_init__(self) -> None:
        if len(self.amplitude) != 3 or not all(math.isfinite(a) for a in self.amplitude):
            raise ValueError(f'gust amplitude must be 3 finite numbers, got {self.amplitude}')
        if not (math.isfinite(self.start) and self.start >= 0.0 and self.duration > 0.0):
            raise ValueError(f'gust needs start >= 0 and duration > 0, got {self.start}, '
                             f'{self.duration}')

    def at(self, t: float) -> np.ndarray:
        """The gust's wind at time t [s] (map ENU) [m/s]."""
        s = t - self.start
        if s < 0.0 or s > self.duration:
            return np.zeros(3)
        return np.asarray(self.amplitude, dtype=float) * (
            0.5 * (1.0 - math.cos(2.0 * math.pi * s / self.duration)))


@dataclass(frozen=True)
class WindParams:
    """Steady wind (map ENU) [m/s], Dryden intensities sigma_u, v, w [m/s] and length scales
    L_u, v, w [m] at airspeed V [m/s], and the gust events. Defaults: no wind."""

    steady: tuple = (0.0, 0.0, 0.0)
    sigma: tuple = (0.0, 0.0, 0.0)
    length: tuple = (1.0, 1.0, 1.0)
    airspeed: float = 1.0
    gusts: tuple = ()

    def __post_init__(self) -> None:
        values = [*self.steady, *self.sigma, *self.length, self.airspeed]
        if len(self.steady) != 3 or len(self.sigma) != 3 or len(self.length) != 3 or not all(
                math.isfinite(v) for v in values):
            raise ValueError('wind: steady, sigma and length need 3 finite numbers each')
        if min(self.sigma) < 0.0 or min(self.length) <= 0.0 or self.airspeed <= 0.0:
            raise ValueError('wind: need sigma >= 0, length > 0 and airspeed > 0')

    @property
    def calm(self) -> bool:
        """No wind at any time."""
        return not any(self.steady) and not any(self.sigma) and not self.gusts


def mil_f_8785c_low_altitude(altitude: float, w20: float) -> tuple[tuple, tuple]:
    """MIL-F-8785C low-altitude Dryden intensities (sigma_u, v, w) [m/s] and length scales
    (L_u, v, w) [m] at `altitude` [m] (clamped to the model's 10 .. 1000 ft) for the wind speed
    `w20` [m/s] at 20 ft (light 15 kt = 7.7 m/s, moderate 30 kt, severe 45 kt):
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 (h in ft)."""
    h = min(max(altitude / FT, 10.0), 1000.0)
    base = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20
    sigma_u = sigma_w / base ** 0.4
    length_u = h / base ** 1.2 * FT
    return (sigma_u, sigma_u, sigma_w), (length_u, length_u, h * FT)


def dryden_psd(omega, sigma: float, length: float, airspeed: float, axis: int) -> np.ndarray:
    """One-sided Dryden spectrum Phi(omega) [(m/s)^2 / (rad/s)] of component `axis` (0 = u,
    1 = v, 2 = w) at angular frequency omega [rad/s]; its integral over 0 .. inf is sigma^2."""
    a = length / airspeed
    x2 = (a * np.asarray(omega, dtype=float)) ** 2
    if axis == 0:
        return sigma ** 2 * 2.0 * a / math.pi / (1.0 + x2)
    return sigma ** 2 * a / math.pi * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


def _expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small matrices)."""
    norm = float(np.abs(m).sum(axis=1).max())
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0)
    a = m / 2.0 ** squarings
    term, out = np.eye(len(m)), np.eye(len(m))
    for k in range(1, 20):
        term = term @ a / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def _shaping_filter(sigma: float, length: float, airspeed: float, axis: int):
    """(A, B, C) of H_u or H_v/H_w in controllable canonical form, state x' = A x + B n,
    y = C x."""
    a = length / airspeed
    if axis == 0:
        gain = sigma * math.sqrt(2.0 * a / math.pi)
        return np.array([[-1.0 / a]]), np.array([[1.0]]), np.array([[gain / a]])
    gain = sigma * math.sqrt(a / math.pi)
    return (np.array([[0.0, 1.0], [-1.0 / a ** 2, -2.0 / a]]), np.array([[0.0], [1.0]]),
            np.array([[gain / a ** 2, gain * math.sqrt(3.0) / a]]))


def _discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation (Van Loan) of x' = A x + B n with white n of two-sided intensity pi
    (so that the output spectrum is |H|^2 one-sided): x_k+1 = Ad x_k + w_k, w_k ~ N(0, Qd)."""
    n = len(a)
    q = math.pi * (b @ b.T)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n], m[:n, n:], m[n:, n:] = -a, q, a.T
    e = _expm(m * dt)
    ad = e[n:, n:].T
    return ad, ad @ e[:n, n:]


class DrydenTurbulence:
    """The three shaping filters as one linear system of the step dt: state x (5), turbulence
    (u, v, w) = C x [m/s] in the turbulence axes."""

    def __init__(self, sigma, length, airspeed: float, dt: float,
                 rng: np.random.Generator) -> None:
        blocks = [_shaping_filter(s, L, airspeed, i) for i, (s, L) in enumerate(zip(sigma,
                                                                                   length))]
        sizes = [len(a) for a, _b, _c in blocks]
        n = sum(sizes)
        self.ad, qd, self.c = np.zeros((n, n)), np.zeros((n, n)), np.zeros((3, n))
        i = 0
        for axis, ((a, b, c), size) in enumerate(zip(blocks, sizes)):
            ad_i, qd_i = _discretise(a, b, dt)
            self.ad[i:i + size, i:i + size], qd[i:i + size, i:i + size] = ad_i, qd_i
            self.c[axis, i:i + size] = c
            i += size
        self.noise = _factor(qd)
        # the stationary covariance P = Ad P Ad^T + Qd, so the wind is stationary from step 0
        p = np.linalg.solve(np.eye(n * n) - np.kron(self.ad, self.ad), qd.reshape(-1))
        self.rng = rng
        self.x = _factor(p.reshape(n, n)) @ rng.standard_normal(n)

    @property
    def value(self) -> np.ndarray:
        """(u, v, w) [m/s] now."""
        return self.c @ self.x

    def step(self) -> np.ndarray:
        """Advance by dt; the new (u, v, w) [m/s]."""
        self.x = self.ad @ self.x + self.noise @ self.rng.standard_normal(len(self.x))
        return self.value


def _factor(cov: np.ndarray) -> np.ndarray:
    """L with L L^T = cov for a symmetric positive semi-definite cov (eigen-decomposition, so a
    zero intensity is fine)."""
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


class WindField:
    """The wind one vehicle meets, step by step: ``at_step(k)`` for k = 0, 1, 2, ... in order
    (map ENU) [m/s]. Seeded with (seed, vehicle): the same seed gives the same wind."""

    def __init__(self, params: WindParams, dt: float, seed: int = 0, vehicle: int = 0) -> None:
        self.params, self.dt = params, dt
        steady = np.asarray(params.steady, dtype=float)
        chi = math.atan2(steady[1], steady[0]) if np.any(steady[:2]) else 0.0
        # columns: the u, v, w turbulence axes in map ENU
        self.axes = np.array([[math.cos(chi), -math.sin(chi), 0.0],
                              [math.sin(chi), math.cos(chi), 0.0],
                              [0.0, 0.0, 1.0]])
        self.turbulence = (DrydenTurbulence(params.sigma, params.length, params.airspeed, dt,
                                            np.random.default_rng((seed, vehicle, SEED_STREAM)))
                           if any(params.sigma) else None)
        self.step = 0

    def at_step(self, k: int) -> np.ndarray:
        """The wind during step k, [k dt, (k + 1) dt) (map ENU) [m/s]; k must be the step after
        the previous call's (or the same again)."""
        if k not in (self.step, self.step + 1):
            raise ValueError(f'wind asked for step {k} after step {self.step}')
        if self.turbulence is not None and k == self.step + 1:
            self.turbulence.step()
        self.step = k
        t = k * self.dt
        wind = np.asarray(self.params.steady, dtype=float).copy()
        if self.turbulence is not None:
            wind += self.axes @ self.turbulence.value
        for gust in self.params.gusts:
            wind += gust.at(t)
        return wind
