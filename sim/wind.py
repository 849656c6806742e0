"""Mean wind plus Dryden turbulence (MIL-F-8785C, low-altitude model), seedable.

Model (MIL-F-8785C, section 3.7, low altitude h < 1000 ft; formulas in feet, converted here):
  turbulence intensity   sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
  scale lengths          L_w = h,             L_u = L_v = h / (0.177 + 0.000823 h)^1.2
  spectra (Dryden)       H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u/V) s)
                         H_v(s) = sigma_v sqrt(L_v/(pi V)) (1 + sqrt(3) L_v/V s) / (1 + L_v/V s)^2
                         H_w(s) likewise with sigma_w, L_w
where W20 is the mean wind speed at 20 ft (6.1 m) and h the altitude above ground.

Decisions (the spec is written for a fixed-wing aircraft flying through frozen turbulence):
- V, the speed at which the turbulence field is carried past the vehicle, is the mean wind speed
  (a hovering quadrotor sees the field advected by the wind), floored at `min_airspeed` = 1 m/s.
  The gust is therefore a function of time only, not of the vehicle's motion, so every controller
  flown with one seed meets exactly the same wind (what a fair comparison needs).
- h is a fixed reference altitude (default 5 m, the missions' hold height), clamped to >= 10 ft
  where the low-altitude formulas stop being meaningful.
- The mean wind speed given by the user is W20 and is used unchanged at every altitude (no
  logarithmic profile: the missions fly between 2 and 10 m).
- Axes: u along the mean wind (the direction it blows towards), v horizontal 90 deg to its right,
  w vertical (NED z, down positive). With no mean wind the u axis points north.
- Discretisation: each filter is turned into a state-space system and discretised exactly
  (matrix exponential for the transition, Van Loan's method for the white-noise covariance), with
  the output scaled by the exact stationary variance, so the sampled gust has exactly sigma and
  the Dryden autocorrelation at the sample instants, whatever the sample period. Samples are
  taken every `sample_dt` (10 ms, far above the gust bandwidth V/L ~ 1 rad/s) and interpolated
  linearly, so the wind at time t does not depend on how the caller steps time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cholesky, expm, solve_continuous_lyapunov

FT = 0.3048  # m per ft


@dataclass(frozen=True)
class DrydenParams:
    """Intensities sigma (m/s) and scale lengths L (m) for the (u, v, w) gust components."""

    sigma: tuple[float, float, float]
    length: tuple[float, float, float]
    airspeed: float  # V, m/s


def dryden_params(w20: float, altitude: float = 5.0, min_airspeed: float = 1.0) -> DrydenParams:
    """MIL-F-8785C low-altitude intensities and scale lengths. w20 m/s, altitude m."""
    h = max(altitude / FT, 10.0)  # ft
    sigma_w = 0.1 * w20
    k = 0.177 + 0.000823 * h
    sigma_uv = sigma_w / k**0.4
    l_uv = h / k**1.2 * FT
    l_w = h * FT
    return DrydenParams((sigma_uv, sigma_uv, sigma_w), (l_uv, l_uv, l_w), max(w20, min_airspeed))


def _state_space(order: int, length: float, v: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unscaled shaping filter (A, B, C): order 1 is 1/(1+Ts), order 2 is
    (1+sqrt(3) T s)/(1+Ts)^2, with T = L / V."""
    T = length / v
    if order == 1:
        return np.array([[-1.0 / T]]), np.array([[1.0 / T]]), np.array([[1.0]])
    # (1 + a s) / (T^2 s^2 + 2 T s + 1) in controllable canonical form
    a = math.sqrt(3.0) * T
    A = np.array([[0.0, 1.0], [-1.0 / T**2, -2.0 / T]])
    B = np.array([[0.0], [1.0 / T**2]])
    C = np.array([[1.0, a]])
    return A, B, C


def _discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order discretisation of dx = A x dt + B dW: returns (Ad, chol(Qd))."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    Qd = 0.5 * (Qd + Qd.T) + 1e-300 * np.eye(n)
    return Ad, cholesky(Qd, lower=True)


class _Filter:
    """One gust component: a discretised shaping filter with output std exactly sigma."""

    def __init__(self, order: int, sigma: float, length: float, v: float, dt: float,
                 rng: np.random.Generator) -> None:
        A, B, C = _state_space(order, length, v)
        P = solve_continuous_lyapunov(A, -B @ B.T)  # stationary state covariance
        var = float((C @ P @ C.T)[0, 0])
        self.C = C[0] * (sigma / math.sqrt(var)) if sigma > 0 else C[0] * 0.0
        self.Ad, self.L = _discretise(A, B, dt)
        self.rng = rng
        # start in the stationary distribution, so the statistics hold from t = 0
        self.x = cholesky(P + 1e-300 * np.eye(len(P)), lower=True) @ rng.standard_normal(len(P))

    def run(self, n: int) -> np.ndarray:
        """The next n output samples (one block of noise drawn at once: cheap per sample)."""
        noise = self.rng.standard_normal((n, len(self.x))) @ self.L.T
        Ad, C = self.Ad, self.C
        x = self.x
        out = np.empty(n)
        if len(x) == 1:
            a, x0, c = float(Ad[0, 0]), float(x[0]), float(C[0])
            w = noise[:, 0].tolist()
            for k in range(n):
                x0 = a * x0 + w[k]
                out[k] = c * x0
            self.x = np.array([x0])
        else:
            a00, a01, a10, a11 = (float(v) for v in Ad.reshape(4))
            c0, c1 = float(C[0]), float(C[1])
            x0, x1 = float(x[0]), float(x[1])
            w0, w1 = noise[:, 0].tolist(), noise[:, 1].tolist()
            for k in range(n):
                x0, x1 = a00 * x0 + a01 * x1 + w0[k], a10 * x0 + a11 * x1 + w1[k]
                out[k] = c0 * x0 + c1 * x1
            self.x = np.array([x0, x1])
        return out


class WindField:
    """Wind velocity in NED (m/s, the velocity of the air) as a function of time.

    mean_speed: W20, m/s. direction_deg: where the wind comes FROM, deg clockwise from north
    (the weather-report convention: a 270 deg wind blows towards the east). gusts: add Dryden
    turbulence. seed: the numpy Generator seed (same seed -> same wind). altitude: m, for the
    scale lengths. sample_dt: s between gust samples.
    """

    def __init__(self, mean_speed: float = 0.0, direction_deg: float = 0.0, gusts: bool = False,
                 seed: int = 0, altitude: float = 5.0, sample_dt: float = 0.01,
                 min_airspeed: float = 1.0) -> None:
        self.mean_speed = float(mean_speed)
        self.direction_deg = float(direction_deg)
        d = math.radians(direction_deg)
        towards = np.array([-math.cos(d), -math.sin(d), 0.0])
        self.mean = self.mean_speed * towards
        # gust axes: u along the wind, v 90 deg right of it (horizontal), w down
        u_axis = towards if self.mean_speed > 0 else np.array([1.0, 0.0, 0.0])
        v_axis = np.array([-u_axis[1], u_axis[0], 0.0])
        self._axes = np.column_stack([u_axis, v_axis, np.array([0.0, 0.0, 1.0])])
        self.gusts = bool(gusts) and self.mean_speed > 0
        self.params = dryden_params(self.mean_speed, altitude, min_airspeed)
        self.sample_dt = float(sample_dt)
        self._buf = np.zeros((0, 3))  # gust samples at k * sample_dt, NED m/s
        if self.gusts:
            rng = np.random.default_rng(seed)
            p = self.params
            self._filters = [
                _Filter(order, p.sigma[i], p.length[i], p.airspeed, self.sample_dt, rng)
                for i, order in enumerate((1, 2, 2))
            ]

    _BLOCK = 2048  # samples generated at a time (20 s at 10 ms)

    def _ensure(self, n: int) -> None:
        """Generate samples (in whole blocks, always in the same order) until there are n."""
        while len(self._buf) < n:
            comp = np.column_stack([f.run(self._BLOCK) for f in self._filters])
            self._buf = np.vstack([self._buf, comp @ self._axes.T])

    def gust(self, t: float) -> np.ndarray:
        """Turbulence component at time t (s >= 0), NED m/s (linear between samples)."""
        if not self.gusts:
            return np.zeros(3)
        k = max(t, 0.0) / self.sample_dt
        i = int(k)
        if i + 2 > len(self._buf):
            self._ensure(i + 2)
        a = k - i
        b = self._buf
        return (1.0 - a) * b[i] + a * b[i + 1]

    def __call__(self, t: float) -> np.ndarray:
        """Total wind velocity at time t, NED m/s."""
        if not self.gusts:
            return self.mean.copy()
        return self.mean + self.gust(t)

    def sample_grid(self, t_end: float) -> tuple[np.ndarray, np.ndarray]:
        """The raw gust samples from 0 to t_end: times (n,) s and gusts (n, 3) NED m/s."""
        n = int(math.floor(t_end / self.sample_dt)) + 1
        if not self.gusts:
            return np.arange(n) * self.sample_dt, np.zeros((n, 3))
        self._ensure(n)
        return np.arange(n) * self.sample_dt, self._buf[:n].copy()

