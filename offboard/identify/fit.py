"""Least-squares fits of a quadrotor's actuation from logged signals (pure numpy, no I/O).

Rate axis (roll, pitch or yaw), on a uniform grid of step h:

    w'(t) = a m(t) - b w(t) + c,     tau m'(t) = u(t - d) - m(t)

u: the autopilot's normalised torque setpoint (PX4 vehicle_torque_setpoint, [-1, 1]); w: the
measured body rate, rad/s; a: the torque authority over inertia, rad/s^2 per unit of u; b:
angular damping, 1/s (SIH_KDW / I); c: a bias, rad/s^2; tau: the motor time constant, s; d: the
dead time from command to rotor, s. When the measured rate went through a known filter F
(PX4's gyro low-pass), the model's torque passes through the same F before the fit: the model is
linear, so F w' = a F m - b F w + c, and the filter's lag is not read as motor lag (on the light
SIH quad, fitted as a dead time it took 2-5 ms out of the 28 ms lag). d may be slightly negative:
a command that acts before its log timestamp (SIH steps its motors before it integrates).
For given (tau, d) the model is linear in (a, b, c): ordinary least squares, or, with an
instrument (the rate setpoint), two-stage least squares: in closed loop the torque depends on
the measured rate's noise, which biases ordinary least squares; the setpoint's lags (0-0.6 s)
span what the torque does because of the command and not of the noise, and (a, b, c) are fitted
in that span. The grid search then minimises the residual projected onto the instruments.
(tau, d) are found on a grid (2 ms in d, 2.5 ms in tau) by the smallest residual, then refined by
a parabola through the neighbours. w' is the central difference of w; both sides are smoothed
by the same zero-phase Gaussian (sigma `smooth`), which a linear model commutes with, so the
smoothing removes gyro noise without biasing a.

Collective thrust (body z, specific force f_z m/s^2 from the accelerometer, < 0 in hover):

    -f_z(t) = (F/m) sum_i [(1 - k) s_i + k s_i^2] + (D/m) v_z(t)

s_i: rotor i's lagged command (the motor signal, in [0, 1], through the same tau and d); F: the
rotor's maximum thrust, N; k: the curvature of PX4's thrust model (THR_MDL_FAC: relative thrust
= k s^2 + (1 - k) s); D: linear drag along body z, N s/m; v_z: body-z velocity, m/s. Linear in
beta = ((F/m)(1 - k), (F/m) k, D/m). The hover thrust (PX4's normalised collective that holds
m g) is g / (4 F/m) for a thrust model PX4 linearises with k.

Uncertainty: the residuals are coloured (the closed loop and the filters), so the formula
standard errors of OLS are too small. Every number carries a delete-one-block jackknife
standard error over `blocks` contiguous blocks of the window (the grid search is repeated per
block, cheaply: each block's normal-equation sums are kept and subtracted).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

G = 9.81  # m/s^2, the project's g (offboard.airframe)
AXES = ("roll", "pitch", "yaw")


class NotExcited(ValueError):
    """The window does not carry the excitation a fit needs; the message is one line naming
    what is missing."""


@dataclass(frozen=True)
class Estimate:
    """value and its standard error (jackknife), in the quantity's unit."""

    value: float
    sigma: float

    def rel(self) -> float:
        """sigma / |value| (inf for value 0)."""
        return self.sigma / abs(self.value) if self.value else math.inf

    def __format__(self, spec: str) -> str:
        return f"{format(self.value, spec)} +- {format(self.sigma, spec)}"


@dataclass(frozen=True)
class AxisFit:
    """One rate axis: authority a rad/s^2 per unit normalised torque, damping b 1/s, motor
    time constant tau s, delay d s, r2 of the smoothed w' fit, peak rate excitation rad/s,
    samples used."""

    axis: str
    authority: Estimate
    damping: Estimate
    tau: Estimate
    delay: Estimate
    r2: float
    peak_rate: float
    samples: int


@dataclass(frozen=True)
class ThrustFit:
    """Collective thrust: thrust_to_mass F/m per rotor, m/s^2 at full command; curvature k
    (THR_MDL_FAC); drag D/m 1/s; hover thrust (normalised); r2; collective spread (std of the
    mean rotor command)."""

    thrust_to_mass: Estimate
    curvature: Estimate
    drag: Estimate
    hover: Estimate
    r2: float
    spread: float
    samples: int


def gaussian_smooth(x: np.ndarray, sigma: float, h: float) -> np.ndarray:
    """Zero-phase Gaussian smoothing of x (sampled every h s) with standard deviation sigma s;
    edges are renormalised."""
    if sigma <= 0:
        return x.copy()
    n = int(math.ceil(3 * sigma / h))
    k = np.exp(-0.5 * (np.arange(-n, n + 1) * h / sigma) ** 2)
    num = np.convolve(x, k, mode="same")
    den = np.convolve(np.ones_like(x), k, mode="same")
    return num / den


def butterworth2(x: np.ndarray, cutoff: float, h: float) -> np.ndarray:
    """x through a second-order Butterworth low-pass of cutoff Hz, sampled every h s (bilinear
    transform with the cutoff prewarped, the form PX4's gyro filter takes; started at rest on
    x[0]). Its low-frequency group delay is sqrt(2) / (2 pi cutoff): 5.6 ms at 40 Hz."""
    k = math.tan(math.pi * cutoff * h)
    den = 1.0 + math.sqrt(2.0) * k + k * k
    b0 = k * k / den
    a1, a2 = 2.0 * (k * k - 1.0) / den, (1.0 - math.sqrt(2.0) * k + k * k) / den
    out = np.empty_like(x)
    x1 = x2 = y1 = y2 = float(x[0])
    for i, v in enumerate(x.tolist()):
        y = b0 * (v + 2.0 * x1 + x2) - a1 * y1 - a2 * y2
        x2, x1, y2, y1 = x1, v, y1, y
        out[i] = y
    return out


def butterworth2_delay(cutoff: float) -> float:
    """s: the low-frequency group delay of butterworth2 at cutoff Hz."""
    return math.sqrt(2.0) / (2.0 * math.pi * cutoff)


def first_order_lag(u: np.ndarray, tau: float, h: float) -> np.ndarray:
    """tau m' = u - m on a grid of step h (exact for u held over each step), m(0) = u(0)."""
    if tau <= 0:
        return u.copy()
    alpha = math.exp(-h / tau)
    out = np.empty_like(u)
    m = float(u[0])
    beta = 1.0 - alpha
    for i, v in enumerate(u.tolist()):
        m = alpha * m + beta * v
        out[i] = m
    return out


def _shift(x: np.ndarray, n: int) -> np.ndarray:
    """x delayed by n samples (the first n repeat x[0]); n < 0 advances it (the last repeat
    x[-1])."""
    if n == 0:
        return x
    if n < 0:
        return np.concatenate([x[-n:], np.full(-n, x[-1])])
    return np.concatenate([np.full(n, x[0]), x[:-n]])


def _block_sums(X: np.ndarray, y: np.ndarray, blocks: int) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
    """Per block: X^T X (K, p, p), X^T y (K, p), y^T y (K,)."""
    n = (len(y) // blocks) * blocks
    Xb = X[:n].reshape(blocks, -1, X.shape[1])
    yb = y[:n].reshape(blocks, -1)
    return (np.einsum("kni,knj->kij", Xb, Xb), np.einsum("kni,kn->ki", Xb, yb),
            np.einsum("kn,kn->k", yb, yb))


def _solve(XtX: np.ndarray, Xty: np.ndarray, yty: float) -> tuple[np.ndarray, float]:
    beta = np.linalg.solve(XtX, Xty)
    return beta, float(yty - Xty @ beta)


def _parabola_min(x: np.ndarray, s: np.ndarray, i: int) -> float:
    """The abscissa of the minimum of a parabola through (x, s) at i-1, i, i+1 (x[i] at an
    edge)."""
    if i <= 0 or i >= len(x) - 1:
        return float(x[i])
    s0, s1, s2 = s[i - 1], s[i], s[i + 1]
    den = s0 - 2 * s1 + s2
    if den <= 0:
        return float(x[i])
    return float(x[i] + 0.5 * (x[1] - x[0]) * (s0 - s2) / den)


def _jackknife(full: float, loo: np.ndarray) -> Estimate:
    k = len(loo)
    return Estimate(float(full), float(math.sqrt((k - 1) / k * np.sum((loo - loo.mean()) ** 2))))


def _solve_iv(W: np.ndarray, ZX: np.ndarray, Zy: np.ndarray) -> tuple[np.ndarray, float]:
    """Two-stage least squares from W = (Z'Z)^-1 and the instrument sums Z'X, Z'y: beta and
    the residual projected on the instruments (the criterion the grid search minimises)."""
    WX, Wy = W @ ZX, W @ Zy
    beta = np.linalg.solve(ZX.T @ WX, ZX.T @ Wy)
    return beta, float(Zy @ Wy - (ZX.T @ Wy) @ beta)


def fit_rate_axis(axis: str, h: float, u: np.ndarray, w: np.ndarray, *,
                  min_rate: float = 0.5, smooth: float = 0.008, blocks: int = 8,
                  taus: np.ndarray | None = None, max_delay: float = 0.04,
                  min_delay: float = 0.0, delay: float | None = None,
                  measured: Callable[[np.ndarray], np.ndarray] | None = None,
                  instrument: np.ndarray | None = None, instrument_span: float = 0.6
                  ) -> AxisFit:
    """Fit the rate-axis model (module docstring) to u (normalised torque setpoint) and w (body
    rate rad/s), both on one uniform grid of step h s. Delays from min_delay to max_delay s are
    searched; delay: s, fixed (to the nearest grid step) instead, e.g. the axes' common delay.
    measured: the filter w went through (grid in, grid out), applied to the model's torque.
    instrument: the rate setpoint on the same grid; then (a, b, c) are two-stage least squares
    on its lags over instrument_span s (module docstring). Raises NotExcited when the rate never
    leaves min_rate rad/s of its median or the torque setpoint does not move."""
    w = np.asarray(w, float)
    u = np.asarray(u, float)
    peak = float(np.percentile(np.abs(w - np.median(w)), 99.5))
    if peak < min_rate:
        raise NotExcited(f"{axis}: no rate excitation above {min_rate:g} rad/s in the window "
                         f"(99.5th percentile {peak:.2f} rad/s): fly the identification mission")
    if float(np.std(u)) < 1e-3:
        raise NotExcited(f"{axis}: the torque setpoint does not move in the window")
    wd = np.gradient(w, h)
    y = gaussian_smooth(wd, smooth, h)
    ws = gaussian_smooth(w, smooth, h)
    one = np.ones_like(w)
    taus = np.arange(0.0, 0.2001, 0.0025) if taus is None else taus
    delays = np.arange(int(round(min_delay / h)), int(round(max_delay / h)) + 1)
    trim = int(np.max(np.abs(delays))) + 5
    if delay is not None:
        delays = np.array([int(round(delay / h))])  # the first samples have no delayed input
    if instrument is None:
        sl = slice(trim, len(y) - trim)
        Z = None
    else:
        # the setpoint's lags every 4 grid steps, and a constant: what the closed loop's
        # noise cannot reach
        rs = gaussian_smooth(np.asarray(instrument, float), smooth, h)
        lags = range(0, int(round(instrument_span / h)) + 1, 4)
        sl = slice(max(trim, lags[-1] + 5), len(y) - trim)
        Z = np.column_stack([_shift(rs, n) for n in lags] + [one])[sl]
    nb = (len(y[sl]) // blocks) * blocks
    yy = y[sl]
    fixed = np.column_stack([-ws, one])[sl]
    if Z is not None:
        Zb = Z[:nb].reshape(blocks, -1, Z.shape[1])
        ZZ = np.einsum("bni,bnj->bij", Zb, Zb)
        Winv = {k: np.linalg.inv(ZZ.sum(0) - (0 if k is None else ZZ[k]))
                for k in [None, *range(blocks)]}
        Zf = np.einsum("bni,bnj->bij", Zb, fixed[:nb].reshape(blocks, -1, 2))
        Zy = np.einsum("bni,bn->bi", Zb, yy[:nb].reshape(blocks, -1))
    sums: dict[tuple[int, int], tuple[np.ndarray, ...]] = {}

    def rotor_term(tau: float) -> np.ndarray:
        """The model's torque through the motor lag tau, the measurement's filter and the
        smoothing: the regressor of a, before its delay."""
        m = first_order_lag(u, tau, h)
        return gaussian_smooth(m if measured is None else measured(m), smooth, h)

    def solve(i: int, j: int, k: int | None = None) -> tuple[np.ndarray, float]:
        """(a, b, c) and the criterion at grid point (i, j), block k left out (None: none)."""
        parts = [x.sum(0) - (0 if k is None else x[k]) for x in sums[i, j]]
        return _solve(*parts) if Z is None else _solve_iv(Winv[k], *parts)

    sse = np.full((len(taus), len(delays)), np.inf)
    sse_b = np.full((blocks, len(taus), len(delays)), np.inf)
    for i, tau in enumerate(taus):
        m = rotor_term(float(tau))
        if Z is not None:
            M = np.column_stack([_shift(m, int(n))[sl][:nb] for n in delays])
            Zm = np.einsum("bni,bnj->bij", Zb, M.reshape(blocks, -1, len(delays)))
        for j, n in enumerate(delays):
            if Z is None:
                X = np.column_stack([_shift(m, int(n))[sl], fixed])
                sums[i, j] = _block_sums(X, yy, blocks)
            else:
                sums[i, j] = (np.concatenate([Zm[:, :, j:j + 1], Zf], axis=2), Zy)
            _, sse[i, j] = solve(i, j)
            for k in range(blocks):
                _, sse_b[k, i, j] = solve(i, j, k)

    def best(s: np.ndarray, k: int | None = None) -> tuple[float, float, np.ndarray]:
        i, j = np.unravel_index(int(np.argmin(s)), s.shape)
        tau = _parabola_min(taus, s[:, j], i)
        d = _parabola_min(delays * h, s[i, :], j)
        beta, _ = solve(int(i), int(j), k)
        return tau, d, beta

    i, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
    tau, d, beta = best(sse)
    loo = [best(sse_b[k], k) for k in range(blocks)]
    loo_tau = np.array([v[0] for v in loo])
    loo_d = np.array([v[1] for v in loo])
    loo_beta = np.array([v[2] for v in loo])
    # r2 of the plain residual at the estimate (for 2SLS too: how much of w' the model explains)
    X = np.column_stack([_shift(rotor_term(float(taus[i])), int(delays[j]))[sl], fixed])
    b_ij, _ = solve(int(i), int(j))
    r2 = 1.0 - float(np.sum((yy - X @ b_ij) ** 2)) / float(np.sum((yy - yy.mean()) ** 2))
    d_est = _jackknife(d, loo_d)
    if len(delays) > 1:
        # the delay is resolved to about half a grid step, whatever the jackknife says; and
        # one on the edge of the search only says "here or beyond": its jackknife is 0 (every
        # block hits the same edge), so it gets the search range as its error and no weight
        # in the axes' common delay (it had pulled the light SIH quad's delay to 0 and its
        # roll authority 12 % high)
        edge = j in (0, len(delays) - 1)
        span = float(delays[-1] - delays[0]) * h
        d_est = Estimate(d_est.value, span if edge else max(d_est.sigma, 0.5 * h))
    return AxisFit(axis, _jackknife(beta[0], loo_beta[:, 0]), _jackknife(beta[1], loo_beta[:, 1]),
                   _jackknife(tau, loo_tau), d_est, r2, peak, len(yy))


def fit_axes(h: float, torque: np.ndarray, rates: np.ndarray, smooth: float = 0.008,
             min_delay: float = 0.0, measured: Callable[[np.ndarray], np.ndarray] | None = None,
             setpoints: np.ndarray | None = None
             ) -> tuple[dict[str, AxisFit], dict[str, str]]:
    """Fit roll, pitch, yaw (torque (N, 3) normalised, rates (N, 3) rad/s on one grid of step h
    s; min_delay and measured as fit_rate_axis; setpoints (N, 3) rad/s, the rate setpoints, as
    each axis's instrument) in two passes: each axis alone, then each again
    with the axes' common delay (1/sigma^2 weighted) held fixed. The rotors and the gyro are one
    chain, so the delay is one number; alone, a noisy axis trades delay for motor lag (default
    SIH: roll 40 ms + 4.5 ms, yaw 48 ms + 2.9 ms, true 50 ms), and the common delay pins the
    split. Returns (fits, refusals)."""
    fits: dict[str, AxisFit] = {}
    refused: dict[str, str] = {}
    iv = [None] * 3 if setpoints is None else [setpoints[:, i] for i in range(3)]
    for i, ax in enumerate(AXES):
        try:
            fits[ax] = fit_rate_axis(ax, h, torque[:, i], rates[:, i], smooth=smooth,
                                     min_delay=min_delay, measured=measured,
                                     instrument=iv[i])
        except NotExcited as e:
            refused[ax] = str(e)
    if len(fits) < 2:
        return fits, refused
    w = np.array([1.0 / max(f.delay.sigma, 1e-4) ** 2 for f in fits.values()])
    d = float(np.sum(w * [f.delay.value for f in fits.values()]) / np.sum(w))
    for i, ax in enumerate(AXES):
        if ax in fits:
            f = fit_rate_axis(ax, h, torque[:, i], rates[:, i], smooth=smooth, delay=d,
                              measured=measured, instrument=iv[i])
            fits[ax] = AxisFit(ax, f.authority, f.damping, f.tau, fits[ax].delay, f.r2,
                               f.peak_rate, f.samples)
    return fits, refused


def fit_thrust(h: float, motors: np.ndarray, fz: np.ndarray, vz: np.ndarray, tau: float,
               delay: float, *, min_spread: float = 0.02, smooth: float = 0.02,
               blocks: int = 8) -> ThrustFit:
    """Fit the thrust model (module docstring). motors (N, 4): rotor signals in [0, 1]; fz (N,):
    body-z specific force m/s^2 (accelerometer, about -g in hover); vz (N,): body-z velocity
    m/s; all on one grid of step h s; tau, delay s from the rate fits. Raises NotExcited when
    the mean rotor command barely moves (its std below min_spread)."""
    motors = np.asarray(motors, float)
    spread = float(np.std(motors.mean(axis=1)))
    if spread < min_spread:
        raise NotExcited(f"thrust: no thrust excitation in the window (collective std "
                         f"{spread:.3f} < {min_spread:g}): fly the identification mission's "
                         f"thrust steps")
    n = int(round(delay / h))
    lagged = np.column_stack([_shift(first_order_lag(motors[:, i], tau, h), n)
                              for i in range(motors.shape[1])])
    x1 = gaussian_smooth(lagged.sum(axis=1), smooth, h)
    x2 = gaussian_smooth((lagged ** 2).sum(axis=1), smooth, h)
    y = gaussian_smooth(-np.asarray(fz, float), smooth, h)
    v = gaussian_smooth(np.asarray(vz, float), smooth, h)
    sl = slice(abs(n) + 5, len(y) - abs(n) - 5)
    X = np.column_stack([x1, x2, v])[sl]
    A, b, c = _block_sums(X, y[sl], blocks)

    def derived(beta: np.ndarray) -> np.ndarray:
        fm = beta[0] + beta[1]
        return np.array([fm, beta[1] / fm, beta[2], G / (4.0 * fm)])

    beta, sse = _solve(A.sum(0), b.sum(0), c.sum())
    full = derived(beta)
    loo = np.array([derived(_solve(A.sum(0) - A[k], b.sum(0) - b[k], c.sum() - c[k])[0])
                    for k in range(blocks)])
    yy = y[sl]
    r2 = 1.0 - sse / float(np.sum((yy - yy.mean()) ** 2))
    est = [_jackknife(full[i], loo[:, i]) for i in range(4)]
    return ThrustFit(est[0], est[1], est[2], est[3], r2, spread, len(yy))
