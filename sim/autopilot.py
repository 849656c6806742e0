"""The bundled vehicle's PX4-like autopilot logic: arming, modes, offboard, failsafe, loops.

Pure logic, stepped by the vehicle (sim/vehicle.py): no sockets, no clock; every call gets
`now` (s, sim time). Behaviour follows PX4 v1.14 (commander, navigator takeoff/land,
land_detector, mc_pos_control, mc_att_control, mc_rate_control), read from its source and
docs; the code is our own. The inner loops are offboard/control/cascade.py, the same
implementation the "pid" baseline uses. Parameters use PX4 names (config/sim/px4_params.yaml).

What a client sees, and why:
- arm(): DENIED when not landed (PX4 "Arming denied: not landed"), TEMPORARILY_REJECTED when a
  preflight check fails (OFFBOARD without a setpoint stream, AUTO.LAND), ACCEPTED when already
  armed on the ground. disarm(): DENIED in flight unless forced (MAVLink param2 = 21196).
  Auto-disarm: COM_DISARM_LAND s after landing, COM_DISARM_PRFLT s if it never took off.
- set_mode(): unknown / unimplemented modes -> UNSUPPORTED. OFFBOARD is available once one valid
  setpoint arrived within COM_OF_LOSS_T (PX4 commander's offboardCheck.cpp: the newest
  offboard_control_mode younger than COM_OF_LOSS_T; no minimum rate or duration, whatever the
  docs' "proof of life" says). Disarmed, any mode is accepted (PX4's UserModeIntention:
  "always allow mode change while disarmed"): OFFBOARD without a signal is shown, arming is
  then refused (TEMPORARILY_REJECTED, pre-arm check) and no failsafe runs. Armed, OFFBOARD
  without a signal -> TEMPORARILY_REJECTED.
- Offboard loss: no valid setpoint for COM_OF_LOSS_T s while in OFFBOARD -> failsafe by
  COM_OBL_RC_ACT. PX4 v1.14 enum: 0 Position, 1 Altitude, 2 Manual, 3 Return, 4 Land, 5 Hold,
  6 Terminate, 7 Disarm. PX4 first holds for COM_FAIL_ACT_T s, then runs the action. 0-2 (the
  manual modes) switch to POSCTL / ALTCTL / POSCTL at once while a joystick is live and
  return at once without one (PX4 SITL measured: "COM_OBL_RC_ACT 0 without RC -> Return, at
  once", tools/conformance.py); 3 holds, then returns (the failsafe framework below); 4 is
  hold-then-land; 5 holds; 6 and 7 cut the motors. The failsafe latches: it ends when a client
  sets a mode (or lands/disarms), as PX4's "once the action started" behaviour.
- Landed state (EXTENDED_SYS_STATE): ground contact for LNDMC_TRIG_TIME s means landed; lift-off
  clears it at once. Armed and landed in a hold mode, the motors idle (no thrust).
Setpoints with NaN / inf or absurd values are rejected (counted in `stats`, never flown and
not counted as proof of life); slightly out-of-range ones are clamped (counted).

The pilot's side (PX4 main 02e73e3b6f48: commander, failsafe/failsafe.cpp, navigator rtl.cpp and
geofence.cpp, mc_pos_control's position mode; measured on PX4 SITL with tools/pilot.py):
- MANUAL_CONTROL (`manual_control()`) is the joystick. POSCTL / ALTCTL need one that was heard
  within COM_RC_LOSS_T: armed without it -> TEMPORARILY_REJECTED, "Switching to Position is
  currently not available" (measured). Centred sticks (inside MAN_DEADZONE) hold position (and
  altitude) once the vehicle has slowed; sticks command velocity: x forward / y right in the
  heading frame up to MPC_VEL_MANUAL, throttle up to MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN, yaw
  rate up to MPC_MAN_Y_MAX, linear outside the deadzone (PX4 shapes sticks into accelerations
  first). ALTCTL is flown as POSCTL. Landed in POSCTL, throttle up takes off.
- Stick override (commander manualControlCheck, manual_control's MovingDiff): armed, in an auto
  mode (COM_RC_OVERRIDE bit 0) or OFFBOARD (bit 1), a stick moving faster than COM_RC_STICK_OV
  % of full deflection per second (rate low-passed with 0.1 s) switches to POSCTL, "Pilot took
  over using sticks"; not during a failsafe's hold delay nor a battery failsafe. Measured on
  PX4 SITL: centring a stick and switching to Hold within ~0.3 s lands back in POSCTL.
- Manual control lost (once heard, silent for COM_RC_LOSS_T) while armed -> failsafe NAV_RCL_ACT
  (0 none, 1 hold, 2 return, 3 land, 5 terminate, 6 disarm) unless COM_RCL_EXCEPT exempts the
  mode (bit 0 mission, 1 auto modes, 2 offboard).
- Failsafe actions go through PX4's hold delay: return / land first hold COM_FAIL_ACT_T s
  ("Failsafe activated: entering Hold for 5 seconds", AUTO.LOITER), then "Failsafe activated" and
  the action's mode; hold is immediate. A worse cause during the delay upgrades the action.
  A user's mode change ends the failsafe.
- AUTO.RTL: climb to the return altitude (rtl.cpp's cone: within RTL_MIN_DIST of home at least
  distance / tan(RTL_CONE_ANG), at least 2 NAV_ACC_RAD, at most RTL_RETURN_ALT, never below the
  current altitude), fly home at MPC_XY_CRUISE, descend to RTL_DESCEND_ALT, land; texts "RTL:
  start return at A m (R m above destination)" (A AMSL) and "RTL: land at destination".
- Battery (sim/battery.py): "Low battery" / "Critical battery" (CRITICAL) / "Emergency battery
  level" (EMERGENCY) as the warning rises; COM_LOW_BAT_ACT (0 warn, 1 return, 2 land, 3 return at
  critical and land at emergency) picks the failsafe, only for a warning worse than at arming.
- Geofence: farther than GF_MAX_HOR_DIST from home or higher than GF_MAX_VER_DIST above it (0:
  off) -> "Geofence: exceeding maximum distance to Home" / "... maximum altitude above Home" and
  GF_ACTION (0 none, 1 warn, 2 hold, 3 return, 4 terminate, 5 land).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from offboard.airframe import Airframe
from offboard.allocation import Mixer, Normalizer, px4_torque_scale
from offboard.control.cascade import (
    AttitudeController,
    PositionController,
    RateController,
    gains_from_params,
    thrust_to_attitude,
)
from offboard.rotation import euler_from_quat, quat_normalize
from sim.battery import BatteryReading, BatteryWarning, SimBattery
from sim.streams import HOME_ALT

MODES = ("POSCTL", "ALTCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND", "AUTO.RTL")
#: modes that need a live joystick, and the name PX4's refusal uses for each
MANUAL_MODES = {"POSCTL": "Position", "ALTCTL": "Altitude"}
#: MAVLink "force" magic number for arm/disarm (param2 of MAV_CMD_COMPONENT_ARM_DISARM).
FORCE_MAGIC = 21196

# MAV_SEVERITY
EMERGENCY, ALERT, CRITICAL, ERROR, WARNING, NOTICE, INFO = range(7)


class CommandResult(enum.IntEnum):
    """MAV_RESULT values a COMMAND_ACK carries."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class FailsafeAction(enum.IntEnum):
    """What a failsafe does, in PX4's order of severity (failsafe/framework.h Action)."""

    NONE = 0
    WARN = 1
    HOLD = 5
    RTL = 6
    LAND = 7
    DISARM = 9
    TERMINATE = 10


class RtlPhase(enum.Enum):
    CLIMB = "climb"
    RETURN = "return"
    DESCEND = "descend"
    LAND = "land"


#: NAV_RCL_ACT (PX4 gcs_connection_loss_failsafe_mode) -> action
_RCL_ACTION = {1: FailsafeAction.HOLD, 2: FailsafeAction.RTL, 3: FailsafeAction.LAND,
               5: FailsafeAction.TERMINATE, 6: FailsafeAction.DISARM}
#: GF_ACTION (PX4 geofence_violation_action) -> action
_GF_ACTION = {1: FailsafeAction.WARN, 2: FailsafeAction.HOLD, 3: FailsafeAction.RTL,
              4: FailsafeAction.TERMINATE, 5: FailsafeAction.LAND}
_BATTERY_TEXT = {BatteryWarning.LOW: (2, "Low battery"),
                 BatteryWarning.CRITICAL: (2, "Critical battery"),
                 BatteryWarning.EMERGENCY: (0, "Emergency battery level")}


def battery_action(com_low_bat_act: int, warning: BatteryWarning) -> FailsafeAction:
    """PX4 Failsafe::fromBatteryWarningActParam: 0 warn, 1 return, 2 land, 3 return at critical
    and land at emergency; a low warning only warns."""
    if warning <= BatteryWarning.LOW:
        return FailsafeAction.WARN if warning == BatteryWarning.LOW else FailsafeAction.NONE
    if com_low_bat_act == 1:
        return FailsafeAction.RTL
    if com_low_bat_act == 2:
        return FailsafeAction.LAND
    if com_low_bat_act == 3:
        return (FailsafeAction.RTL if warning == BatteryWarning.CRITICAL
                else FailsafeAction.LAND)
    return FailsafeAction.WARN


def deadzone(v: float, dz: float) -> float:
    """A stick value -1..1 through a deadzone, rescaled outside it (0 inside, +-1 at the ends).
    PX4's position mode also shapes the sticks into accelerations (StickAccelerationXY); this
    vehicle maps them to velocity linearly."""
    v = min(max(v, -1.0), 1.0)
    dz = min(max(dz, 0.0), 0.99)
    return 0.0 if abs(v) <= dz else (v - math.copysign(dz, v)) / (1.0 - dz)


@dataclass
class ManualInput:
    """MANUAL_CONTROL scaled: x forward, y right, r yaw clockwise in -1..1; z throttle 0..1."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.5
    r: float = 0.0


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


# --------------------------------------------------------------------------------------------
# Offboard setpoints (already decoded from MAVLink, SI units, NED / FRD)


@dataclass
class RatesSetpoint:
    """Body rates (p, q, r) rad/s FRD and normalised collective thrust 0..1."""

    rates: np.ndarray
    thrust: float


@dataclass
class AttitudeSetpoint:
    """Attitude q (w, x, y, z) body -> NED, thrust 0..1, optional body-rate feedforward rad/s."""

    q: np.ndarray
    thrust: float
    body_rates: np.ndarray | None = None


@dataclass
class ActuatorSetpoint:
    """Normalised controls (roll, pitch, yaw in [-1, 1], thrust in [0, 1]) -> Normalizer."""

    controls: np.ndarray


@dataclass
class PositionSetpoint:
    """Position m and/or velocity m/s (NED), yaw rad (None: keep the current heading)."""

    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    yaw: float | None = None


@dataclass
class VehicleState:
    """Truth (or estimate) the autopilot flies on: NED m, m/s; q (w, x, y, z); FRD rad/s."""

    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    body_rates: np.ndarray
    on_ground: bool


@dataclass
class RotorCommand:
    """Autopilot output. rotor_thrust (4,) N per rotor (Mixer, saturated); thrust N and
    torque (3,) N m: the wrench those rotors produce (use either, not both)."""

    rotor_thrust: np.ndarray
    thrust: float
    torque: np.ndarray


@dataclass
class AttitudeTarget:
    """What the loops aim at this step (ATTITUDE_TARGET): q (w, x, y, z), rates rad/s, 0..1."""

    q: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    body_rates: np.ndarray = field(default_factory=lambda: np.zeros(3))
    thrust: float = 0.0


# Absurdity limits for offboard setpoints: beyond them a setpoint is rejected, inside the small
# band beyond the legal range it is clamped.
_THRUST_CLAMP_BAND = 0.05  # thrust in [-0.05, 1.05] is clamped to [0, 1]
_CONTROL_CLAMP_BAND = 0.05  # torque controls within 1.05 are clamped to [-1, 1]
_RATE_ABSURD = 50.0  # rad/s
_POS_ABSURD = 1.0e4  # m
_VEL_ABSURD = 100.0  # m/s
_TAKEOFF_ACCEL = 1.0  # m/s^2, acceleration of the takeoff ramp


class Autopilot:
    """PX4-like vehicle logic. See the module docstring for the behaviour.

    Autopilot(airframe, params): params is a live dict of PX4 names -> values (the vehicle's
    parameter store); names missing from it take the defaults of config/sim/px4_params.yaml.
    Read-only views for telemetry: mode, armed, landed, landed_state, home, failsafe,
    attitude_target, stats.
    """

    def __init__(self, airframe: Airframe, params: dict[str, float] | None = None) -> None:
        self.airframe = airframe
        self.params: dict[str, float] = {} if params is None else params
        self._defaults = _default_params(airframe)
        self.mixer = Mixer(airframe)
        self.normalizer = Normalizer(airframe)
        self.max_thrust = airframe.max_total_thrust
        self._gain_key: tuple | None = None
        self._gains_checked = -math.inf
        self._build_loops()

        # PX4 boots into Hold: commander's UserModeIntention starts at NAVIGATION_STATE_AUTO_LOITER
        self.mode = "AUTO.LOITER"
        self.armed = False
        self.landed = True
        self.home: np.ndarray | None = None
        self.failsafe: str | None = None
        self.attitude_target = AttitudeTarget()
        #: test hook: in OFFBOARD, take the setpoints (they keep offboard alive) but fly as
        #: AUTO.LOITER does, holding where offboard started: a vehicle that silently does
        #: not follow the app (what the app's not-following check must catch)
        self.ignore_offboard_setpoints = False
        #: test hook: in OFFBOARD, fly body-rate setpoints with the yaw rate's sign flipped (a
        #: reversed yaw: props on the wrong motors, a yaw-direction misconfiguration): the
        #: heading runs away while roll and pitch follow (the app's heading check must catch it)
        self.invert_yaw = False
        self.stats: dict[str, int] = {"setpoints": 0, "rejected": 0, "rejected_nonfinite": 0,
                                      "rejected_range": 0, "clamped": 0}
        self._texts: list[tuple[int, str]] = []
        self._state: VehicleState | None = None
        self._last_t: float | None = None
        # offboard stream
        self._sp: object | None = None
        self._sp_t = -math.inf
        self._sp_yaw: float | None = None  # heading held when a PositionSetpoint has no yaw
        # mode internals
        self._hold_pos: np.ndarray | None = None
        self._hold_yaw = 0.0
        self._tko_target: np.ndarray | None = None
        self._tko_z_sp = 0.0
        self._tko_v = 0.0  # climb speed of the takeoff ramp, m/s (positive up)
        self._t_armed = -math.inf
        self._taken_off = False
        self._ground_since: float | None = None
        self._landed_since = 0.0
        self._fs_t0 = 0.0
        self._fs_land_pending = False
        # pilot's side: joystick, failsafes with PX4's hold delay, RTL, battery, geofence
        self.manual: ManualInput | None = None
        self._stick_rate = np.zeros(4)  # filtered stick rates x, y, throttle, r (1/s)
        self._manual_t = -math.inf
        self._manual_lost = False  # the loss has been acted on (until heard again)
        self._man_hold_xy: np.ndarray | None = None  # POSCTL locked point (None: flying sticks)
        self._man_hold_z: float | None = None
        self._fs_pending: tuple[float, FailsafeAction, str] | None = None  # (t due, action, why)
        self._fs_action = FailsafeAction.NONE  # the action now running (mode of a failsafe)
        self.battery = SimBattery(self.param)
        self.battery_reading: BatteryReading = self.battery.update(0.0, False)
        self._bat_warned = BatteryWarning.NONE
        self._bat_at_arming = BatteryWarning.NONE
        self._gf_breached = False
        self._rtl_phase = RtlPhase.CLIMB
        self._rtl_alt = 0.0  # m above home
        self._rtl_sp = np.zeros(3)

    # ---------------------------------------------------------------------------- parameters
    def param(self, name: str) -> float:
        """Current value of a PX4 parameter (live dict first, then the default table)."""
        v = self.params.get(name)
        return float(self._defaults[name] if v is None else v)

    def _build_loops(self) -> None:
        names = [n for n in self._defaults if n.startswith(("MPC_", "MC_"))]
        key = tuple(self.param(n) for n in names)
        if key == self._gain_key:
            return
        merged = {n: self.param(n) for n in names}
        pos, att, rate = gains_from_params(merged)
        if self._gain_key is None:
            self.pos_ctl = PositionController(pos, self.airframe.g)
            self.att_ctl = AttitudeController(att)
            # N m per unit of rate-loop output as PX4's allocator gives it (not the hover
            # authority): the same MC_*RATE_* gains then mean the same loop as on PX4
            self.rate_ctl = RateController(rate, px4_torque_scale(self.airframe))
        else:  # PARAM_SET changed a gain: keep the loops' state, swap the gains
            self.pos_ctl.gains = pos
            self.att_ctl.gains = att
            self.rate_ctl.gains = rate
        self._gain_key = key

    # ------------------------------------------------------------------------------ commands
    def arm(self, now: float, force: bool = False) -> CommandResult:
        if not force and not self.landed:
            self._text(CRITICAL, "Arming denied: already armed" if self.armed
                       else "Arming denied: not landed")
            return CommandResult.DENIED
        if self.armed:
            return CommandResult.ACCEPTED
        if not force:
            if self.mode == "OFFBOARD" and not self.offboard_available(now):
                self._text(CRITICAL, "Arming denied: Resolve system health failures first")
                return CommandResult.TEMPORARILY_REJECTED
            if self.mode == "AUTO.LAND":
                self._text(CRITICAL, "Arming denied: not possible in Land mode")
                return CommandResult.TEMPORARILY_REJECTED
        self.armed = True
        self._t_armed = now
        self._bat_at_arming = self.battery_reading.warning
        self._bat_warned = self.battery_reading.warning
        self._gf_breached = False
        self._taken_off = False
        self._landed_since = now
        if self._state is not None:
            self.home = self._state.position.copy()
            self._hold_pos = self._state.position.copy()
            self._hold_yaw = float(euler_from_quat(self._state.quaternion)[2])
        self._reset_loops()
        self._text(INFO, "Armed by external command")
        return CommandResult.ACCEPTED

    def disarm(self, now: float, force: bool = False) -> CommandResult:
        if not self.armed:
            return CommandResult.ACCEPTED
        if not force and not self.landed:
            self._text(CRITICAL, "Disarming denied: not landed")
            return CommandResult.DENIED
        self._disarm("Disarmed by external command")
        return CommandResult.ACCEPTED

    def set_mode(self, now: float, mode: str) -> CommandResult:
        if mode not in MODES:
            self._text(CRITICAL, f"Mode {mode} not supported by this vehicle")
            return CommandResult.UNSUPPORTED
        if mode == "OFFBOARD" and self.armed and not self.offboard_available(now):
            self._text(CRITICAL, "Switching to Offboard is currently not available")
            return CommandResult.TEMPORARILY_REJECTED
        if mode in MANUAL_MODES and self.armed and not self.manual_available(now):
            # measured on PX4 SITL: POSCTL without a joystick is refused, the mode stays
            self._text(CRITICAL, f"Switching to {MANUAL_MODES[mode]} is currently not available")
            return CommandResult.TEMPORARILY_REJECTED
        if mode == "AUTO.RTL":
            self._enter("AUTO.RTL")
            return CommandResult.ACCEPTED
        if mode == "AUTO.TAKEOFF":
            return self.takeoff(now)
        if mode == "AUTO.LAND":
            return self.land(now)
        self._enter(mode)
        return CommandResult.ACCEPTED

    def takeoff(self, now: float, altitude: float | None = None) -> CommandResult:
        """Climb to `altitude` m above home (default MIS_TAKEOFF_ALT) at MPC_TKO_SPEED, then
        AUTO.LOITER. Accepted while disarmed too (PX4 switches mode; the climb starts on arm)."""
        if altitude is None or not math.isfinite(altitude):
            altitude = self.param("MIS_TAKEOFF_ALT")
        if altitude <= 0:
            return CommandResult.DENIED
        self._enter("AUTO.TAKEOFF")
        st = self._state
        base = (self.home if self.home is not None and self.armed
                else st.position if st is not None else np.zeros(3))
        here = st.position if st is not None else base
        self._tko_target = np.array([here[0], here[1], base[2] - float(altitude)])
        if st is not None and not self.landed:
            # already flying: climb (never descend) to the takeoff altitude
            self._tko_target[2] = min(self._tko_target[2], here[2])
        self._tko_z_sp = here[2]
        self._tko_v = 0.0
        return CommandResult.ACCEPTED

    def land(self, now: float) -> CommandResult:
        self._enter("AUTO.LAND")
        return CommandResult.ACCEPTED

    def offboard_setpoint(self, now: float, sp: object) -> bool:
        """Receive one offboard setpoint; returns False (and counts it) if rejected."""
        clean = self._validate(sp)
        if clean is None:
            self.stats["rejected"] += 1
            return False
        self.stats["setpoints"] += 1
        if not isinstance(clean, PositionSetpoint) or not isinstance(self._sp, PositionSetpoint):
            self._sp_yaw = None
        self._sp = clean
        self._sp_t = now
        return True

    def manual_control(self, now: float, x: float, y: float, z: float, r: float) -> None:
        """One MANUAL_CONTROL sample, scaled: x forward, y right, r yaw in -1..1, z throttle
        0..1 (0.5 centre). Out-of-range or non-finite axes are clamped / centred."""
        def clean(v: float, lo: float, centre: float) -> float:
            v = float(v)
            return centre if not math.isfinite(v) else min(max(v, lo), 1.0)

        new = ManualInput(clean(x, -1.0, 0.0), clean(y, -1.0, 0.0), clean(z, 0.0, 0.5),
                          clean(r, -1.0, 0.0))
        old, dt = self.manual, now - self._manual_t
        self.manual = new
        self._manual_t = now
        self._manual_lost = False
        if old is None or not 0 <= dt < 1.0:
            self._stick_rate = np.zeros(4)
            return
        # two samples handled in the same vehicle step (a burst after a host stall) are still
        # a stick movement: PX4's loop would see them a fraction of a millisecond apart
        dt = max(dt, 1e-3)
        # PX4's MovingDiff: the stick rate (1/s, throttle as -1..1) through a 0.1 s low-pass
        rate = np.array([new.x - old.x, new.y - old.y, 2 * (new.z - old.z), new.r - old.r]) / dt
        self._stick_rate += dt / (dt + 0.1) * (rate - self._stick_rate)
        if np.any(np.abs(self._stick_rate) > 0.01 * self.param("COM_RC_STICK_OV")):
            self._stick_override(now)

    def _stick_override(self, now: float) -> None:
        bits = int(self.param("COM_RC_OVERRIDE"))
        if not self.armed or self.landed or not (
                (self.mode.startswith("AUTO.") and bits & 1)
                or (self.mode == "OFFBOARD" and bits & 2)):
            return
        if self._fs_pending is not None or self._fs_land_pending or (
                self.failsafe is not None and self.failsafe.startswith("battery")):
            return  # PX4: no stick takeover in a hold delay, nor of a battery reaction
        self._enter("POSCTL")
        self._text(INFO, "Pilot took over using sticks")

    def manual_available(self, now: float) -> bool:
        """A joystick sample arrived less than COM_RC_LOSS_T s ago."""
        return now - self._manual_t < self.param("COM_RC_LOSS_T")

    def offboard_available(self, now: float) -> bool:
        """PX4's offboard check: a valid setpoint arrived less than COM_OF_LOSS_T s ago."""
        return self._sp is not None and now - self._sp_t < self.param("COM_OF_LOSS_T")

    def prearm_ok(self, now: float) -> bool:
        """SYS_STATUS pre-arm health bit: False while arming would be refused by a check
        (OFFBOARD without a signal, AUTO.LAND), as PX4 reports its arming checks there."""
        if self.armed:
            return True
        if self.mode == "OFFBOARD":
            return self.offboard_available(now)
        return self.mode != "AUTO.LAND"

    def pop_status_texts(self) -> list[tuple[int, str]]:
        """(MAV_SEVERITY, text) since the last call, for STATUSTEXT."""
        out, self._texts = self._texts, []
        return out

    @property
    def landed_state(self) -> LandedState:
        if not self.armed or self.landed:
            return LandedState.ON_GROUND
        if self.mode == "AUTO.TAKEOFF":
            return LandedState.TAKEOFF
        if self.mode == "AUTO.LAND" or (self.mode == "AUTO.RTL"
                                        and self._rtl_phase == RtlPhase.LAND):
            return LandedState.LANDING
        return LandedState.IN_AIR

    # ------------------------------------------------------------------------------- stepping
    def update(self, now: float, state: VehicleState) -> RotorCommand:
        """One autopilot step at time now (s): detectors, failsafe, mode logic, loops."""
        dt = 0.0 if self._last_t is None else min(max(now - self._last_t, 0.0), 0.05)
        self._last_t = now
        first = self._state is None
        self._state = state
        if first:
            self.landed = bool(state.on_ground)
            self._hold_pos = state.position.copy()
            self._hold_yaw = float(euler_from_quat(state.quaternion)[2])
        if now - self._gains_checked >= 0.1 or now < self._gains_checked:
            self._gains_checked = now  # PARAM_SET takes effect within 0.1 s
            self._build_loops()
        self._detect_land(now, state)
        self._auto_disarm(now)
        self._check_offboard(now)
        self._check_manual(now)
        self.battery_reading = self.battery.update(now, self.armed)
        self._check_battery(now)
        self._check_geofence(now, state)
        self._run_pending_failsafe(now)
        if not self.armed:
            self._reset_loops()
            self.attitude_target = AttitudeTarget(q=np.asarray(state.quaternion, float).copy())
            return RotorCommand(np.zeros(4), 0.0, np.zeros(3))
        thrust, torque = self._control(dt, state)
        if state.on_ground:
            # PX4 resets the integrators while (maybe) landed: the ground holds the vehicle, so
            # any error would only wind up and kick at lift-off
            self.pos_ctl.reset_integral()
            self.rate_ctl.reset_integral()
        f = self.mixer.wrench_to_rotors(thrust, torque)
        t_out, tau_out = self.mixer.rotors_to_wrench(f)
        self._saturation = (tau_out + 1e-9 < torque, tau_out - 1e-9 > torque)
        return RotorCommand(f, t_out, tau_out)

    # ---------------------------------------------------------------------------- internals
    def _text(self, severity: int, text: str) -> None:
        self._texts.append((severity, text))

    def _reset_loops(self) -> None:
        self.pos_ctl.reset()
        self.att_ctl.reset()
        self.rate_ctl.reset()
        self._saturation = (np.zeros(3, bool), np.zeros(3, bool))

    def _disarm(self, why: str) -> None:
        self.armed = False
        self._fs_land_pending = False
        self._reset_loops()
        self._text(INFO, why)

    def _enter(self, mode: str) -> None:
        """Switch mode on a user's (or failsafe's) request; a user request ends a failsafe."""
        st = self._state
        if st is not None:
            if mode == "AUTO.TAKEOFF":
                self._hold_yaw = float(euler_from_quat(st.quaternion)[2])  # climb on the heading
            elif mode in ("POSCTL", "ALTCTL", "AUTO.LOITER", "AUTO.LAND"):
                self._hold_pos = st.position.copy()
                if mode == "AUTO.LOITER" and self.mode == "AUTO.TAKEOFF" and (
                        self._tko_target is not None):
                    self._hold_pos = self._tko_target.copy()  # loiter at the takeoff point
                self._hold_yaw = float(euler_from_quat(st.quaternion)[2])
        if mode == "OFFBOARD" and self.mode != "OFFBOARD":
            self._sp_yaw = None
            if st is not None:  # only flown with ignore_offboard_setpoints
                self._hold_pos = st.position.copy()
                self._hold_yaw = float(euler_from_quat(st.quaternion)[2])
        if mode in MANUAL_MODES:
            self._man_hold_xy = None
            self._man_hold_z = None
        if mode == "AUTO.RTL":
            self._start_rtl()
        self.mode = mode
        self.failsafe = None
        self._fs_land_pending = False
        self._fs_pending = None
        self._fs_action = FailsafeAction.NONE

    def _detect_land(self, now: float, st: VehicleState) -> None:
        if self.landed:
            if not st.on_ground:
                self.landed = False
                self._ground_since = None
                if self.armed:
                    self._taken_off = True
            return
        if st.on_ground:
            if self._ground_since is None:
                self._ground_since = now
            if now - self._ground_since >= self.param("LNDMC_TRIG_TIME"):
                self.landed = True
                self._landed_since = now
                if self.armed:
                    self._text(INFO, "Landing detected")
        else:
            self._ground_since = None

    def _auto_disarm(self, now: float) -> None:
        if not (self.armed and self.landed):
            return
        if self.mode == "AUTO.TAKEOFF" and self._tko_target is not None and not self._taken_off:
            return  # the takeoff is spooling up
        timeout = self.param("COM_DISARM_LAND") if self._taken_off else self.param(
            "COM_DISARM_PRFLT")
        if timeout > 0 and now - max(self._landed_since, self._t_armed) > timeout:
            self._disarm("Disarmed by landing" if self._taken_off
                         else "Disarmed by auto preflight disarming")
            if self.mode in ("AUTO.LAND", "AUTO.RTL"):
                self._enter("AUTO.LOITER")  # PX4 returns to hold after an autonomous landing

    def _check_offboard(self, now: float) -> None:
        # disarmed, OFFBOARD without a signal is only the user's intention: PX4 runs no failsafe
        if (self.mode == "OFFBOARD" and self.armed
                and now - self._sp_t > self.param("COM_OF_LOSS_T")):
            self._offboard_lost(now)
        elif self._fs_land_pending and now - self._fs_t0 >= self.param("COM_FAIL_ACT_T"):
            self._fs_land_pending = False
            reason = self.failsafe
            self._enter("AUTO.LAND")
            self.failsafe = reason
            self._text(CRITICAL, "Failsafe: no offboard signal, landing")

    def _offboard_lost(self, now: float) -> None:
        act = int(self.param("COM_OBL_RC_ACT"))
        reason = "offboard signal lost"
        if act in (6, 7):
            self._enter("AUTO.LOITER")
            self.failsafe = reason
            if self.armed:
                self._disarm("Failsafe: no offboard signal, " + (
                    "terminating" if act == 6 else "disarming"))
            return
        if self.armed and act in (0, 1, 2):
            if self.manual_available(now):
                self._text(CRITICAL, "Failsafe activated")
                self._enter("ALTCTL" if act == 1 else "POSCTL")
                self.failsafe = reason
            else:
                self._start_failsafe_action(FailsafeAction.RTL, reason)
            return
        if self.armed and act == 3:
            self._failsafe(now, reason, FailsafeAction.RTL)
            return
        self._enter("AUTO.LOITER")
        self.failsafe = reason
        delay = self.param("COM_FAIL_ACT_T")
        if act == 5 or not self.armed:
            self._text(CRITICAL, "Failsafe activated: no offboard signal, holding")
            return
        self._fs_t0 = now
        self._fs_land_pending = True
        self._text(CRITICAL,
                   f"Failsafe activated: no offboard signal, holding, land in {delay:g} s")
        if delay <= 0:
            self._check_offboard(now)

    # ------------------------------------------------------ pilot's side: failsafes, RTL
    def _check_manual(self, now: float) -> None:
        if self.manual is None or self._manual_lost or self.manual_available(now):
            return
        self._manual_lost = True
        if not self.armed:
            return
        except_mask = int(self.param("COM_RCL_EXCEPT"))
        exempt = ((self.mode.startswith("AUTO.") and except_mask & 2)
                  or (self.mode == "OFFBOARD" and except_mask & 4))
        act = _RCL_ACTION.get(int(self.param("NAV_RCL_ACT")), FailsafeAction.NONE)
        if not exempt:
            self._failsafe(now, "manual control lost", act)

    def _check_battery(self, now: float) -> None:
        w = self.battery_reading.warning
        if not self.armed or w <= self._bat_warned:
            return
        self._bat_warned = w
        sev, text = _BATTERY_TEXT[w]
        self._text(sev, text)
        act_param = int(self.param("COM_LOW_BAT_ACT")) if w > self._bat_at_arming else 0
        self._failsafe(now, f"battery {w.name.lower()}", battery_action(act_param, w))

    def _check_geofence(self, now: float, st: VehicleState) -> None:
        if not self.armed or self.home is None:
            return
        d = st.position - self.home
        hor, ver = self.param("GF_MAX_HOR_DIST"), self.param("GF_MAX_VER_DIST")
        out_hor = hor > 0 and math.hypot(d[0], d[1]) >= hor
        out_ver = ver > 0 and -d[2] >= ver
        if not (out_hor or out_ver):
            self._gf_breached = False
            return
        if self._gf_breached:
            return
        self._gf_breached = True
        self._text(CRITICAL, "Geofence: exceeding maximum distance to Home" if out_hor
                   else "Geofence: exceeding maximum altitude above Home")
        act = _GF_ACTION.get(int(self.param("GF_ACTION")), FailsafeAction.NONE)
        self._failsafe(now, "geofence breached", act)

    def _failsafe(self, now: float, why: str, action: FailsafeAction) -> None:
        """Run a failsafe action as PX4's framework does (see the module docstring)."""
        if action <= FailsafeAction.WARN or not self.armed:
            return
        if action in (FailsafeAction.DISARM, FailsafeAction.TERMINATE):
            self._enter("AUTO.LOITER")
            self.failsafe = why
            self._text(CRITICAL, "Failsafe activated")
            self._disarm("Disarmed by failsafe")
            return
        if self._fs_pending is not None:  # already holding before an action: the worse wins
            t_due, pending, _ = self._fs_pending
            if action > pending:
                self._fs_pending = (t_due, action, why)
            return
        if action <= self._fs_action:
            return  # that or worse is already running
        delay = self.param("COM_FAIL_ACT_T")
        if action == FailsafeAction.HOLD or delay <= 0 or self.landed:
            self._start_failsafe_action(action, why)
            return
        self._enter("AUTO.LOITER")
        self.failsafe = why
        self._fs_pending = (now + delay, action, why)
        self._text(CRITICAL, f"Failsafe activated: entering Hold for {int(delay)} seconds")

    def _run_pending_failsafe(self, now: float) -> None:
        if self._fs_pending is not None and now >= self._fs_pending[0]:
            _, action, why = self._fs_pending
            self._start_failsafe_action(action, why)

    def _start_failsafe_action(self, action: FailsafeAction, why: str) -> None:
        mode = {FailsafeAction.HOLD: "AUTO.LOITER", FailsafeAction.RTL: "AUTO.RTL",
                FailsafeAction.LAND: "AUTO.LAND"}[action]
        self._text(CRITICAL, "Failsafe activated")
        self._enter(mode)
        self.failsafe = why
        self._fs_action = action

    def _start_rtl(self) -> None:
        st = self._state
        if st is None:
            return
        home = self.home if self.home is not None else st.position
        dist = float(math.hypot(*(st.position[:2] - home[:2])))
        alt_now = float(home[2] - st.position[2])
        self._rtl_alt = self.rtl_altitude(dist, alt_now)
        self._rtl_phase = RtlPhase.CLIMB
        self._rtl_sp = st.position.copy()
        self._hold_yaw = float(euler_from_quat(st.quaternion)[2])
        amsl = HOME_ALT - float(home[2]) + self._rtl_alt
        self._text(INFO, f"RTL: start return at {int(amsl)} m ({int(self._rtl_alt)} m above "
                         "destination)")

    def rtl_altitude(self, dist: float, alt_now: float) -> float:
        """Return altitude m above home for a multicopter at `dist` m from home, `alt_now` m up
        (PX4 RTL::computeReturnAltitude with a cone)."""
        ret_max = self.param("RTL_RETURN_ALT")
        acc = self.param("NAV_ACC_RAD")
        cone = self.param("RTL_CONE_ANG")
        if cone <= 0:
            return max(alt_now, ret_max)
        alt = ret_max
        if dist <= acc:
            alt = 2.0 * dist
        else:
            if dist <= self.param("RTL_MIN_DIST"):
                alt = min(dist / math.tan(math.radians(min(max(cone, 1.0), 89.0))), alt)
            alt = max(alt, 2.0 * acc)
        return min(max(alt, alt_now), max(ret_max, alt_now))

    def _rtl(self, dt: float, st: VehicleState, q: np.ndarray) -> tuple[float, np.ndarray]:
        home = self.home if self.home is not None else st.position
        z_ret = float(home[2]) - self._rtl_alt
        ph = self._rtl_phase
        vel_ff = None
        if ph == RtlPhase.CLIMB:
            sp = np.array([self._rtl_sp[0], self._rtl_sp[1], z_ret])
            if abs(st.position[2] - z_ret) < self.param("NAV_MC_ALT_RAD"):
                self._rtl_phase = RtlPhase.RETURN
                self._rtl_sp = sp
        elif ph == RtlPhase.RETURN:
            # a carrot moving home at MPC_XY_CRUISE (PX4 flies the leg at cruise speed)
            to_home = home[:2] - self._rtl_sp[:2]
            d = float(np.linalg.norm(to_home))
            v = self.param("MPC_XY_CRUISE")
            step = min(d, v * dt)
            if d > 1e-9:
                self._rtl_sp[:2] += to_home / d * step
                vel_ff = np.array([*(to_home / d * (v if d > v * dt else 0.0)), 0.0])
            self._rtl_sp[2] = z_ret
            sp = self._rtl_sp.copy()
            if d < 1e-6 and math.hypot(*(st.position[:2] - home[:2])) < self.param("NAV_ACC_RAD"):
                self._rtl_phase = RtlPhase.DESCEND
                self._text(INFO, "RTL: land at destination")
        elif ph == RtlPhase.DESCEND:
            z_desc = float(home[2]) - min(self.param("RTL_DESCEND_ALT"), self._rtl_alt)
            sp = np.array([home[0], home[1], z_desc])
            if st.position[2] >= z_desc - self.param("NAV_MC_ALT_RAD"):
                self._rtl_phase = RtlPhase.LAND
        else:
            sp = np.array([home[0], home[1], math.nan])
            vel_ff = np.array([0.0, 0.0, self.param("MPC_LAND_SPEED")])
        return self._position(dt, st, q, sp, vel_ff, self._hold_yaw)

    def _manual_flight(self, dt: float, st: VehicleState, q: np.ndarray
                       ) -> tuple[float, np.ndarray]:
        """POSCTL: sticks -> velocity (heading frame), centred -> hold (see module docstring)."""
        m = self.manual or ManualInput()
        dz = self.param("MAN_DEADZONE")
        fwd, right = deadzone(m.x, dz), deadzone(m.y, dz)
        up, yaw_in = deadzone(2.0 * m.z - 1.0, dz), deadzone(m.r, dz)
        self._hold_yaw += yaw_in * math.radians(self.param("MPC_MAN_Y_MAX")) * dt
        self._hold_yaw = math.atan2(math.sin(self._hold_yaw), math.cos(self._hold_yaw))
        vmax = self.param("MPC_VEL_MANUAL")
        c, s = math.cos(self._hold_yaw), math.sin(self._hold_yaw)
        vn, ve = (c * fwd - s * right) * vmax, (s * fwd + c * right) * vmax
        vd = -up * (self.param("MPC_Z_VEL_MAX_UP") if up > 0 else self.param("MPC_Z_VEL_MAX_DN"))
        pos = np.full(3, math.nan)
        vel = np.array([vn, ve, vd])
        if fwd == 0.0 and right == 0.0:
            # PX4 brakes first and locks the position once slow (MPC_HOLD_MAX_XY)
            if self._man_hold_xy is None and math.hypot(*st.velocity[:2]) < self.param(
                    "MPC_HOLD_MAX_XY"):
                self._man_hold_xy = st.position[:2].copy()
            if self._man_hold_xy is not None:
                pos[:2] = self._man_hold_xy
        else:
            self._man_hold_xy = None
        if up == 0.0:
            if self._man_hold_z is None and abs(st.velocity[2]) < self.param("MPC_HOLD_MAX_Z"):
                self._man_hold_z = float(st.position[2])
            if self._man_hold_z is not None:
                pos[2] = self._man_hold_z
        else:
            self._man_hold_z = None
        return self._position(dt, st, q, pos, vel, self._hold_yaw)

    # ------------------------------------------------------------------------------ control
    def _control(self, dt: float, st: VehicleState) -> tuple[float, np.ndarray]:
        """Thrust N and torque N m for the current mode."""
        q = quat_normalize(st.quaternion)
        yaw = float(euler_from_quat(q)[2])
        mode = self.mode
        if mode == "OFFBOARD" and self.ignore_offboard_setpoints:
            return self._position(dt, st, q, self._hold_pos, None, self._hold_yaw)
        if mode == "OFFBOARD":
            sp = self._sp
            if isinstance(sp, ActuatorSetpoint):
                thrust, torque = self.normalizer.from_actuator(sp.controls)
                self.attitude_target = AttitudeTarget(q, st.body_rates.copy(),
                                                      float(sp.controls[3]))
                return thrust, torque
            if isinstance(sp, RatesSetpoint):
                rates = sp.rates * np.array([1.0, 1.0, -1.0]) if self.invert_yaw else sp.rates
                return self._rates(dt, st, q, rates, sp.thrust)
            if isinstance(sp, AttitudeSetpoint):
                rates = self.att_ctl.update(q, sp.q)
                if sp.body_rates is not None:
                    rates = rates + sp.body_rates
                return self._rates(dt, st, sp.q, rates, sp.thrust)
            if isinstance(sp, PositionSetpoint):
                if sp.yaw is not None:
                    yaw_sp = sp.yaw
                else:
                    if self._sp_yaw is None:
                        self._sp_yaw = yaw
                    yaw_sp = self._sp_yaw
                return self._position(dt, st, q, sp.position, sp.velocity, yaw_sp)
            return self._idle(st, q)
        throttle_up = (mode in MANUAL_MODES and self.manual is not None
                       and deadzone(2.0 * self.manual.z - 1.0, self.param("MAN_DEADZONE")) > 0)
        if self.landed and not (mode == "AUTO.TAKEOFF" and self._tko_target is not None
                                ) and not throttle_up:
            return self._idle(st, q)
        if mode == "AUTO.TAKEOFF":
            return self._takeoff(dt, st, q)
        if mode == "AUTO.LAND":
            pos_sp = np.array([self._hold_pos[0], self._hold_pos[1], math.nan])
            vel = np.array([0.0, 0.0, self.param("MPC_LAND_SPEED")])
            return self._position(dt, st, q, pos_sp, vel, self._hold_yaw)
        if mode == "AUTO.RTL":
            return self._rtl(dt, st, q)
        if mode in MANUAL_MODES:
            return self._manual_flight(dt, st, q)
        # AUTO.LOITER holds a point
        return self._position(dt, st, q, self._hold_pos, None, self._hold_yaw)

    def _idle(self, st: VehicleState, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Armed on the ground: motors at idle, loops reset (PX4 spools, it does not climb)."""
        self._reset_loops()
        self.attitude_target = AttitudeTarget(q, np.zeros(3), 0.0)
        return 0.0, np.zeros(3)

    def _takeoff(self, dt: float, st: VehicleState, q: np.ndarray) -> tuple[float, np.ndarray]:
        tgt = self._tko_target
        speed = self.param("MPC_TKO_SPEED")
        # The altitude setpoint follows a trapezoidal climb: accelerate at a = 1 m/s^2 to the
        # takeoff speed, brake so that v <= sqrt(2 a d) at distance d; its velocity and
        # acceleration are fed forward. A stand-in for PX4's jerk-limited takeoff ramp.
        a = _TAKEOFF_ACCEL
        remaining = max(self._tko_z_sp - tgt[2], 0.0)
        v_goal = min(speed, math.sqrt(2.0 * a * remaining))
        v_old = self._tko_v
        v = min(max(v_goal, v_old - a * dt), v_old + a * dt)
        self._tko_v = v
        self._tko_z_sp = max(self._tko_z_sp - v * dt, tgt[2])
        ramping = self._tko_z_sp > tgt[2]
        if not ramping:
            self._tko_v = v = 0.0
        pos_sp = np.array([tgt[0], tgt[1], self._tko_z_sp])
        vel_ff = np.array([0.0, 0.0, -v])
        acc_ff = np.array([0.0, 0.0, -(v - v_old) / dt if dt > 0 and ramping else 0.0])
        if not ramping and abs(st.position[2] - tgt[2]) < self.param("NAV_MC_ALT_RAD"):
            self._enter("AUTO.LOITER")
            self._text(INFO, "Takeoff complete, holding")
        return self._position(dt, st, q, pos_sp, vel_ff, self._hold_yaw, acc_ff)

    def _position(self, dt, st, q, pos_sp, vel_sp, yaw_sp, acc_ff=None
                  ) -> tuple[float, np.ndarray]:
        thr = self.pos_ctl.update(dt, st.position, st.velocity, pos_sp, vel_sp, acc_ff)
        q_sp, collective = thrust_to_attitude(thr, yaw_sp)
        rates = self.att_ctl.update(q, q_sp)
        return self._rates(dt, st, q_sp, rates, collective)

    def _rates(self, dt, st, q_sp, rates_sp, thrust_n) -> tuple[float, np.ndarray]:
        sat_pos, sat_neg = self._saturation
        torque = self.rate_ctl.update(dt, st.body_rates, rates_sp, sat_pos, sat_neg)
        self.attitude_target = AttitudeTarget(np.asarray(q_sp, float), np.asarray(rates_sp),
                                              float(thrust_n))
        return float(thrust_n) * self.max_thrust, torque

    def _validate(self, sp: object) -> object | None:
        """A clean copy of a setpoint, or None (counted) if it must not be flown."""

        def bad(kind: str) -> None:
            self.stats["rejected_" + kind] += 1

        def thrust_ok(t) -> float | None:
            t = float(t)
            if not math.isfinite(t):
                return bad("nonfinite")
            if not -_THRUST_CLAMP_BAND <= t <= 1 + _THRUST_CLAMP_BAND:
                return bad("range")
            if not 0.0 <= t <= 1.0:
                self.stats["clamped"] += 1
            return min(max(t, 0.0), 1.0)

        def vec(v, n, limit: float | None = None) -> np.ndarray | None:
            """n finite values, each |x| <= limit if given; else counted and None."""
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (n,):
                return bad("range")
            if not np.all(np.isfinite(a)):
                return bad("nonfinite")
            if limit is not None and np.any(np.abs(a) > limit):
                return bad("range")
            return a.copy()

        try:
            if isinstance(sp, RatesSetpoint):
                r = vec(sp.rates, 3, _RATE_ABSURD)
                if r is None:
                    return None
                t = thrust_ok(sp.thrust)
                if t is None:
                    return None
                lim = self.att_ctl.gains.rate_max
                if np.any(np.abs(r) > lim):
                    self.stats["clamped"] += 1
                    r = np.clip(r, -lim, lim)
                return RatesSetpoint(r, t)
            if isinstance(sp, AttitudeSetpoint):
                qv = vec(sp.q, 4)
                if qv is None:
                    return None
                n = float(np.linalg.norm(qv))
                if not 0.9 <= n <= 1.1:
                    return bad("range")
                t = thrust_ok(sp.thrust)
                if t is None:
                    return None
                br = None
                if sp.body_rates is not None:
                    br = vec(sp.body_rates, 3, _RATE_ABSURD)
                    if br is None:
                        return None
                return AttitudeSetpoint(qv / n, t, br)
            if isinstance(sp, ActuatorSetpoint):
                c = vec(sp.controls, 4)
                if c is None:
                    return None
                if np.any(np.abs(c[:3]) > 1 + _CONTROL_CLAMP_BAND):
                    return bad("range")
                t = thrust_ok(c[3])
                if t is None:
                    return None
                if np.any(np.abs(c[:3]) > 1):
                    self.stats["clamped"] += 1
                c[:3] = np.clip(c[:3], -1, 1)
                c[3] = t
                return ActuatorSetpoint(c)
            if isinstance(sp, PositionSetpoint):
                p = v = None
                if sp.position is None and sp.velocity is None:
                    return bad("range")
                if sp.position is not None:
                    p = vec(sp.position, 3, _POS_ABSURD)
                    if p is None:
                        return None
                if sp.velocity is not None:
                    v = vec(sp.velocity, 3, _VEL_ABSURD)
                    if v is None:
                        return None
                yaw = None
                if sp.yaw is not None:
                    yaw = float(sp.yaw)
                    if not math.isfinite(yaw):
                        return bad("nonfinite")
                return PositionSetpoint(p, v, yaw)
        except (TypeError, ValueError):
            return bad("range")
        return bad("range")  # not a setpoint type we know


def _default_params(airframe: Airframe) -> dict[str, float]:
    """Defaults of every parameter the autopilot reads (config/sim/px4_params.yaml, with
    MPC_THR_HOVER seeded from the airframe), through the vehicle's parameter loader."""
    from sim.params import load_params

    return dict(load_params(hover_thrust=airframe.hover_thrust,
                            overrides=airframe.px4_params).values)
