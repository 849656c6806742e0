"""Safety monitor of the offboard app: limits from config/app/*.yaml, checks per cycle.

Each check returns None (fine) or a short failsafe name + reason, e.g.
"geofence: 16.2 m from home > 15 m". The runtime reacts (see offboard/app/runtime.py):
  - stale telemetry: re-send the last safe setpoint for up to stale.hold_time, then leave
    offboard (-> Hold), then land if land_on_failsafe;
  - no telemetry for link_lost_time: the autopilot's own offboard-loss failsafe owns the vehicle,
    the app exits with a clear message;
  - NaN/inf in estimates or commands, tilt, geofence: leave offboard (-> Hold), land if configured;
  - the vehicle not following the setpoints (FollowCheck: the autopilot not in OFFBOARD while
    we track, or the measured roll/pitch not following the commanded virtual attitude):
    leave offboard (-> Hold), land if configured;
  - the autopilot's estimator no longer has a valid position or velocity (ESTIMATOR_STATUS
    flags, e.g. GPS lost), the vehicle's clock restarting or jumping (a reboot, or a second
    autopilot with our system id), an attitude outside its range, or local position no longer
    arriving while attitude does: leave offboard (-> Hold; -> Land when the position itself is
    lost, as Hold needs one), land if configured;
  - the battery below the safety file's limit (BatteryCheck): leave offboard (-> Hold), land
    if configured;
  - SIGINT/SIGTERM: leave offboard, land, disarm, exit.
Every one of them acts only while the vehicle flies for the app (offboard.app.authority): after a
pilot's or PX4's takeover the app commands nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.config import CONFIG_DIR, Section, resolve
from offboard.rotation import wrap_angle
from offboard.types import Command, Measurement

APP_DIR = CONFIG_DIR / "app"


@dataclass(frozen=True)
class SafetyLimits:
    """geofence_radius m (horizontal, from home); altitude_min/max m above home (positive up);
    tilt_limit rad; stale_cycles (count of 4 ms periods); stale_hold_time s; link_lost_time s;
    land_on_failsafe; takeoff_timeout / land_timeout / prestream_time s.
    follow_*: the not-following check (FollowCheck): follow_error rad (filtered roll/pitch
    error limit), follow_filter s (its low-pass time constant), follow_time s (how long the
    limit must be exceeded), follow_mode_time s (tracking while the autopilot reports a mode
    other than OFFBOARD), follow_yaw_error rad (filtered heading error limit).
    link_*: the link-quality check (offboard/app/link/probe.py): link_probe_rate Hz of TIMESYNC
    round trips (0: off), link_window s, link_reply_timeout s, link_max_loss (0..1) of
    round trips lost over the window.
    battery_*: the battery check (BatteryCheck): battery_min_remaining (0..1) and
    battery_min_voltage V (0: off) below which the app ends the mission its way, once the
    reading has stayed below for battery_hold_time s."""

    geofence_radius: float = 15.0
    altitude_min: float = 0.2
    altitude_max: float = 15.0
    tilt_limit: float = math.radians(60.0)
    stale_cycles: int = 5
    stale_hold_time: float = 0.5
    link_lost_time: float = 3.0
    land_on_failsafe: bool = True
    takeoff_timeout: float = 30.0
    land_timeout: float = 60.0
    prestream_time: float = 1.5
    follow_error: float = math.radians(12.0)
    follow_filter: float = 0.3
    follow_time: float = 1.0
    follow_mode_time: float = 2.0
    follow_yaw_error: float = math.radians(30.0)
    link_probe_rate: float = 20.0
    link_window: float = 3.0
    link_reply_timeout: float = 1.0
    link_max_loss: float = 0.40
    battery_min_remaining: float = 0.20
    battery_min_voltage: float = 0.0
    battery_hold_time: float = 2.0
    source: str = ""


def load_safety(path: str | Path = "default") -> SafetyLimits:
    p = resolve(path, APP_DIR)
    s = Section.from_file(p)
    g = s.section("geofence")
    radius = g.number("radius", positive=True)
    amin = g.number("altitude_min")
    amax = g.number("altitude_max", positive=True)
    g.check("altitude_max", amax > amin, f"expected altitude_max > altitude_min ({amin})")
    g.done()
    tilt = s.number("tilt_limit", positive=True, max=90.0)
    st = s.section("stale")
    cycles = st.number("cycles", integer=True, min=1)
    hold = st.number("hold_time", min=0.0)
    st.done()
    # optional section (older safety files keep working with the defaults)
    fo = s.section("following", {})
    f_err = fo.number("attitude_error", 12.0, positive=True, max=90.0)
    f_filter = fo.number("filter_time", 0.3, min=0.0, max=5.0)
    f_time = fo.number("hold_time", 1.0, positive=True, max=10.0)
    f_mode = fo.number("mode_time", 2.0, min=1.05, max=10.0)  # > PX4's 1 Hz HEARTBEAT period
    f_yaw = fo.number("yaw_error", 30.0, positive=True, max=180.0)
    fo.done()
    lq = s.section("link_quality", {})
    lq_rate = lq.number("probe_rate", 20.0, min=0.0, max=100.0)
    lq_window = lq.number("window", 3.0, positive=True, max=30.0)
    lq_timeout = lq.number("reply_timeout", 1.0, positive=True, max=5.0)
    lq_loss = lq.number("max_loss", 0.40, positive=True, max=1.0)
    lq.done()
    bat = s.section("battery", {})
    b_rem = bat.number("min_remaining", 20.0, min=0.0, max=100.0)
    b_volt = bat.number("min_voltage", 0.0, min=0.0, max=100.0)
    b_hold = bat.number("hold_time", 2.0, min=0.0, max=30.0)
    bat.done()
    lim = SafetyLimits(
        geofence_radius=radius, altitude_min=amin, altitude_max=amax,
        tilt_limit=math.radians(tilt), stale_cycles=cycles, stale_hold_time=hold,
        link_lost_time=s.number("link_lost_time", positive=True),
        land_on_failsafe=s.boolean("land_on_failsafe"),
        takeoff_timeout=s.number("takeoff_timeout", 30.0, positive=True),
        land_timeout=s.number("land_timeout", 60.0, positive=True),
        prestream_time=s.number("prestream_time", 1.5, min=1.05),
        follow_error=math.radians(f_err), follow_filter=f_filter, follow_time=f_time,
        follow_mode_time=f_mode, follow_yaw_error=math.radians(f_yaw),
        link_probe_rate=lq_rate, link_window=lq_window, link_reply_timeout=lq_timeout,
        link_max_loss=lq_loss,
        battery_min_remaining=b_rem / 100.0, battery_min_voltage=b_volt,
        battery_hold_time=b_hold,
        source=str(p),
    )
    s.check("link_lost_time", lim.link_lost_time > lim.stale_hold_time,
            "expected link_lost_time > stale.hold_time")
    s.done()
    return lim


class FollowCheck:
    """Is the vehicle following our setpoints? Two tests, run only while tracking:

    1. mode: the autopilot reports a flight mode other than OFFBOARD for limits.follow_mode_time
       s (vehicle time). PX4 >= 1.14 ACKs an offboard start it then refuses (actuator
       setpoints are no proof of life there) and stays in Hold; a pilot or an autopilot
       failsafe can also leave OFFBOARD under us.
    2. attitude: e = (phi_v, theta_v) - (phi, theta), the controller's commanded virtual
       roll/pitch (Command.attitude) minus the measured Euler roll/pitch, rad, through a
       first-order low-pass (time constant limits.follow_filter s, vehicle time); trips when
       |e_f| of roll or pitch stays above limits.follow_error for limits.follow_time s. It works
       for both outputs (both end in the vehicle's attitude), needs no rate telemetry and does
       not depend on the airframe's inertia. The filter removes the inner loop's lag in fast
       manoeuvres (the command leads the attitude by ~0.1 s); the hold time removes short
       transients (gusts, takeoff of a segment). A vehicle that ignores us but happens to
       hold the commanded attitude (e.g. hovering on a hold reference) is not flagged: it is
       not unsafe yet, and the position error then grows the command until it trips.

    3. heading: |wrap(psi_r - psi)| through the same filter, limit limits.follow_yaw_error for
       limits.follow_time s: a vehicle that does not follow our yaw (rates ignored on one axis,
       a reversed yaw motor) turns away while roll and pitch look fine.

    update() returns None or a pilot-readable reason; `stat` holds the last filtered error
    (rad, roll, pitch and heading), for logs and margins. Measured margins against the default
    thresholds: docs/px4.md, "Outputs PX4 follows, and the not-following failsafe"."""

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits
        self.reset()

    def reset(self) -> None:
        self.stat = [0.0, 0.0, 0.0]
        self._t: float | None = None
        self._over_since: float | None = None
        self._yaw_since: float | None = None
        self._mode_since: float | None = None

    def update(self, t: float, attitude_cmd, euler, mode: str | None,
               tracking: bool = True) -> str | None:
        """t vehicle time s; attitude_cmd (phi_v, theta_v, ...) rad; euler (phi, theta, psi)
        rad; mode the autopilot's reported flight mode (None = not known yet)."""
        if not tracking:
            self.reset()
            return None
        lim = self.limits
        # 1. the mode
        if mode is not None and mode != "OFFBOARD":
            self._mode_since = t if self._mode_since is None else self._mode_since
            if t - self._mode_since >= lim.follow_mode_time:
                return (f"vehicle not following setpoints: autopilot in {mode}, not OFFBOARD, "
                        f"for {t - self._mode_since:.1f} s while tracking")
        else:
            self._mode_since = None
        # 2. the attitude response
        dt = 0.0 if self._t is None else min(max(t - self._t, 0.0), 0.1)
        self._t = t
        a = 1.0 if lim.follow_filter <= 0.0 else min(1.0, dt / lim.follow_filter)
        e_roll = float(attitude_cmd[0]) - float(euler[0])
        e_pitch = float(attitude_cmd[1]) - float(euler[1])
        if not math.isfinite(e_roll + e_pitch):
            return None  # the NaN check owns this
        f = self.stat
        f[0] += a * (e_roll - f[0])
        f[1] += a * (e_pitch - f[1])
        reason = self._heading(t, a, attitude_cmd, euler)
        if reason is not None:
            return reason
        worst = max(abs(f[0]), abs(f[1]))
        if worst <= lim.follow_error:
            self._over_since = None
            return None
        self._over_since = t if self._over_since is None else self._over_since
        if t - self._over_since < lim.follow_time:
            return None
        i = 0 if abs(f[0]) >= abs(f[1]) else 1
        axis = ("roll", "pitch")[i]
        return (f"vehicle not following setpoints: commanded {axis} "
                f"{math.degrees(float(attitude_cmd[i])):.1f} deg, measured "
                f"{math.degrees(float(euler[i])):.1f} deg (filtered error "
                f"{math.degrees(abs(f[i])):.1f} deg > {math.degrees(lim.follow_error):g} deg "
                f"for {t - self._over_since:.1f} s)")

    def _heading(self, t: float, a: float, attitude_cmd, euler) -> str | None:
        """Check 3 (class docstring); skipped when no heading is given."""
        if len(attitude_cmd) < 3 or len(euler) < 3:
            return None
        # |error|, not the signed one: a vehicle spinning away wraps through +-180 deg, and a
        # signed filter would average that to nothing (seen with a reversed yaw)
        e = abs(wrap_angle(float(attitude_cmd[2]) - float(euler[2])))
        if not math.isfinite(e):
            return None
        f = self.stat
        f[2] += a * (e - f[2])
        if abs(f[2]) <= self.limits.follow_yaw_error:
            self._yaw_since = None
            return None
        self._yaw_since = t if self._yaw_since is None else self._yaw_since
        if t - self._yaw_since < self.limits.follow_time:
            return None
        lim = math.degrees(self.limits.follow_yaw_error)
        return (f"vehicle not following setpoints: commanded heading "
                f"{math.degrees(float(attitude_cmd[2])):.1f} deg, measured "
                f"{math.degrees(float(euler[2])):.1f} deg (filtered error "
                f"{math.degrees(abs(f[2])):.1f} deg > {lim:g} deg for "
                f"{t - self._yaw_since:.1f} s)")


#: ESTIMATOR_STATUS_FLAGS (MAVLink common.xml) the position-tracking controller needs; PX4's EKF2
#: sets POS_HORIZ_REL and VELOCITY_HORIZ exactly when its local position is valid
#: (ekf_helper.cpp, get_ekf_soln_status). Healthy PX4 SIH hover: 0x37f; 5.4 s after its
#: simulated GPS lost the fix (dead-reckoning time EKF2_NOAID_TOUT): 0x365.
ESTIMATOR_REQUIRED = {1: "attitude", 2: "horizontal velocity", 4: "vertical velocity",
                      8: "horizontal position", 32: "altitude"}
#: a vehicle-clock step (s) between consecutive samples beyond their arrival step + this is a
#: clock restart or jump, not jitter (the link already drops steps back shorter than 1 s)
CLOCK_JUMP = 2.0


#: failsafe reasons that mean the vehicle has no usable position: leave offboard by landing
POSITION_LOST = ("position estimate lost", "stale position", "nan: non-finite position")


def position_lost(reason: str) -> bool:
    """The failsafe `reason` leaves the autopilot without a position (so no Hold)."""
    return reason.startswith(POSITION_LOST)


def check_link_quality(loss: tuple[float, int] | None, lim: SafetyLimits) -> str | None:
    """loss: (lost fraction, probes) from LinkProbe.loss, None while not known yet."""
    if loss is None or loss[0] <= lim.link_max_loss:
        return None
    return (f"link quality: {100 * loss[0]:.0f} % of {loss[1]} round trips to the autopilot "
            f"lost over {lim.link_window:g} s (limit {100 * lim.link_max_loss:.0f} %): the "
            "link is too poor to fly offboard")


def check_estimator(flags: int | None) -> str | None:
    """None while the estimator reports what position control needs (or never reported)."""
    if flags is None:
        return None
    missing = [name for bit, name in ESTIMATOR_REQUIRED.items() if not flags & bit]
    if not missing:
        return None
    return (f"position estimate lost: the autopilot's estimator has no valid "
            f"{', '.join(missing)} (ESTIMATOR_STATUS flags 0x{flags:x}; GPS or other position "
            "source lost): position control is not possible")


class ClockCheck:
    """The vehicle's clock (ATTITUDE time_boot_ms) must advance with the arrival clock: a step
    back (the link keeps only steps back > REORDER_WINDOW, 1 s) is the autopilot restarting
    (a reboot mid-flight: its estimator, mode and setpoints start over) or a second autopilot
    answering with our system id; a step forward CLOCK_JUMP s beyond the arrival step is a
    clock jump. Either way the telemetry's meaning is unknown."""

    def __init__(self) -> None:
        self._prev: tuple[float, float] | None = None

    def update(self, t_vehicle: float, t_arrival: float) -> str | None:
        """t_vehicle: sample time on the vehicle's clock s; t_arrival: perf_counter s."""
        prev, self._prev = self._prev, (t_vehicle, t_arrival)
        if prev is None:
            return None
        dv, da = t_vehicle - prev[0], t_arrival - prev[1]
        if dv < 0.0:
            return (f"vehicle clock went back from {prev[0]:.2f} s to {t_vehicle:.2f} s: the "
                    "autopilot restarted (reboot) or a second autopilot uses our system id")
        if dv > da + CLOCK_JUMP:
            return (f"vehicle clock jumped {dv:.1f} s ahead in {da:.2f} s: a second autopilot "
                    "with our system id, or a corrupt clock")
        return None


class BatteryCheck:
    """The battery (BATTERY_STATUS through MAVSDK: remaining 0..1, voltage V; NaN or negative
    = not reported) below the safety file's limits for limits.battery_hold_time s (a reading
    dips under load). The app's limit sits above PX4's own BAT_LOW_THR so the app ends its
    mission before PX4's battery failsafe does; when PX4's fires first, the mode change is a
    takeover like any other (offboard.app.authority)."""

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits
        self._low_since: float | None = None

    def update(self, t: float, battery: tuple[float, float] | None) -> str | None:
        """t: s (any monotonic clock); battery: (remaining, voltage) or None."""
        lim = self.limits
        if battery is None:
            return None
        rem, volt = battery
        low_rem = math.isfinite(rem) and 0.0 <= rem < lim.battery_min_remaining
        low_volt = lim.battery_min_voltage > 0 and math.isfinite(volt) and 0.0 < volt < \
            lim.battery_min_voltage
        if not (low_rem or low_volt):
            self._low_since = None
            return None
        self._low_since = t if self._low_since is None else self._low_since
        if t - self._low_since < lim.battery_hold_time:
            return None
        what = (f"{100 * rem:.0f} % remaining < {100 * lim.battery_min_remaining:.0f} %"
                if low_rem else f"{volt:.2f} V < {lim.battery_min_voltage:g} V")
        return f"battery low: {what} for {t - self._low_since:.1f} s: ending the mission"


class SafetyMonitor:
    """Per-cycle checks against SafetyLimits around a home position (NED, m). Stateless
    except for check_following (a filter and timers, see FollowCheck)."""

    def __init__(self, limits: SafetyLimits, home: np.ndarray) -> None:
        self.limits = limits
        self.home = np.asarray(home, dtype=float).reshape(3)
        self._home = tuple(self.home.tolist())
        self.following = FollowCheck(limits)
        self.clock = ClockCheck()
        self.battery = BatteryCheck(limits)

    def check_following(self, meas: Measurement, cmd: Command, mode: str | None,
                        tracking: bool = True) -> str | None:
        """The vehicle follows our setpoints (FollowCheck); mode: the reported flight mode."""
        return self.following.update(meas.t, cmd.attitude, meas.euler, mode, tracking)

    def check_measurement(self, meas: Measurement, tracking: bool = True) -> str | None:
        # plain floats: this runs every 4 ms and numpy's per-call overhead dominates here
        lim = self.limits
        x, y, z = meas.position.tolist()
        phi, theta, psi = meas.euler.tolist()
        if not math.isfinite(x + y + z + phi + theta + psi):
            what = "position (LOCAL_POSITION_NED)" if not math.isfinite(x + y + z) else \
                "attitude (ATTITUDE)"
            return f"nan: non-finite {what} from the vehicle: its estimate or the link is corrupt"
        # Euler angles from ATTITUDE: roll, yaw in [-pi, pi], pitch in [-pi/2, pi/2]; outside
        # is a corrupt message, not a tilt (1e-3 rad slack for float rounding)
        if abs(phi) > math.pi + 1e-3 or abs(theta) > math.pi / 2 + 1e-3 or \
                abs(psi) > math.pi + 1e-3:
            return (f"invalid telemetry: attitude roll/pitch/yaw {math.degrees(phi):.0f}/"
                    f"{math.degrees(theta):.0f}/{math.degrees(psi):.0f} deg out of range "
                    "(corrupt ATTITUDE)")
        tilt = max(abs(phi), abs(theta))
        if tilt > lim.tilt_limit:
            return (f"tilt: {math.degrees(tilt):.1f} deg > "
                    f"{math.degrees(lim.tilt_limit):.0f} deg")
        hx, hy, hz = self._home
        r = math.hypot(x - hx, y - hy)
        if r > lim.geofence_radius:
            return f"geofence: {r:.1f} m from home > {lim.geofence_radius:g} m"
        alt = -(z - hz)
        if alt > lim.altitude_max:
            return f"geofence: altitude {alt:.1f} m > {lim.altitude_max:g} m"
        if tracking and alt < lim.altitude_min:
            return f"geofence: altitude {alt:.1f} m < {lim.altitude_min:g} m"
        return None

    @staticmethod
    def check_command(cmd: Command, setpoint: np.ndarray | None = None) -> str | None:
        # one sum: NaN and inf propagate through it (a finite overflow to inf is absurd anyway)
        total = float(cmd.thrust) + float(cmd.torque.sum()) + float(cmd.attitude.sum()) \
            + float(cmd.body_rates.sum())
        for v in cmd.estimates.values():
            total += float(np.sum(v))
        if not math.isfinite(total) or (setpoint is not None and not math.isfinite(
                float(np.sum(setpoint)))):
            return SafetyMonitor._explain(cmd, setpoint)
        return None

    @staticmethod
    def _explain(cmd: Command, setpoint: np.ndarray | None) -> str:
        if not cmd.is_finite():
            bad = [k for k, v in cmd.estimates.items() if not np.all(np.isfinite(v))]
            where = f" in estimates {', '.join(bad)}" if bad else " in command"
            return "nan: non-finite value" + where
        return "nan: non-finite setpoint"
