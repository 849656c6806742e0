"""Shadow mode: PX4 flies, one of our controllers computes beside it, and both are logged.

`offboard fly --shadow [CONTROLLER]`: the vehicle is flown by PX4's own position controller
(px4-native, position setpoints) while an EHGO controller (default EHGO-RLS-DI) is stepped on
the same measurement and reference every tracking cycle (offboard.app.runtime ControlLoop's
`shadow=` hook). Its commands are never sent; they are logged beside what PX4 applied, so a
user can check the controller, the airframe file and the gains on the vehicle before giving
the controller authority.

Why the shadow needs PX4's applied input. The EHGO (3)/(26) steps its observer with the input
it assumes was applied (u1, tau) and books everything else as disturbance sigma; the laws
(12), (8)-(9) then cancel sigma. A shadow whose own command is never applied books the
difference between its command and the vehicle's as sigma, and its next command adds the
difference again: an integrator with nothing to stop it (the shadow's thrust runs to its
limits within seconds of a steady position error, tests/unit/test_shadow.py). So each cycle
its observer is fed what the vehicle really got (EhgoController.update(..., applied=)):

  source MOTORS (AppliedSource 0): SERVO_OUTPUT_RAW, PX4's actuator_outputs (motor commands
      after its control allocator, saturation included), asked for at 250 Hz (PX4 SITL sends
      ~250 Hz; its onboard default is 10 Hz). PWM -> motor command u_i in [0, 1] over
      PX4_PWM_RANGE, rotor force f_i = rotor_max_thrust u_i (thrust linear in the command, as
      PX4 SIH and THR_MDL_FAC = 0), and (u1, tau) = Mixer.rotors_to_wrench(f) with the
      airframe's mixer (28), whose rotor order and signs are PX4's quad X (and SIH's).
      The motor command, not the lagged rotor thrust: the flying controller feeds its own
      command to the observer the same way (the motor lag is left to sigma in both).
  source SETPOINT (1): no fresh motor outputs. The collective from ATTITUDE_TARGET (PX4's
      thrust setpoint |thrust_body|, normalized, times 4 rotor_max_thrust: what PX4 asked
      its allocator for), the torque inferred from the gyro: tau = I w' + w x I w with w'
      the backward difference of the measured body rates over the cycle. That torque holds
      whatever moved the vehicle, disturbance torques included, so the shadow's sigma_Theta
      reads ~0 and its torque command carries no disturbance rejection: the honest reading
      is "the rotational law's feedback part". No ATTITUDE_TARGET either: NaN thrust fed
      would poison the observer, so:
  source OWN (2): nothing fresh from PX4: the shadow's own command (the flying assumption);
      its columns wind up and mean nothing beyond this cycle (logged as px4_src = 2).
PX4's side is logged as it comes: px4_thrust / px4_tau_* from the motors (NaN without
them), px4_thrust_sp, PX4's attitude setpoint (from the ATTITUDE_TARGET quaternion) and
PX4's body-rate setpoint (vehicle_rates_setpoint, from mc_att_control).
The shadow's rates setpoint is the one it would send with --output rates (the rate lookahead
fitted from the autopilot's MC_*RATE_* as for a flight, offboard.app.flight).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from offboard.airframe import Airframe
from offboard.allocation import Mixer, Normalizer
from offboard.rotation import euler_from_quat
from offboard.types import Measurement, Reference

#: the controllers a shadow can run: those whose observer takes the applied input
#: (EhgoController.update(..., applied=)); DOB-CSMC's observer and the PID's integrators would
#: wind up the same way and have no such input yet
SHADOW_CONTROLLERS = ("ehgo-rls-di", "ehgo-fl")
DEFAULT_SHADOW = "ehgo-rls-di"
#: PWM of a motor at command 0 and 1, us, where the autopilot has no PWM_MAIN_MINn / MAXn: PX4
#: SITL's pwm_out_sim (PWM_SIM_PWM_MIN/MAX_MAGIC, 900 = disarmed; it has only PWM_MAIN_FUNCn),
#: and PX4's defaults of PWM_MAIN_MINn / MAXn. DShot outputs (DSHOT_*) are not handled
PX4_PWM_RANGE = (1000.0, 2000.0)
#: PX4 output function of motor 1 (PWM_MAIN_FUNCn = 101..104 for motors 1..4)
MOTOR1_FUNCTION = 101
N_CHANNELS = 8  # PWM_MAIN channels searched for the motors
ATTITUDE_TARGET_ID = 83
SERVO_OUTPUT_RAW_ID = 36
#: rate asked for both streams, Hz (PX4 SITL measured: SERVO_OUTPUT_RAW ~250, ATTITUDE_TARGET
#: ~125: vehicle_attitude_setpoint comes at the position controller's rate)
STREAM_HZ = 250.0
#: a PX4 sample older than this (s) is not what the vehicle applies now
MAX_AGE = 0.1

SHADOW_COLUMNS = ("sh_thrust", "sh_tau_x", "sh_tau_y", "sh_tau_z", "sh_phi_v", "sh_theta_v",
                  "sh_psi_v", "sh_p_sp", "sh_q_sp", "sh_r_sp", "sh_sp_thrust",
                  "sh_sigma_x", "sh_sigma_y", "sh_sigma_z")
PX4_COLUMNS = ("px4_thrust", "px4_tau_x", "px4_tau_y", "px4_tau_z", "px4_thrust_sp",
               "px4_phi_sp", "px4_theta_sp", "px4_psi_sp", "px4_p_sp", "px4_q_sp", "px4_r_sp",
               "px4_src")


class AppliedSource(IntEnum):
    """What fed the shadow's observer this cycle (logged as px4_src)."""

    MOTORS = 0  # thrust and torques from PX4's motor outputs through the mixer
    SETPOINT = 1  # thrust from ATTITUDE_TARGET, torque inferred from the gyro
    OWN = 2  # nothing fresh from PX4: the shadow's own command (winds up)


_NAN3 = (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class Applied:
    """PX4's side of one cycle. thrust N and torque (3,) N m fed to the observer (by
    `source`); motor_thrust / motor_torque: from the motors (NaN without them); thrust_sp N,
    attitude_sp (phi, theta, psi) rad, rates_sp (p, q, r) rad/s: ATTITUDE_TARGET (NaN
    without it)."""

    thrust: float
    torque: tuple[float, float, float]
    source: AppliedSource
    motor_thrust: float = math.nan
    motor_torque: tuple[float, float, float] = _NAN3
    thrust_sp: float = math.nan
    attitude_sp: tuple[float, float, float] = _NAN3
    rates_sp: tuple[float, float, float] = _NAN3

    def row(self) -> tuple[float, ...]:
        return (self.motor_thrust, *self.motor_torque, self.thrust_sp, *self.attitude_sp,
                *self.rates_sp, float(self.source))


@dataclass(frozen=True)
class _Stamped:
    value: tuple
    t_arrival: float  # perf_counter, s


class Px4Outputs:
    """PX4's motor outputs and attitude target, from its MAVLink streams (see the module
    docstring); `__call__(meas)` is the shadow's `applied` source."""

    def __init__(self, airframe: Airframe, channels: tuple[int, ...] = (1, 2, 3, 4),
                 ranges: tuple[tuple[float, float], ...] = (PX4_PWM_RANGE,) * 4,
                 max_age: float = MAX_AGE) -> None:
        """channels: the SERVO_OUTPUT_RAW channel (1-16) of motors 1..4; ranges: their PWM
        (us) at command 0 and 1 (see motor_outputs())."""
        self.mixer = Mixer(airframe)
        self.norm = Normalizer(airframe)
        self.f_max = float(airframe.rotor_max_thrust)
        self.inertia = np.asarray(airframe.inertia, dtype=float)
        self.keys = tuple(f"servo{c}_raw" for c in channels)
        self.ranges = tuple((float(lo), float(hi) - float(lo)) for lo, hi in ranges)
        self.max_age = max_age
        self.motors: _Stamped | None = None  # (u_1..u_4 in [0, 1],)
        self.target: _Stamped | None = None  # (thrust_n, (phi, theta, psi), (p, q, r))
        self._prev_w: tuple[float, np.ndarray] | None = None  # (t s, body rates rad/s)
        self.counts = {"motors": 0, "target": 0}

    def attach(self, link, hz: float = STREAM_HZ) -> Px4Outputs:
        """Ask the autopilot for both streams at hz and listen to them (MAVSDK's thread)."""
        link.on_message("SERVO_OUTPUT_RAW", self.on_servo_output_raw)
        link.on_message("ATTITUDE_TARGET", self.on_attitude_target)
        link.request_message_rate(SERVO_OUTPUT_RAW_ID, hz)
        link.request_message_rate(ATTITUDE_TARGET_ID, hz)
        return self

    def on_servo_output_raw(self, f: dict) -> None:
        if int(f.get("port", 0)) != 0:
            return  # port 1 holds outputs 9-16
        try:
            pwm = [float(f[k]) for k in self.keys]
        except (KeyError, TypeError, ValueError):
            return
        # below the range (900 in SITL: disarmed) the motor is stopped: 0
        u = tuple(min(max((p - lo) / span, 0.0), 1.0)
                  for p, (lo, span) in zip(pwm, self.ranges, strict=True))
        self.motors = _Stamped(u, time.perf_counter())
        self.counts["motors"] += 1

    def on_attitude_target(self, f: dict) -> None:
        try:
            q = np.array([float(v) for v in f["q"]])
            rates = (float(f["body_roll_rate"]), float(f["body_pitch_rate"]),
                     float(f["body_yaw_rate"]))
            thrust = float(f["thrust"])
        except (KeyError, TypeError, ValueError):
            return
        att = tuple(float(v) for v in euler_from_quat(q)) if np.linalg.norm(q) > 0.5 else _NAN3
        self.target = _Stamped((thrust, att, rates), time.perf_counter())
        self.counts["target"] += 1

    def _fresh(self, s: _Stamped | None, now: float) -> bool:
        return s is not None and now - s.t_arrival <= self.max_age

    def _gyro_torque(self, meas: Measurement) -> tuple[float, float, float] | None:
        """I w' + w x I w from the measured body rates (backward difference), N m."""
        if meas.body_rates is None:
            return None
        w = np.asarray(meas.body_rates, dtype=float)
        prev, self._prev_w = self._prev_w, (float(meas.t), w)
        if prev is None or not 0.0 < meas.t - prev[0] <= self.max_age:
            return None
        Iw = self.inertia * w
        tau = self.inertia * (w - prev[1]) / (meas.t - prev[0]) + np.cross(w, Iw)
        return (float(tau[0]), float(tau[1]), float(tau[2]))

    def __call__(self, meas: Measurement) -> Applied | None:
        """PX4's side now; None when nothing fresh came from PX4 (the shadow feeds its own)."""
        now = time.perf_counter()
        gyro = self._gyro_torque(meas)  # every cycle, so the difference spans one cycle
        extra: dict = {}
        if self._fresh(self.target, now):
            thr_n, att, rates = self.target.value
            extra = {"thrust_sp": self.norm.normalized_to_thrust(thr_n), "attitude_sp": att,
                     "rates_sp": rates}
        if self._fresh(self.motors, now):
            u1, tau = self.mixer.rotors_to_wrench(np.array(self.motors.value) * self.f_max)
            t3 = (float(tau[0]), float(tau[1]), float(tau[2]))
            return Applied(u1, t3, AppliedSource.MOTORS, u1, t3, **extra)
        if extra and gyro is not None:
            return Applied(extra["thrust_sp"], gyro, AppliedSource.SETPOINT, **extra)
        return None


async def motor_outputs(link) -> tuple[tuple[int, ...], tuple[tuple[float, float], ...], str]:
    """Where the motors are in SERVO_OUTPUT_RAW and their PWM range, from the autopilot's
    PWM_MAIN_FUNCn (101..104: motors 1..4) and PWM_MAIN_MINn / MAXn; channels 1-4 and
    PX4_PWM_RANGE where those are missing. Returns (channels, ranges, a one-line note).

    Each family is probed by its first name before the rest is read: PX4 generates a group's
    PWM_MAIN_FUNCn (and MINn / MAXn) for all its channels or none, and a name PX4 does not
    have costs MAVSDK's 3 s timeout on a PX4 up to v1.16, one read at a time (reading all 8 + 8
    names took 96 s on the bundled vehicle, which has neither family; now 6 s). All are INT32.
    """
    chan: dict[int, int] = {}  # motor index 0..3 -> output channel
    for c in range(1, N_CHANNELS + 1):
        name = f"PWM_MAIN_FUNC{c}"
        got = await link.get_params([name], int_only=True)
        if name not in got:
            break  # no such family (c = 1), or no more channels
        if MOTOR1_FUNCTION <= int(got[name]) < MOTOR1_FUNCTION + 4:
            chan.setdefault(int(got[name]) - MOTOR1_FUNCTION, c)
        if len(chan) == 4:
            break
    if sorted(chan) != [0, 1, 2, 3]:
        channels, note = (1, 2, 3, 4), "motors 1-4 on outputs 1-4 (no PWM_MAIN_FUNCn says)"
    else:
        channels = tuple(chan[k] for k in range(4))
        note = f"motors 1-4 on outputs {channels} (PWM_MAIN_FUNCn)"
    names = [f"PWM_MAIN_{k}{c}" for c in channels for k in ("MIN", "MAX")]
    lim = await link.get_params(names[:1], int_only=True)
    if lim:
        lim.update(await link.get_params(names[1:], int_only=True))
    if all(n in lim for n in names):
        ranges = tuple((lim[f"PWM_MAIN_MIN{c}"], lim[f"PWM_MAIN_MAX{c}"]) for c in channels)
        note += f", PWM {ranges} us (PWM_MAIN_MIN/MAXn)"
    else:
        ranges = (PX4_PWM_RANGE,) * 4
        note += (f", PWM {PX4_PWM_RANGE[0]:g}-{PX4_PWM_RANGE[1]:g} us (no PWM_MAIN_MIN/MAXn: "
                 "PX4 SITL's pwm_out_sim)")
    return channels, ranges, note


class Shadow:
    """A controller stepped beside the flying one, never flown (offboard.app.runtime's `shadow=`
    hook). controller: an EhgoController; output: the offboard.app.output converter it would fly
    with (its setpoint's thrust is logged); applied: meas -> Applied | None, PX4's side."""

    def __init__(self, controller, output, applied: Callable[[Measurement], Applied | None]
                 ) -> None:
        self.controller = controller
        self.output = output
        self.applied = applied
        self.columns: tuple[str, ...] = SHADOW_COLUMNS + PX4_COLUMNS
        self.sources = {s: 0 for s in AppliedSource}  # cycles per source

    def reset(self, meas: Measurement, ref: Reference) -> None:
        self.controller.reset(meas, ref)

    def step(self, meas: Measurement, ref: Reference) -> tuple[float, ...]:
        """One cycle: the shadow's command (its observer fed PX4's applied input) and PX4's
        side, as one row in `columns` order."""
        a = self.applied(meas)
        fed = None if a is None else (a.thrust, a.torque)
        cmd = self.controller.update(meas, ref, applied=fed)
        sp = self.output.convert(cmd)
        self.sources[AppliedSource.OWN if a is None else a.source] += 1
        sig = cmd.estimates.get("sigma_X", _NAN3)
        px4 = a.row() if a is not None else (*(math.nan,) * 11, float(AppliedSource.OWN))
        return (float(cmd.thrust), *(float(v) for v in cmd.torque),
                *(float(v) for v in cmd.attitude), *(float(v) for v in cmd.body_rates),
                float(sp[3]), *(float(v) for v in sig), *px4)

    def describe(self) -> str:
        n = sum(self.sources.values()) or 1
        return "shadow observer fed by: " + ", ".join(
            f"{s.name.lower()} {100.0 * c / n:.1f} %" for s, c in self.sources.items())


# ---------------------------------------------------------------------- the log, afterwards
def is_shadow_log(data: dict) -> bool:
    return "sh_thrust" in data and "px4_thrust" in data


def _blocks(seg: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs [i0, i1) of equal segment names."""
    if seg.size == 0:
        return []
    cut = np.flatnonzero(seg[1:] != seg[:-1]) + 1
    edges = [0, *cut.tolist(), seg.size]
    return list(zip(edges[:-1], edges[1:], strict=True))


def compare_log(data: dict) -> dict:
    """The shadow beside PX4 over the tracking window, per mission segment (contiguous runs of
    the segment column): mean thrust N (shadow, PX4's motors, PX4's setpoint) and the shadow's
    difference to PX4's motors in %, rms body-rate setpoints rad/s (shadow, PX4) and rms of
    their difference, rms difference of the roll / pitch attitude setpoints rad; and what fed
    the shadow's observer (share of cycles per AppliedSource)."""
    tr = data["phase"] == "tracking" if "phase" in data else np.asarray(data["t"]) >= 0
    idx = np.flatnonzero(tr)
    src = data["px4_src"][idx]
    out: dict = {"sources": {s.name.lower(): round(float(np.mean(src == s)), 4) if idx.size
                             else 0.0 for s in AppliedSource}, "segments": []}

    def mean(c, sel):
        v = data[c][sel]
        v = v[np.isfinite(v)]
        return round(float(v.mean()), 4) if v.size else math.nan

    def rms(v):
        v = v[np.isfinite(v)]
        return round(float(np.sqrt(np.mean(v * v))), 4) if v.size else math.nan

    for i0, i1 in _blocks(data["segment"][idx]):
        sel = idx[i0:i1]
        th_s, th_p = mean("sh_thrust", sel), mean("px4_thrust", sel)
        row = {"segment": str(data["segment"][sel[0]]), "t0": round(float(data["t"][sel[0]]), 2),
               "t1": round(float(data["t"][sel[-1]]), 2), "cycles": int(sel.size),
               "thrust_shadow": th_s, "thrust_px4": th_p,
               "thrust_px4_sp": mean("px4_thrust_sp", sel),
               "thrust_diff_pct": round(100.0 * (th_s - th_p) / th_p, 2) if th_p else math.nan}
        for a in "pqr":
            s, p = data[f"sh_{a}_sp"][sel], data[f"px4_{a}_sp"][sel]
            row[f"{a}_rms_shadow"], row[f"{a}_rms_px4"] = rms(s), rms(p)
            row[f"{a}_rms_diff"] = rms(s - p)
        for a, v in (("phi", "phi_v"), ("theta", "theta_v")):  # the outer loops' attitude
            row[f"{a}_sp_rms_diff"] = rms(data[f"sh_{v}"][sel] - data[f"px4_{a}_sp"][sel])
        out["segments"].append(row)
    return out


def print_comparison(cmp: dict, console=None) -> None:
    """compare_log() as one table."""
    from rich.console import Console
    from rich.table import Table

    con = console or Console()
    t = Table(title="shadow vs PX4 (tracking window)")
    for c in ("segment", "t s", "thrust N shadow / PX4 (diff)", "p rad/s shadow / PX4 (rms diff)",
              "q", "r", "phi, theta sp rms diff rad"):
        t.add_column(c, justify="right" if c != "segment" else "left")
    for r in cmp["segments"]:
        t.add_row(r["segment"], f"{r['t0']:.1f}-{r['t1']:.1f}",
                  f"{r['thrust_shadow']:.3f} / {r['thrust_px4']:.3f} "
                  f"({r['thrust_diff_pct']:+.1f} %)",
                  *(f"{r[a + '_rms_shadow']:.3f} / {r[a + '_rms_px4']:.3f} "
                    f"({r[a + '_rms_diff']:.3f})" for a in "pqr"),
                  f"{r['phi_sp_rms_diff']:.3f}, {r['theta_sp_rms_diff']:.3f}")
    con.print(t)
    con.print("shadow observer fed by: " + ", ".join(
        f"{k} {100 * v:.1f} %" for k, v in cmp["sources"].items()))
