"""`offboard gains design --airframe NAME`: EHGO-RLS-DI gains from an airframe's limits, by the
rule behind config/gains/px4_sih.yaml (its header is the hand derivation) turned into code.

Inputs, all from the airframe file: thrust to weight T/W = 4 F / (m g); motor lag tau s; the
measured delay d s (offboard identify; 0 when not measured); the PX4 rate loop's defaults
(MC_*RATE_P/D/K, MC_YAW_TQ_CUTOFF: config/sim/px4_params.yaml) for the lookahead and the yaw
torque filter lag tau_y = 1 / (2 pi MC_YAW_TQ_CUTOFF). The latencies below (20 ms, 10 ms) are
px4_sih's calibration on PX4's SIH quad, whose own dead time is already in them: `offboard
identify` measures 4.0 +- 0.7 ms there (DELAY_REF), so only a measured delay beyond it counts,
d+ = max(0, d - DELAY_REF). Margins are offboard.lookahead's
gain_margin_db of L(s) = (k2 s + k1) e^(-s T) / (s^2 prod(1 + tau_i s)).

1. Tilt (px4_sih 4): max_tilt = min(PX4's MPC_TILTMAX_AIR 45 deg, acos(1 / (0.8 T/W))): at the
   limit, 80 % of full thrust still holds altitude (20 % kept for attitude and climb).
2. Roll/pitch (px4_sih 5): the paper's (10), s^2 + 22.2 s + 61.7, time-scaled by lam (k1 lam^2,
   k2 lam) with lam the largest multiple of 0.05 <= 1 that keeps >= 6 dB of gain margin through
   the motor lag at T = 20 ms + d+ (the rates lookahead's own rule and latency). Never faster
   than the paper's (lam <= 1): px4_sih's (s + 8)^2 tracked 1-2 % better and lost its delay
   tolerance (diverged at 32 ms offline; +111 % under a lossy link on PX4 SITL).
3. Yaw (px4_sih 3): (s + p)^2 with p the largest multiple of 0.5 rad/s that keeps >= 12 dB of
   gain margin through (tau, tau_y) at T = 10 ms + d+.
4. Translational (px4_sih 4): (s + 2 s_i)(s + 4 s_i) per axis, s_i = min(lam, sqrt(a_i / a0_i))
   with a_i the acceleration the vehicle can give on that axis: x, y g tan(max_tilt) (sideways at
   the tilt limit), z g (0.8 T/W - 1) (upward with 20 % in reserve); a0_i the same for PX4's SIH
   quad (9.81 and 6.19 m/s^2), whose (s + 2)(s + 4) was chosen by hand (sweeps and flights):
   bandwidth ~ sqrt(acceleration) for errors of the same size, never faster than the attitude
   loop allows (lam).
5. Observers (px4_sih 1): translational (s + 2 p_fast)^3, twice the fastest translational pole;
   rotational (s + 10 q)(s + q), q = min(5, 0.25 / tau): the disturbance estimate a quarter of
   the motor bandwidth, the rate estimate ten times faster, and never faster than px4_sih's
   5 1/s: the latency is a lag it cannot model either, and offline (`offboard.simulate`,
   Scenario(delay_periods=8), 32 ms) the light SIH quad's design flew the smooth mission to
   0.253 with q = 5 and diverged with 0.25 / 29 ms = 8.6 1/s (px4_sih's gains there: 0.296).
6. rate_lookahead (px4_sih 2): offboard.lookahead.fit_lookahead with PX4's default rate gains on
   this airframe, 6 dB at 20 ms + d+ (`offboard fly` refits it from the vehicle's own gains).
Everything else (eps1-3, P0, the DI form, saturation) is px4_sih's, i.e. the paper's.
On px4_sih's own airframe this gives exactly config/gains/px4_sih.yaml (tests/unit/
test_gains_design.py checks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard.airframe import Airframe, load_airframe
from offboard.lookahead import fit_lookahead, gain_margin_db

EPS1 = 0.18  # paper_hw's eps1 and eps3 (the files extend paper_hw)
EPS3 = 0.0012
PAPER_RP = (61.73, 22.22)  # (10) with k1 = 2, k2 = 4, eps1 = 0.18: k1/eps1^2, k2/eps1
TILT_MAX = 0.785  # rad, PX4's MPC_TILTMAX_AIR default (45 deg)
RESERVE = 0.8  # share of full thrust the tilt and climb limits may use
RP_MARGIN_DB, RP_LATENCY = 6.0, 0.02
YAW_MARGIN_DB, YAW_LATENCY = 12.0, 0.01
DELAY_REF = 0.004  # s, the delay offboard identify measures on PX4's default SIH quad
OBS_SIGMA = 0.25  # sigma pole q = min(OBS_SIGMA_MAX, OBS_SIGMA / tau)
OBS_SIGMA_MAX = 5.0  # 1/s, px4_sih's
PX4_RATE_DEFAULTS = {"MC_ROLLRATE_P": 0.15, "MC_ROLLRATE_D": 0.003, "MC_ROLLRATE_K": 1.0,
                     "MC_PITCHRATE_P": 0.15, "MC_PITCHRATE_D": 0.003, "MC_PITCHRATE_K": 1.0,
                     "MC_YAWRATE_P": 0.2, "MC_YAWRATE_D": 0.0, "MC_YAWRATE_K": 1.0,
                     "MC_YAW_TQ_CUTOFF": 2.0}  # PX4 main's defaults (config/sim/px4_params.yaml)


def _accel(tw: float, tilt: float, g: float) -> tuple[float, float]:
    """(sideways at the tilt limit, upward with RESERVE of full thrust) m/s^2."""
    return g * math.tan(tilt), g * (RESERVE * tw - 1.0)


@dataclass(frozen=True)
class Design:
    """The designed numbers (SI) and the lines of the header that derive them."""

    name: str
    max_tilt: float
    lam: float
    yaw_pole: float
    s_t: tuple[float, float, float]
    obs_t: float
    obs_q: float
    t_r: tuple[float, float, float]
    lines: list[str]

    def yaml(self, airframe_name: str) -> str:
        e1, e3 = EPS1, EPS3
        k1r, k2r = 2.0 * self.lam ** 2, 4.0 * self.lam
        p = self.yaw_pole
        k1 = ", ".join(f"{8 * v * v:.6g}" for v in self.s_t)
        k2 = ", ".join(f"{6 * v:.6g}" for v in self.s_t)
        polys = ", ".join(f"(s + {2 * v:.4g})(s + {4 * v:.4g})" for v in self.s_t[1:])
        o = self.obs_t
        q = self.obs_q
        head = "\n".join(f"# {x}" if x else "#" for x in self.lines)
        return f"""{head}
extends: paper_hw
name: {self.name}
source: "offboard gains design --airframe {airframe_name} (rule and numbers above)"
observer:
  order: {{translational: 3, rotational: 2}}
  output: {{translational: position, rotational: velocity}}
  translational: [{3 * o * e3:.6g}, {3 * o * o * e3 ** 2:.6g}, {o ** 3 * e3 ** 3:.6g}]  \
# (s + {o:g})^3, eps3 {e3:g}
  rotational: [{11 * q * e3:.6g}, {10 * q * q * e3 ** 2:.6g}]   # (s + {10 * q:.4g})(s + {q:.4g})
translational:
  k1: [{k1}]   # x, y / z: {polys}, 1/s^2
  k2: [{k2}]   # 1/s
  max_tilt: {self.max_tilt:.4g}
rotational:
  k1: {k1r:.6g}                 # paper's (10) time-scaled by {self.lam:g}
  k2: {k2r:.6g}
  yaw: {{k1: {p * p * e1 ** 2:.6g}, k2: {2 * p * e1:.6g}}}   # (s + {p:g})^2
rate_lookahead: [{self.t_r[0]:.4g}, {self.t_r[1]:.4g}, {self.t_r[2]:.4g}]
saturation:
  torque: airframe
"""


def _margin(k1: float, k2: float, lags, latency: float) -> float:
    """gain_margin_db, -inf where no gain is stable (the phase never rises above -180 deg)."""
    try:
        return gain_margin_db(k1, k2, lags, latency)
    except ValueError:
        return -math.inf


def _largest(step: float, top: float, ok) -> float:
    """The largest multiple of step in (0, top] for which ok(v); step if none."""
    n = int(round(top / step))
    for i in range(n, 0, -1):
        if ok(i * step):
            return i * step
    return step


def design(af: Airframe, name: str) -> Design:
    """Gains for airframe af by the module's rule."""
    g = float(af.g)
    tw = af.max_total_thrust / (af.mass * g)
    tau, d = float(af.motor_time_constant), max(0.0, float(af.delay) - DELAY_REF)
    tau_y = 1.0 / (2.0 * math.pi * PX4_RATE_DEFAULTS["MC_YAW_TQ_CUTOFF"])
    tilt_thrust = math.acos(min(1.0, 1.0 / (RESERVE * tw)))
    max_tilt = min(TILT_MAX, tilt_thrust)
    k1, k2 = PAPER_RP
    lam = _largest(0.05, 1.0, lambda v: _margin(k1 * v * v, k2 * v, [tau],
                                                       RP_LATENCY + d) >= RP_MARGIN_DB)
    rp_db = _margin(k1 * lam ** 2, k2 * lam, [tau], RP_LATENCY + d)
    p = _largest(0.5, 20.0, lambda v: _margin(v * v, 2 * v, [tau, tau_y],
                                                     YAW_LATENCY + d) >= YAW_MARGIN_DB)
    yaw_db = _margin(p * p, 2 * p, [tau, tau_y], YAW_LATENCY + d)
    a = _accel(tw, max_tilt, g)
    sih = load_airframe("px4_sih")
    a0 = _accel(sih.max_total_thrust / (sih.mass * sih.g), TILT_MAX, sih.g)
    s_xy, s_z = (min(lam, math.floor(100 * math.sqrt(max(v, 0.0) / v0)) / 100)
                 for v, v0 in zip(a, a0, strict=True))
    s_t = (s_xy, s_xy, s_z)
    obs_t = 2 * 4 * max(s_t)
    obs_q = min(OBS_SIGMA_MAX, OBS_SIGMA / tau) if tau > 0 else OBS_SIGMA_MAX
    att = [(k1 * lam ** 2, k2 * lam)] * 2 + [(p * p, 2 * p)]
    fit = fit_lookahead(PX4_RATE_DEFAULTS, af, att, RP_LATENCY + d, RP_MARGIN_DB)
    t_r = tuple(round(v, 3) for v in fit.t_r)
    lines = [
        f"Designed by `offboard gains design --airframe {af.name}` (rule: offboard/"
        "gains_design.py, the derivation of config/gains/px4_sih.yaml as code).",
        f"Airframe: m {af.mass:g} kg, 4 F = {af.max_total_thrust:.4g} N: T/W {tw:.3f}; motor lag "
        f"{tau:.4g} s; measured delay {af.delay:.4g} s, {1e3 * d:.1f} ms beyond SIH's "
        f"{1e3 * DELAY_REF:g} ms; yaw torque filter {tau_y:.4f} s (2 Hz).",
        f"1. max_tilt = min(45 deg, acos(1 / (0.8 T/W)) = {math.degrees(tilt_thrust):.1f} deg)"
        f" = {math.degrees(max_tilt):.1f} deg",
        f"2. roll/pitch: paper's (10) x lam = {lam:g}: gain margin {rp_db:.1f} dB (>= 6) "
        f"through {tau:.4g} s at {1e3 * (RP_LATENCY + d):.1f} ms",
        f"3. yaw: (s + {p:g})^2: gain margin {yaw_db:.1f} dB (>= 12) through ({tau:.4g}, "
        f"{tau_y:.4f}) s at {1e3 * (YAW_LATENCY + d):.1f} ms",
        f"4. x, y: a = g tan(tilt) = {a[0]:.3f} m/s^2 (PX4 SIH quad {a0[0]:.3f}), s = "
        f"min(lam, sqrt(a / a0)) = {s_xy:g}: (s + {2 * s_xy:.4g})(s + {4 * s_xy:.4g}); z: a = "
        f"g (0.8 T/W - 1) = {a[1]:.3f} ({a0[1]:.3f}), s = {s_z:g}: (s + {2 * s_z:.4g})"
        f"(s + {4 * s_z:.4g})",
        f"5. observers: (s + {obs_t:.4g})^3 translational; (s + {10 * obs_q:.4g})"
        f"(s + {obs_q:.4g}) rotational (q = min(5, 0.25 / tau))",
        f"6. rate_lookahead from PX4's default rate gains: {fit.describe()}",
    ]
    return Design(name, max_tilt, lam, p, s_t, obs_t, obs_q, t_r, lines)  # type: ignore[arg-type]
