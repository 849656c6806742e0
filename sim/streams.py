"""Telemetry: per-link message rates (MAV_CMD_SET_MESSAGE_INTERVAL) and message builders.

All timestamps are sim time (time_boot_ms / time_usec since the vehicle started), so at
--speed F or in lockstep the client sees the vehicle's clock, not the wall clock. Rates are in
sim time too; the fastest rate is one message per vehicle step (250 Hz at the default 4 ms).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from offboard.rotation import dcm_from_quat
from sim.battery import BatteryReading, BatteryWarning

M = mavlink

# Home of the simulated vehicle (PX4 SITL's default Zurich home), AMSL altitude m.
HOME_LAT = 47.397742
HOME_LON = 8.545594
HOME_ALT = 488.0
EARTH_RADIUS = 6378137.0

# PX4 custom mode: main mode in bits 16..23, sub mode in bits 24..31 (px4_custom_mode.h).
PX4_MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6,
            "STABILIZED": 7}
PX4_AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6}


def px4_custom_mode(mode: str) -> int:
    """'AUTO.LOITER' -> (4 << 16) | (3 << 24)."""
    main, _, sub = mode.partition(".")
    value = PX4_MAIN.get(main, 0) << 16
    if sub:
        value |= PX4_AUTO_SUB.get(sub, 0) << 24
    return value


def mode_from_px4(main: int, sub: int) -> str | None:
    """Inverse of px4_custom_mode; None for modes PX4 does not have."""
    mains = {v: k for k, v in PX4_MAIN.items()}
    name = mains.get(main)
    if name is None:
        return None
    if name != "AUTO":
        return name
    subs = {v: k for k, v in PX4_AUTO_SUB.items()}
    s = subs.get(sub)
    return None if s is None else f"AUTO.{s}"


def base_mode_flags(mode: str, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it for a multicopter."""
    f = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        f |= M.MAV_MODE_FLAG_SAFETY_ARMED
    main = mode.partition(".")[0]
    if main in ("MANUAL", "ACRO", "STABILIZED", "ALTCTL", "POSCTL"):
        f |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if main in ("STABILIZED", "ALTCTL", "POSCTL", "AUTO", "OFFBOARD"):
        f |= M.MAV_MODE_FLAG_STABILIZE_ENABLED
    if main in ("POSCTL", "AUTO", "OFFBOARD"):
        f |= M.MAV_MODE_FLAG_GUIDED_ENABLED
    if main in ("AUTO", "OFFBOARD"):
        f |= M.MAV_MODE_FLAG_AUTO_ENABLED
    return f


@dataclass
class Snapshot:
    """What telemetry reports at one instant (sim time t s). Position/velocity NED m, m/s;
    quaternion (w, x, y, z) body->NED; euler (roll, pitch, yaw) rad; body_rates FRD rad/s;
    accel specific force FRD m/s^2. Values are the plant's measurement (with sensor noise)."""

    t: float
    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    euler: np.ndarray
    body_rates: np.ndarray
    accel: np.ndarray
    armed: bool
    mode: str
    landed_state: int
    system_status: int
    thrust_sp: float = 0.0
    q_sp: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    rates_sp: np.ndarray = field(default_factory=lambda: np.zeros(3))
    battery: BatteryReading = BatteryReading(16.2, -1.0, 1.0, 4, BatteryWarning.NONE)
    home_ned: np.ndarray = field(default_factory=lambda: np.zeros(3))
    prearm_ok: bool = True  # arming checks pass (SYS_STATUS pre-arm health bit)
    #: a live joystick / RC (MANUAL_CONTROL): SYS_STATUS's RC_RECEIVER present and healthy
    manual_ok: bool = False
    #: motor commands in [0, 1], PX4's motor order (rotor_thrust / rotor_max_thrust, before the
    #: motor lag, as PX4's actuator_outputs); None while disarmed
    motors: np.ndarray | None = None


def ned_to_global(p: np.ndarray) -> tuple[int, int, float]:
    """Flat-earth NED (m) -> lat, lon (degE7) and AMSL altitude (m)."""
    lat = HOME_LAT + math.degrees(p[0] / EARTH_RADIUS)
    lon = HOME_LON + math.degrees(p[1] / (EARTH_RADIUS * math.cos(math.radians(HOME_LAT))))
    return int(round(lat * 1e7)), int(round(lon * 1e7)), HOME_ALT - float(p[2])


# SYS_STATUS sensor bits MAVSDK turns into health flags (gyro, accel, mag, GPS, pre-arm ok).
SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
           | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | M.MAV_SYS_STATUS_SENSOR_BATTERY
           | M.MAV_SYS_STATUS_PREARM_CHECK)

NAN = float("nan")


def _usec(t: float) -> int:
    return int(round(t * 1e6))


def _ms(t: float) -> int:
    return int(round(t * 1e3)) & 0xFFFFFFFF


def b_heartbeat(s: Snapshot) -> M.MAVLink_message:
    return M.MAVLink_heartbeat_message(
        M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base_mode_flags(s.mode, s.armed),
        px4_custom_mode(s.mode), s.system_status, 3)


def b_attitude(s: Snapshot) -> M.MAVLink_message:
    r = s.body_rates
    return M.MAVLink_attitude_message(_ms(s.t), *map(float, s.euler), *map(float, r))


def b_attitude_quaternion(s: Snapshot) -> M.MAVLink_message:
    r = s.body_rates
    return M.MAVLink_attitude_quaternion_message(
        _ms(s.t), *map(float, s.quaternion), float(r[0]), float(r[1]), float(r[2]),
        [0.0, 0.0, 0.0, 0.0])


def b_local_position_ned(s: Snapshot) -> M.MAVLink_message:
    return M.MAVLink_local_position_ned_message(
        _ms(s.t), *map(float, s.position), *map(float, s.velocity))


def b_odometry(s: Snapshot) -> M.MAVLink_message:
    # PX4: pose in MAV_FRAME_LOCAL_NED, velocity in the body frame (MAV_FRAME_BODY_FRD)
    w, x, y, z = map(float, s.quaternion)
    Rt = dcm_from_quat(s.quaternion).T
    vb = Rt @ s.velocity
    r = s.body_rates
    cov = [NAN] + [0.0] * 20
    return M.MAVLink_odometry_message(
        _usec(s.t), M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD, *map(float, s.position),
        [w, x, y, z], *map(float, vb), float(r[0]), float(r[1]), float(r[2]), cov, cov, 0,
        0, 100)


def b_highres_imu(s: Snapshot) -> M.MAVLink_message:
    a, r = s.accel, s.body_rates
    alt = HOME_ALT - float(s.position[2])
    pressure = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588
    return M.MAVLink_highres_imu_message(
        _usec(s.t), *map(float, a), *map(float, r), 0.21, 0.0, 0.42, pressure, 0.0, alt, 25.0,
        0x1FFF, 0)


def b_global_position_int(s: Snapshot) -> M.MAVLink_message:
    lat, lon, alt = ned_to_global(s.position)
    rel = -float(s.position[2] - s.home_ned[2])
    v = s.velocity
    hdg = int(round(math.degrees(s.euler[2]) % 360.0 * 100)) % 36000
    return M.MAVLink_global_position_int_message(
        _ms(s.t), lat, lon, int(alt * 1000), int(rel * 1000), int(v[0] * 100), int(v[1] * 100),
        int(v[2] * 100), hdg)


def b_gps_raw_int(s: Snapshot) -> M.MAVLink_message:
    lat, lon, alt = ned_to_global(s.position)
    v = s.velocity
    speed = math.hypot(v[0], v[1])
    cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000
    return M.MAVLink_gps_raw_int_message(
        _usec(s.t), M.GPS_FIX_TYPE_3D_FIX, lat, lon, int(alt * 1000), 70, 100, int(speed * 100),
        cog, 12, int(alt * 1000), 500, 800, 200, 0, 0)


def b_sys_status(s: Snapshot) -> M.MAVLink_message:
    b = s.battery
    # PX4 clears the pre-arm health bit while an arming check fails (clients wait on it)
    health = SENSORS if s.prearm_ok else SENSORS & ~M.MAV_SYS_STATUS_PREARM_CHECK
    # RC_RECEIVER as PX4 SITL reports it (measured): always enabled, present and healthy while
    # a joystick or RC is live, neither without one
    rc = M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    present = SENSORS | (rc if s.manual_ok else 0)
    health = health | (rc if s.manual_ok else 0)
    return M.MAVLink_sys_status_message(
        present, SENSORS | rc, health, 250, int(round(b.voltage * 1000)),
        int(round(b.current * 100)), _percent(b), 0, 0, 0, 0, 0, 0)


def _percent(b: BatteryReading) -> int:
    return int(round(100 * b.remaining))


def b_extended_sys_state(s: Snapshot) -> M.MAVLink_message:
    return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, s.landed_state)


def b_battery_status(s: Snapshot) -> M.MAVLink_message:
    """As PX4 SITL fills it (measured): the pack voltage in voltages[0], the rest 65535, no
    temperature (INT16_MAX), current -1 A (no sensor), charge_state from the warning."""
    b = s.battery
    voltages = [int(round(b.voltage * 1000))] + [65535] * 9
    return M.MAVLink_battery_status_message(
        0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
        int(round(b.current * 100)), -1, -1, _percent(b), 0, b.warning.charge_state,
        [0, 0, 0, 0], 0, 0)


def b_home_position(s: Snapshot) -> M.MAVLink_message:
    lat, lon, alt = ned_to_global(s.home_ned)
    h = s.home_ned
    return M.MAVLink_home_position_message(
        lat, lon, int(alt * 1000), float(h[0]), float(h[1]), float(h[2]), [1.0, 0.0, 0.0, 0.0],
        0.0, 0.0, 0.0, _usec(s.t))


def b_altitude(s: Snapshot) -> M.MAVLink_message:
    amsl = HOME_ALT - float(s.position[2])
    local = -float(s.position[2])
    rel = -float(s.position[2] - s.home_ned[2])
    return M.MAVLink_altitude_message(_usec(s.t), amsl, amsl, local, rel, NAN, NAN)


def b_attitude_target(s: Snapshot) -> M.MAVLink_message:
    r = s.rates_sp
    return M.MAVLink_attitude_target_message(
        _ms(s.t), 0, [float(x) for x in s.q_sp], float(r[0]), float(r[1]), float(r[2]),
        float(s.thrust_sp))


#: ESTIMATOR_STATUS flags PX4 SITL (EKF2 with GNSS) reported, measured: 1023 on the ground (all
#: of bits 0-9, with CONST_POS_MODE and POS_VERT_AGL), 895 in the air (no CONST_POS_MODE)
ESTIMATOR_FLAGS_ON_GROUND = 1023
ESTIMATOR_FLAGS_IN_AIR = 1023 & ~M.ESTIMATOR_CONST_POS_MODE


def b_estimator_status(s: Snapshot) -> M.MAVLink_message:
    """As PX4 SITL sends it (measured hovering: test ratios 0.01-0.16, horizontal accuracy
    0.30 m, vertical 0.04 m, no airspeed). The bundled vehicle's estimate never fails."""
    flags = (ESTIMATOR_FLAGS_ON_GROUND if s.landed_state == M.MAV_LANDED_STATE_ON_GROUND
             else ESTIMATOR_FLAGS_IN_AIR)
    return M.MAVLink_estimator_status_message(_usec(s.t), flags, 0.05, 0.03, 0.02, 0.15, 0.01,
                                              math.nan, 0.30, 0.04)


#: SERVO_OUTPUT_RAW as PX4 SITL's pwm_out_sim fills it (PWMSim.hpp, measured on PX4 SITL):
#: a motor command u in [0, 1] as 1000 + 1000 u us, 900 us while disarmed and on the outputs
#: with no function (5-16)
PWM_MIN, PWM_MAX, PWM_DISARMED = 1000, 2000, 900


def b_servo_output_raw(s: Snapshot) -> M.MAVLink_message:
    pwm = [PWM_DISARMED] * 16
    if s.motors is not None:
        for i, u in enumerate(s.motors[:4]):
            pwm[i] = int(round(PWM_MIN + (PWM_MAX - PWM_MIN) * min(max(float(u), 0.0), 1.0)))
    return M.MAVLink_servo_output_raw_message(_usec(s.t) & 0xFFFFFFFF, 0, *pwm)


Builder = Callable[[Snapshot], M.MAVLink_message]

BUILDERS: dict[int, Builder] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: b_heartbeat,
    M.MAVLINK_MSG_ID_ATTITUDE: b_attitude,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: b_attitude_quaternion,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: b_local_position_ned,
    M.MAVLINK_MSG_ID_ODOMETRY: b_odometry,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: b_highres_imu,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: b_global_position_int,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: b_gps_raw_int,
    M.MAVLINK_MSG_ID_SYS_STATUS: b_sys_status,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: b_extended_sys_state,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: b_battery_status,
    M.MAVLINK_MSG_ID_HOME_POSITION: b_home_position,
    M.MAVLINK_MSG_ID_ALTITUDE: b_altitude,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: b_attitude_target,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: b_estimator_status,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: b_servo_output_raw,
}

# Default rates (Hz) per link, close to PX4's "onboard" (14540) and "normal" (14550) modes.
DEFAULT_RATES = {
    "offboard": {"HEARTBEAT": 1, "ATTITUDE": 100, "ATTITUDE_QUATERNION": 50,
                 "LOCAL_POSITION_NED": 30, "ODOMETRY": 30, "HIGHRES_IMU": 50,
                 "GLOBAL_POSITION_INT": 50, "GPS_RAW_INT": 5, "SYS_STATUS": 5,
                 "EXTENDED_SYS_STATE": 5, "BATTERY_STATUS": 0.5, "HOME_POSITION": 0.5,
                 "ALTITUDE": 10, "ATTITUDE_TARGET": 10, "ESTIMATOR_STATUS": 0.5,
                 "SERVO_OUTPUT_RAW": 10},
    "gcs": {"HEARTBEAT": 1, "ATTITUDE": 20, "ATTITUDE_QUATERNION": 10,
            "LOCAL_POSITION_NED": 5, "ODOMETRY": 0, "HIGHRES_IMU": 0,
            "GLOBAL_POSITION_INT": 5, "GPS_RAW_INT": 1, "SYS_STATUS": 1,
            "EXTENDED_SYS_STATE": 1, "BATTERY_STATUS": 0.5, "HOME_POSITION": 0.5,
            "ALTITUDE": 1, "ATTITUDE_TARGET": 2, "ESTIMATOR_STATUS": 0.5,
            "SERVO_OUTPUT_RAW": 1},
}


def msg_id(name: str) -> int:
    return getattr(M, f"MAVLINK_MSG_ID_{name}")


#: The fastest each message can go, Hz: PX4's streams send only when their uORB topic has a new
#: sample (src/modules/mavlink/streams/*.hpp, `_sub.update()`), so a message never goes faster
#: than its topic. Estimator outputs come at EKF2's rate: EKF2_PREDICT_US = 10 ms over 4 ms IMU
#: samples -> every 2nd sample, 125 Hz (vehicle_local_position in PX4 SITL's ULog). Attitude and
#: IMU come every vehicle step (250 Hz at 4 ms, PX4's vehicle_attitude rate). Messages not
#: listed: one per step.
SOURCE_RATE_HZ = {"LOCAL_POSITION_NED": 125.0, "ODOMETRY": 125.0, "GLOBAL_POSITION_INT": 125.0,
                  "ALTITUDE": 125.0}


class StreamTable:
    """Per-link schedule: message id -> interval (s, sim time), next due time."""

    def __init__(self, profile: str, min_interval: float) -> None:
        self.min_interval = min_interval
        self.defaults = {msg_id(k): (1.0 / v if v > 0 else 0.0)
                         for k, v in DEFAULT_RATES[profile].items()}
        self.interval: dict[int, float] = dict(self.defaults)
        self.next_due: dict[int, float] = {k: 0.0 for k in self.interval}
        self.sent: dict[int, int] = {k: 0 for k in self.interval}
        # for the achieved-rate report: sim time of the last rate change and count since
        self.since_t: dict[int, float] = {k: 0.0 for k in self.interval}
        self.since_n: dict[int, int] = {k: 0 for k in self.interval}
        # wall-clock schedule (virtual send time per message, s): see due()
        self.wall_last: dict[int, float] = {}

    def _source_interval(self, mid: int) -> float:
        name = M.mavlink_map[mid].msgname if mid in M.mavlink_map else ""
        hz = SOURCE_RATE_HZ.get(name)
        return 1.0 / hz if hz else 0.0

    def set_interval_us(self, mid: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 disable, 0 default, > 0 interval in us
        (clamped to one message per vehicle step). False if we cannot stream that message."""
        if mid not in BUILDERS or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            iv = 0.0
        elif interval_us == 0:
            iv = self.defaults.get(mid, 0.0)
        else:
            iv = max(interval_us * 1e-6, self.min_interval, self._source_interval(mid))
        self.interval[mid] = iv
        self.next_due[mid] = now
        self.wall_last.pop(mid, None)
        self.sent.setdefault(mid, 0)
        self.since_t[mid] = now
        self.since_n[mid] = 0
        return True

    def interval_us(self, mid: int) -> int:
        """For MESSAGE_INTERVAL: -1 disabled, 0 unknown id, else us."""
        if mid not in BUILDERS:
            return 0
        iv = self.interval.get(mid, 0.0)
        return -1 if iv <= 0 else int(round(iv * 1e6))

    def due(self, now: float, wall: float | None = None, speed: float = 1.0) -> list[int]:
        """Message ids due at sim time `now` (s); advances their schedule. The first send after
        set_interval_us goes out at once (as on PX4), the next ones on the interval's grid in
        sim time (k * interval from t = 0), wherever the change fell: before a lockstep client
        streams, the vehicle paces itself on the wall clock, so the step a SET_MESSAGE_INTERVAL
        lands on is arrival timing, and a schedule counted from it made the 125 Hz position go
        out on odd or even steps run to run. A stream that fell behind skips to the next grid
        point rather than bursting to catch up. The tolerance of a quarter step absorbs float
        rounding so a 250 Hz stream fires every 4 ms step exactly.

        wall (s, a monotonic clock; None in lockstep, where only sim time counts): a second
        schedule in wall time, PX4's rule (src/modules/mavlink/mavlink_stream.cpp update()):
        send only when interval minus a small tolerance has passed since the last virtual send
        time, which then advances by exactly one interval (or restarts at now after 1.5
        intervals). When the vehicle catches up after a late step (steps back to back), the
        sim-time schedule alone would burst; this drops those sends instead, so a client never
        receives more than the rate it asked for (the 126 Hz at 100 and 313 Hz at 250 seen on a
        loaded machine)."""
        out = []
        eps = 0.25 * self.min_interval
        wall_tol = 0.6 * self.min_interval / speed  # timer jitter of one step, s
        for mid, iv in self.interval.items():
            if iv <= 0:
                continue
            nd = self.next_due[mid]
            if now + eps >= nd:
                if wall is not None:
                    wiv = iv / speed
                    last = self.wall_last.get(mid)
                    if last is not None and wall - last < wiv - wall_tol:
                        continue  # due in sim time, too soon in wall time: wait
                    self.wall_last[mid] = (last + wiv if last is not None
                                           and wall - last < 1.5 * wiv else wall)
                out.append(mid)
                self.next_due[mid] = (math.floor((now + eps) / iv) + 1) * iv
                self.sent[mid] = self.sent.get(mid, 0) + 1
                self.since_n[mid] = self.since_n.get(mid, 0) + 1
        return out

    def achieved(self, now: float) -> dict[int, tuple[float, float]]:
        """message id -> (requested Hz, achieved Hz in sim time since the last rate change)."""
        out = {}
        for mid, iv in self.interval.items():
            if iv <= 0:
                continue
            span = now - self.since_t.get(mid, 0.0)
            n = self.since_n.get(mid, 0)
            out[mid] = (1.0 / iv, n / span if span > 0 else 0.0)
        return out
