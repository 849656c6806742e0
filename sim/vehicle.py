"""The bundled vehicle: plant (sim/plant.py) + PX4-like autopilot (sim/autopilot.py) behind a
MAVLink 2 UDP server that a PX4 client (MAVSDK, QGroundControl, MAVProxy) accepts as PX4 SITL.

One vehicle step (default 4 ms of sim time):
  1. handle every datagram that has arrived (commands are answered at once with COMMAND_ACK;
     setpoints go to the autopilot stamped with the current sim time),
  2. autopilot.update(t, state) -> rotor thrusts (or a wrench) -> plant.step(t, dt) with
     physics substeps at >= 1 kHz (the plant's fixed-step RK4),
  3. wait for the step's deadline (real time / --speed) or for the client's next setpoint
     (--lockstep), still handling datagrams as they arrive,
  4. send the telemetry that is due at the new sim time, STATUSTEXTs, and the 1 Hz HEARTBEAT.

Entry points: `Vehicle(opts).run(stop_event)` (blocking loop), `start_vehicle(opts)` (a thread,
sync context manager), `run_vehicle(opts)` (async context manager around the thread) and
`spawn_vehicle(args)` (a `python -m sim` subprocess, for tests that need real timing without
sharing the GIL with the client). All yield `Endpoints`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import select
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as M

from offboard.airframe import Airframe, load_airframe
from offboard.rotation import dcm_from_quat, quat_from_euler
from sim import streams
from sim.command_log import ReceivedCommand
from sim.mavlink_io import Link, PortInUse
from sim.params import ParamError, load_params

__all__ = ["VehicleOptions", "Endpoints", "Vehicle", "start_vehicle", "run_vehicle",
           "spawn_vehicle", "free_udp_port", "PortInUse"]

FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arm/disarm (PX4)
#: reported by default: the last PX4 release that follows SET_ACTUATOR_CONTROL_TARGET in
#: offboard, which this vehicle does by default (it reported 1.14.3 before while following
#: actuator setpoints, a combination no real PX4 has)
DEFAULT_PX4_VERSION = "1.13.3"
#: PX4 >= this ignores SET_ACTUATOR_CONTROL_TARGET: PX4 commit 27658354da14 (2023-03-06,
#: before the v1.14 branch) removed its handler from src/modules/mavlink/mavlink_receiver.cpp
PX4_NO_ACTUATOR_OFFBOARD = (1, 14)
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
# SET_ATTITUDE_TARGET type_mask bits
ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE = 1, 2, 4
ATT_IGNORE_THRUST, ATT_IGNORE_ATTITUDE = 64, 128
# SET_POSITION_TARGET_LOCAL_NED type_mask bits
POS_IGNORE = 0b111
VEL_IGNORE = 0b111000
YAW_IGNORE = 1 << 10


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (bind port 0, read it back, release it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


@dataclass
class VehicleOptions:
    """How to run one vehicle. Ports: `port_offboard` / `port_gcs` are where the vehicle SENDS
    (the client listens there: udpin://...:port); `local_port_*` are the ports the vehicle binds
    (0 = any free port). None = PX4 SITL defaults for `instance`: offboard 14540+N (local
    14580+N), GCS 14550 (local 18570+N), system id 1+N.

    speed: sim time / wall time (real time = 1). lockstep: advance one step only when a fresh
    setpoint arrived (or after lockstep_timeout s wall), see the module docs. step: vehicle
    step (autopilot + telemetry period), s. physics_rate: plant substep rate, Hz."""

    airframe: str = "paper_hw"
    sim_config: str = "default"
    wind: float | None = None
    seed: int | None = None
    speed: float = 1.0
    lockstep: bool = False
    lockstep_timeout: float = 0.05
    instance: int = 0
    bind: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    port_offboard: int | None = None
    port_gcs: int | None = None
    local_port_offboard: int | None = None
    local_port_gcs: int | None = None
    gcs: bool = True
    params_file: str | None = None
    step: float = 0.004
    physics_rate: float = 1000.0
    quiet: bool = True
    px4_version: str = DEFAULT_PX4_VERSION
    ignore_setpoints: bool = False
    invert_yaw: bool = False

    @property
    def px4_version_tuple(self) -> tuple[int, int, int]:
        """px4_version "MAJOR.MINOR.PATCH" as integers (ValueError with the flag's name)."""
        parts = self.px4_version.split(".")
        try:
            v = tuple(int(x) for x in parts)
        except ValueError:
            v = ()
        if len(v) != 3 or not all(0 <= x <= 255 for x in v):
            raise ValueError(f"--px4-version: expected MAJOR.MINOR.PATCH (e.g. 1.17.0), got "
                             f"{self.px4_version!r}")
        return v  # type: ignore[return-value]

    @classmethod
    def ephemeral(cls, **kw) -> VehicleOptions:
        """Options for tests: free ports everywhere, no GCS link unless asked."""
        kw.setdefault("port_offboard", free_udp_port())
        kw.setdefault("local_port_offboard", 0)
        kw.setdefault("gcs", False)
        if kw.get("gcs"):
            kw.setdefault("port_gcs", free_udp_port())
            kw.setdefault("local_port_gcs", 0)
        return cls(**kw)

    @property
    def system_id(self) -> int:
        return 1 + self.instance

    def validate(self) -> None:
        if not (math.isfinite(self.speed) and 0.01 <= self.speed <= 100.0):
            raise ValueError(f"--speed: expected 0.01..100, got {self.speed:g}")
        if not 0 <= self.instance <= 200:
            raise ValueError(f"--instance: expected 0..200, got {self.instance}")
        if not (0.0005 <= self.step <= 0.05):
            raise ValueError(f"step: expected 0.0005..0.05 s, got {self.step:g}")
        if self.physics_rate < 1.0 / self.step:
            raise ValueError("physics_rate must be >= 1 / step")
        if not self.lockstep_timeout > 0:
            raise ValueError("lockstep timeout must be > 0")
        _ = self.px4_version_tuple  # raises on a malformed version
        for name, lo in (("port_offboard", 1), ("port_gcs", 1), ("local_port_offboard", 0),
                         ("local_port_gcs", 0)):
            p = getattr(self, name)
            if p is not None and not lo <= p <= 65535:
                flag = "--" + name.replace("_", "-")
                raise ValueError(f"{flag}: expected a UDP port {lo}..65535, got {p}")


@dataclass
class Endpoints:
    """Where to reach a running vehicle. offboard_url: MAVSDK form for the client to listen on
    (udpin://host:port). gcs_port: where the GCS stream goes (None without the GCS link)."""

    offboard_url: str
    offboard_port: int
    gcs_port: int | None
    system_id: int
    local_offboard_port: int
    local_gcs_port: int | None
    vehicle: Vehicle | None = None  # in-process only (None for spawn_vehicle)
    process: subprocess.Popen | None = None

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in ("vehicle", "process")}


@dataclass
class StepTiming:
    """Real-time bookkeeping (wall clock: time.perf_counter)."""

    steps: int = 0
    late_steps: int = 0          # step finished after its deadline by more than 1 ms
    max_late: float = 0.0        # s
    max_late_t: float = 0.0      # sim time of the latest step, s
    resyncs: int = 0             # fell > 0.2 s behind: skipped ahead instead of bursting
    lockstep_fresh: int = 0      # lockstep steps released by a fresh setpoint
    lockstep_timeouts: int = 0   # lockstep steps released by the timeout
    #: lockstep steps paced by the wall clock (no setpoint for 0.5 s) after the client's first
    #: setpoint: with the timeouts, the steps the client did not decide once it streamed
    lockstep_self_paced: int = 0
    step_time_sum: float = 0.0   # compute time of the steps (autopilot + plant), s
    step_time_max: float = 0.0
    wall_start: float = 0.0
    wall_end: float = 0.0


def _warm_up(plant_mod, airframe, env) -> None:
    """Step a throwaway plant once so a JIT-compiled plant (numba) compiles before the clock
    starts instead of making the first real-time step ~0.4 s late."""
    try:
        p = plant_mod.Plant(airframe, env, rng_seed=0)
        p.step(0.0, 0.004, rotor_thrust=np.zeros(4))
        p.measurement(0.004)
    except Exception:  # the real plant will report the problem on its first step
        pass


def _load_backend():
    """The plant (sim/plant.py) and the autopilot (sim/autopilot.py)."""
    from sim import autopilot as ap_mod
    from sim import plant as plant_mod

    return ap_mod, plant_mod, "sim.plant + sim.autopilot"


class Vehicle:
    """One simulated PX4 quadrotor with its MAVLink links. Not thread-safe except for the
    small control methods documented as such (pause_telemetry, request_stop)."""

    def __init__(self, opts: VehicleOptions, airframe: Airframe | None = None, env=None) -> None:
        opts.validate()
        self.opts = opts
        self.dt = opts.step
        self.airframe = airframe or load_airframe(opts.airframe)
        ap_mod, plant_mod, self.backend = _load_backend()
        self._ap_mod = ap_mod
        if env is None:
            from sim.environment import load_environment
            env = load_environment(opts.sim_config, wind=opts.wind, seed=opts.seed)
        if hasattr(env, "replace"):
            env = env.replace(ground_contact=True)  # a vehicle starts on (and lands on) ground
        self.env = env
        seed = opts.seed if opts.seed is not None else getattr(getattr(env, "wind", None),
                                                                "seed", 0)
        self.seed = seed  # of the wind's gusts and the sensor noise
        self.plant = plant_mod.Plant(self.airframe, env, rng_seed=seed)
        _warm_up(plant_mod, self.airframe, env)
        self.params = load_params(opts.params_file, hover_thrust=self.airframe.hover_thrust,
                                  overrides=self.airframe.px4_params)
        self.params.values["MAV_SYS_ID"] = float(opts.system_id)
        self.autopilot = ap_mod.Autopilot(self.airframe, self.params.values)
        self.autopilot.ignore_offboard_setpoints = bool(opts.ignore_setpoints)
        self.autopilot.invert_yaw = bool(opts.invert_yaw)
        self.px4_version = opts.px4_version_tuple
        # PX4 >= 1.14 has no SET_ACTUATOR_CONTROL_TARGET handler (see PX4_NO_ACTUATOR_OFFBOARD)
        self.follows_actuator = self.px4_version[:2] < PX4_NO_ACTUATOR_OFFBOARD
        self.sysid = opts.system_id
        self.t = 0.0
        self.home = np.zeros(3)
        self._prev_vel = np.zeros(3)
        self._accel = np.array([0.0, 0.0, -self.airframe.g])
        self._motors: np.ndarray | None = None  # motor commands 0..1 of the last step
        self.links: list[Link] = []
        self.tables: dict[str, streams.StreamTable] = {}
        self.timing = StepTiming()
        self.counters: dict[str, int] = {
            "setpoints": 0, "setpoints_rejected": 0, "setpoints_ignored": 0, "commands": 0,
            "commands_unsupported": 0, "param_sets": 0, "param_sets_rejected": 0, "statustexts": 0}
        #: every COMMAND_LONG / COMMAND_INT handled, in order (sim/command_log.py reads it)
        self.command_log: list[ReceivedCommand] = []
        self._sp_seq = 0
        self._last_sp_wall = -1e9
        self._last_sp: object | None = None
        self._telemetry_paused_until = -1.0
        self._tr = None
        self._tr_step = -1
        self.last_error = ""  # the last exception a message caused (survived), for debugging
        self._stop = threading.Event()
        self._open_links()
        self.ready = threading.Event()

    # --- links -----------------------------------------------------------------------------
    def _open_links(self) -> None:
        o, n = self.opts, self.opts.instance
        host = o.remote_host
        try:
            lo = Link("offboard", o.bind, 14580 + n if o.local_port_offboard is None
                      else o.local_port_offboard,
                      (host, 14540 + n if o.port_offboard is None else o.port_offboard),
                      self.sysid)
            self.links.append(lo)
            self.tables["offboard"] = streams.StreamTable("offboard", self.dt)
            if o.gcs:
                lg = Link("gcs", o.bind, 18570 + n if o.local_port_gcs is None
                          else o.local_port_gcs,
                          (host, 14550 if o.port_gcs is None else o.port_gcs), self.sysid)
                self.links.append(lg)
                self.tables["gcs"] = streams.StreamTable("gcs", self.dt)
        except PortInUse:
            self.close()
            raise

    def endpoints(self) -> Endpoints:
        off = self.links[0]
        gcs = self.links[1] if len(self.links) > 1 else None
        host, port = off.default_remote
        return Endpoints(f"udpin://{host}:{port}", port,
                         gcs.default_remote[1] if gcs else None, self.sysid, off.local_port,
                         gcs.local_port if gcs else None, vehicle=self)

    def close(self) -> None:
        for link in self.links:
            link.close()

    # --- thread-safe controls ----------------------------------------------------------------
    def request_stop(self) -> None:
        self._stop.set()

    def pause_telemetry(self, seconds: float) -> None:
        """Test hook: stop sending all telemetry (and heartbeats) for `seconds` of wall time,
        as if the link had dropped; commands are still received."""
        self._telemetry_paused_until = time.perf_counter() + float(seconds)

    # --- state -----------------------------------------------------------------------------
    def _truth(self):
        """(position, velocity, quaternion, body_rates, on_ground) of the plant, cached for the
        current step (it is read several times per step)."""
        if self._tr is not None and self._tr_step == self.timing.steps:
            return self._tr
        p = self.plant
        self._tr = (np.asarray(p.position, float), np.asarray(p.velocity, float),
                    np.asarray(p.quaternion, float), np.asarray(p.body_rates, float),
                    bool(p.on_ground))
        self._tr_step = self.timing.steps
        return self._tr

    def _vehicle_state(self, meas):
        pos, vel, q, w, on_ground = self._truth()
        VS = self._ap_mod.VehicleState
        mq = quat_from_euler(meas.euler)
        mvel = vel if meas.velocity is None else meas.velocity
        mw = w if meas.body_rates is None else meas.body_rates
        return VS(position=meas.position.copy(), velocity=np.asarray(mvel, float).copy(),
                  quaternion=mq, body_rates=np.asarray(mw, float).copy(), on_ground=on_ground)

    def landed_state(self) -> int:
        """MAV_LANDED_STATE, decided by the autopilot's land detector."""
        return int(self.autopilot.landed_state)

    def system_status(self) -> int:
        ap = self.autopilot
        fs = getattr(ap, "failsafe", False)
        if callable(fs):
            fs = fs()
        if fs:
            return M.MAV_STATE_CRITICAL
        return M.MAV_STATE_ACTIVE if ap.armed else M.MAV_STATE_STANDBY

    def home_ned(self) -> np.ndarray:
        """Home (NED m): where the autopilot armed (PX4 sets home on arming), else the start."""
        h = getattr(self.autopilot, "home", None)
        return self.home if h is None else np.asarray(h, float)

    def snapshot(self) -> streams.Snapshot:
        meas = self._meas
        q = quat_from_euler(meas.euler)
        pos, vel, _, w, _ = self._truth()
        mvel = vel if meas.velocity is None else meas.velocity
        mw = w if meas.body_rates is None else meas.body_rates
        thrust_sp, q_sp, rates_sp = self._attitude_target()
        return streams.Snapshot(
            t=self.t, position=meas.position, velocity=np.asarray(mvel, float), quaternion=q,
            euler=meas.euler, body_rates=np.asarray(mw, float), accel=self._accel,
            armed=bool(self.autopilot.armed), mode=str(self.autopilot.mode),
            landed_state=self.landed_state(), system_status=self.system_status(),
            thrust_sp=thrust_sp, q_sp=q_sp, rates_sp=rates_sp, home_ned=self.home_ned(),
            prearm_ok=bool(getattr(self.autopilot, "prearm_ok", lambda t: True)(self.t)),
            manual_ok=bool(self.autopilot.manual_available(self.t)),
            battery=self.autopilot.battery_reading, motors=self._motors)

    def _attitude_target(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(thrust 0..1, q, body rates rad/s) the autopilot aims at, for ATTITUDE_TARGET."""
        at = getattr(self.autopilot, "attitude_target", None)
        if at is not None:
            return float(at.thrust), np.asarray(at.q, float), np.asarray(at.body_rates, float)
        sp = self._last_sp
        thrust = float(getattr(sp, "thrust", 0.0) or 0.0)
        q = getattr(sp, "q", None)
        rates = getattr(sp, "rates", None)
        return (thrust, np.array([1.0, 0, 0, 0]) if q is None else np.asarray(q, float),
                np.zeros(3) if rates is None else np.asarray(rates, float))

    # --- one step --------------------------------------------------------------------------
    def _physics_step(self) -> None:
        t0 = time.perf_counter()
        state = self._vehicle_state(self._meas)
        cmd = self.autopilot.update(self.t, state)
        self._apply(cmd)
        rt = cmd if isinstance(cmd, np.ndarray) else getattr(cmd, "rotor_thrust", None)
        self._motors = None if rt is None or not self.autopilot.armed else \
            np.asarray(rt, float) / self.airframe.rotor_max_thrust  # SERVO_OUTPUT_RAW
        self.timing.steps += 1  # also invalidates the _truth() cache
        self.t = round(self.t + self.dt, 9)
        self._meas = self.plant.measurement(self.t)
        _, vel, q, _, on_ground = self._truth()
        # specific force in body axes for HIGHRES_IMU: R^T (a - g)
        a = (vel - self._prev_vel) / self.dt
        self._prev_vel = vel.copy()
        R = dcm_from_quat(q)
        self._accel = R.T @ (a - np.array([0.0, 0.0, self.airframe.g]))
        if on_ground:
            self._accel = R.T @ np.array([0.0, 0.0, -self.airframe.g])
        el = time.perf_counter() - t0
        self.timing.step_time_sum += el
        self.timing.step_time_max = max(self.timing.step_time_max, el)

    def _apply(self, cmd) -> None:
        dt = self.dt
        if isinstance(cmd, np.ndarray) and cmd.shape == (4,):
            self.plant.step(self.t, dt, rotor_thrust=cmd)
            return
        rt = getattr(cmd, "rotor_thrust", None)
        if rt is None:
            rt = getattr(cmd, "rotors", None)
        if rt is not None:
            self.plant.step(self.t, dt, rotor_thrust=np.asarray(rt, float))
        else:
            self.plant.step(self.t, dt, thrust=float(cmd.thrust),
                            torque=np.asarray(cmd.torque, float))

    # --- telemetry ---------------------------------------------------------------------------
    def _emit(self) -> None:
        if time.perf_counter() < self._telemetry_paused_until:
            return
        snap = None
        # the texts of this step first: PX4 sends a STATUSTEXT at once and shows the mode it
        # announces at its next 1 Hz HEARTBEAT (measured: "Failsafe activated: entering Hold"
        # 1.2 s before HEARTBEAT said AUTO.LOITER), so a client reads the cause before the mode
        for sev, text in self.autopilot.pop_status_texts():
            self.send_statustext(int(getattr(sev, "value", sev)), str(text))
        # a mode or arming change waits for the next 1 Hz HEARTBEAT, as on PX4: a client that
        # acts on a command's ACK before the HEARTBEAT shows its effect is wrong on PX4 too
        for link in self.links:
            # the wall-clock schedule caps rates during catch-up (not in lockstep: sim time only)
            due = self.tables[link.name].due(
                self.t, None if self.opts.lockstep else time.perf_counter(), self.opts.speed)
            if not due:
                continue
            if snap is None:
                snap = self.snapshot()
            for mid in due:
                link.send(streams.BUILDERS[mid](snap))

    def send_statustext(self, severity: int, text: str) -> None:
        self.counters["statustexts"] += 1
        raw = text.encode("utf-8", "replace")[:50]
        for link in self.links:
            link.send(M.MAVLink_statustext_message(severity, raw))

    # --- incoming ----------------------------------------------------------------------------
    def _poll(self, timeout: float) -> bool:
        """Wait up to `timeout` s for datagrams and handle them; True if any arrived."""
        try:
            r, _, _ = select.select(self.links, [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return False
        for link in r:
            for msg in link.receive():
                try:
                    self._handle(link, msg)
                except Exception as e:  # one bad message must never stop the vehicle
                    link.stats.rx_exceptions += 1
                    self.last_error = f"{msg.get_type()}: {type(e).__name__}: {e}"
        return bool(r)

    def _handle(self, link: Link, msg) -> None:
        t = msg.get_type()
        h = _HANDLERS.get(t)
        if h is not None:
            h(self, link, msg)

    def _setpoint(self, sp) -> None:
        """Hand a decoded setpoint to the autopilot, which validates it (NaN / inf / absurd
        values rejected, slightly out-of-range ones clamped: one set of rules, in
        sim/autopilot.py)."""
        self.counters["setpoints"] += 1
        self._sp_seq += 1
        self._last_sp_wall = time.perf_counter()
        ok = self.autopilot.offboard_setpoint(self.t, sp)
        if ok is False:
            self.counters["setpoints_rejected"] += 1
        else:
            self._last_sp = sp

    def _reject(self) -> None:
        """Refused before decoding (a frame or mask we do not fly)."""
        self.counters["setpoints"] += 1
        self.counters["setpoints_rejected"] += 1

    def on_set_attitude_target(self, link: Link, m) -> None:
        ap = self._ap_mod
        mask = int(m.type_mask)
        rates = np.array([m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate], float)
        ignore = np.array([mask & ATT_IGNORE_ROLL_RATE, mask & ATT_IGNORE_PITCH_RATE,
                           mask & ATT_IGNORE_YAW_RATE], bool)
        rates[ignore] = 0.0
        thrust = float(m.thrust)
        if mask & ATT_IGNORE_THRUST:  # PX4 keeps the previous thrust
            thrust = float(getattr(self._last_sp, "thrust", self.airframe.hover_thrust))
        if mask & ATT_IGNORE_ATTITUDE:
            return self._setpoint(ap.RatesSetpoint(rates=rates, thrust=thrust))
        body = None if ignore.all() else rates
        return self._setpoint(ap.AttitudeSetpoint(q=np.array(m.q, float), thrust=thrust,
                                                  body_rates=body))

    def on_set_actuator_control_target(self, link: Link, m) -> None:
        if not self.follows_actuator:
            # PX4 >= 1.14: no handler at all. The message is not a setpoint, not a proof of
            # life for offboard, and nothing is said about it.
            self.counters["setpoints_ignored"] += 1
            return
        if int(m.group_mlx) != 0:
            return  # PX4 group 0 = flight control; other groups are not flight inputs
        c = np.array(m.controls[:4], float)
        return self._setpoint(self._ap_mod.ActuatorSetpoint(controls=c))

    def on_set_position_target_local_ned(self, link: Link, m) -> None:
        if int(m.coordinate_frame) != M.MAV_FRAME_LOCAL_NED:
            return self._reject()
        mask = int(m.type_mask)
        pos = None if mask & POS_IGNORE == POS_IGNORE else np.array([m.x, m.y, m.z], float)
        vel = None if mask & VEL_IGNORE == VEL_IGNORE else np.array([m.vx, m.vy, m.vz], float)
        yaw = None if mask & YAW_IGNORE else float(m.yaw)
        if pos is None and vel is None:
            return self._reject()
        return self._setpoint(self._ap_mod.PositionSetpoint(position=pos, velocity=vel, yaw=yaw))

    def on_manual_control(self, link: Link, m) -> None:
        """MANUAL_CONTROL (a joystick, from any link, as PX4's mavlink_receiver takes it):
        x, y, r -1000..1000, z 0..1000 -> the autopilot's -1..1 / 0..1 sticks."""
        if int(m.target) not in (0, self.sysid):
            return
        self.counters["manual_control"] = self.counters.get("manual_control", 0) + 1
        self.autopilot.manual_control(self.t, m.x / 1000.0, m.y / 1000.0, m.z / 1000.0,
                                      m.r / 1000.0)

    def on_command_long(self, link: Link, m) -> None:
        if m.target_component not in (0, 1):
            return
        p = [m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7]
        self._command(link, m, int(m.command), p)

    def on_command_int(self, link: Link, m) -> None:
        if m.target_component not in (0, 1):
            return
        p = [m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z]
        self._command(link, m, int(m.command), p)

    def _command(self, link: Link, m, cmd: int, p: list[float]) -> None:
        self.counters["commands"] += 1
        after = []  # messages to send after the ACK
        try:
            result = self._do_command(link, cmd, p, after)
        except Exception as e:  # never leave a client without an answer
            self.counters["command_errors"] = self.counters.get("command_errors", 0) + 1
            self.last_error = f"command {cmd}: {type(e).__name__}: {e}"
            result, after = M.MAV_RESULT_FAILED, []
        self.command_log.append(ReceivedCommand(self.t, m.get_srcSystem(), m.get_srcComponent(),
                                                cmd, tuple(float(v) for v in p), link.name,
                                                int(result)))
        if self._accepts_then_rejects(cmd, p, result):
            link.reply(m, M.MAVLink_command_ack_message(cmd, M.MAV_RESULT_ACCEPTED, 0, 0,
                                                        m.get_srcSystem(),
                                                        m.get_srcComponent()))
        link.reply(m, M.MAVLink_command_ack_message(cmd, result, 0, 0, m.get_srcSystem(),
                                                    m.get_srcComponent()))
        for msg in after:
            link.reply(m, msg)

    def _accepts_then_rejects(self, cmd: int, p: list[float], result: int) -> bool:
        """PX4 v1.17dev SITL (measured, flight.tlog): a DO_SET_MODE to OFFBOARD that commander
        refuses gets COMMAND_ACK ACCEPTED first and TEMPORARILY_REJECTED right after, and
        MAVSDK's offboard start takes the first one as success. Reproduced for a vehicle
        reporting PX4 >= 1.14 (not measured on older PX4)."""
        return (cmd == M.MAV_CMD_DO_SET_MODE and int(p[1]) == streams.PX4_MAIN["OFFBOARD"]
                and result == M.MAV_RESULT_TEMPORARILY_REJECTED
                and self.px4_version[:2] >= PX4_NO_ACTUATOR_OFFBOARD)

    def _result(self, r) -> int:
        name = getattr(r, "name", str(r)).upper()
        return getattr(M, f"MAV_RESULT_{name}", M.MAV_RESULT_FAILED)

    def _do_command(self, link: Link, cmd: int, p: list[float], after: list) -> int:
        ap, now = self.autopilot, self.t
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = abs(p[1] - FORCE_MAGIC) < 0.5
            if p[0] >= 0.5:
                return self._result(ap.arm(now, force=force))
            return self._result(ap.disarm(now, force=force))
        if cmd == M.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return M.MAV_RESULT_DENIED
            mode = streams.mode_from_px4(int(p[1]), int(p[2]))
            if mode is None:
                return M.MAV_RESULT_DENIED
            if mode == "AUTO.TAKEOFF":
                return self._result(ap.takeoff(now))
            if mode == "AUTO.LAND":
                return self._result(ap.land(now))
            return self._result(ap.set_mode(now, mode))
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            alt = None
            if math.isfinite(p[6]):  # PX4: param7 is the AMSL altitude; NaN = MIS_TAKEOFF_ALT
                rel = p[6] - (streams.HOME_ALT - self.home_ned()[2])
                alt = rel if rel > 0 else None
            return self._result(ap.takeoff(now, altitude=alt))
        if cmd == M.MAV_CMD_NAV_LAND:
            return self._result(ap.land(now))
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.tables[link.name].set_interval_us(int(p[0]), p[1], self.t)
            return M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            msg = self._requested(link, int(p[0]), p[1])
            if msg is None:
                return M.MAV_RESULT_DENIED
            after.append(msg)
            return M.MAV_RESULT_ACCEPTED
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            after.append(self.autopilot_version())
            return M.MAV_RESULT_ACCEPTED
        if cmd == M.MAV_CMD_GET_HOME_POSITION:
            after.append(streams.b_home_position(self.snapshot()))
            return M.MAV_RESULT_ACCEPTED
        self.counters["commands_unsupported"] += 1
        return M.MAV_RESULT_UNSUPPORTED

    def _requested(self, link: Link, mid: int, p2: float):
        if mid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self.autopilot_version()
        if mid == M.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            target = int(p2) if math.isfinite(p2) else 0
            iv = self.tables[link.name].interval_us(target)
            return M.MAVLink_message_interval_message(target, iv)
        b = streams.BUILDERS.get(mid)
        if b is None:
            return None
        return b(self.snapshot())

    def autopilot_version(self):
        githash = [0x70, 0x78, 0x34, 0x73, 0x69, 0x6D, 0, 0]  # "px4sim"
        major, minor, patch = self.px4_version
        fw = (major << 24) | (minor << 16) | (patch << 8) | 255  # PX4 encoding, 255 = release
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES, fw, 0, 0, 0, githash, [0] * 8, [0] * 8, 0, 0,
            0x5349_4D00 + self.sysid)

    def on_param_request_list(self, link: Link, m) -> None:
        for i, name in enumerate(self.params.names):
            link.reply(m, self._param_value(name, i))

    def on_param_request_read(self, link: Link, m) -> None:
        idx = int(m.param_index)
        if idx >= 0:
            if idx >= len(self.params):
                return
            name = self.params.names[idx]
        else:
            name = _param_name(m.param_id)
            if name not in self.params.values:
                return  # PX4 stays silent for unknown names; the client times out
        link.reply(m, self._param_value(name, self.params.index(name)))

    def on_param_set(self, link: Link, m) -> None:
        name = _param_name(m.param_id)
        if name not in self.params.values:
            self.counters["param_sets_rejected"] += 1
            return
        self.counters["param_sets"] += 1
        try:
            value = self.params.decode(name, float(m.param_value), int(m.param_type))
            self.params.set(name, value)
        except ParamError as e:
            self.counters["param_sets_rejected"] += 1
            self.send_statustext(M.MAV_SEVERITY_WARNING, f"param {e}"[:50])
        # PX4 answers with the value now in effect (the old one if the set was refused), and
        # tells the other links about a change
        pv = self._param_value(name, self.params.index(name))
        link.reply(m, pv)
        for other in self.links:
            if other is not link:
                other.send(pv)

    def _param_value(self, name: str, index: int):
        spec = self.params.specs[name]
        return M.MAVLink_param_value_message(name.encode(), self.params.encode(name),
                                             spec.mav_type, len(self.params), index)

    def on_file_transfer_protocol(self, link: Link, m) -> None:
        """MAVLink FTP (https://mavlink.io/en/services/ftp.html): this vehicle has no file
        system, so every request is answered at once with a NAK, as PX4's mavlink_ftp.cpp
        answers a path it does not have. Without an answer MAVProxy/QGC wait for their FTP
        timeout before falling back to the PARAM protocol; with FileNotFound they fall back at
        once. Payload header: seq u16, session u8, opcode u8, size u8, req_opcode u8,
        burst_complete u8, padding u8, offset u32, then data."""
        if int(m.target_system) not in (0, self.sysid) or int(m.target_component) not in (0, 1):
            return
        out = _ftp_reply(bytes(m.payload))
        link.reply(m, M.MAVLink_file_transfer_protocol_message(
            0, m.get_srcSystem(), m.get_srcComponent(), list(out.ljust(251, b"\0"))))

    def on_timesync(self, link: Link, m) -> None:
        if int(m.tc1) == 0:
            link.reply(m, M.MAVLink_timesync_message(int(self.t * 1e9), int(m.ts1)))

    # --- the loop -------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None) -> StepTiming:
        """Run until stop is set (or request_stop()). Returns the timing statistics."""
        stop = stop or self._stop
        tm = self.timing
        self._meas = self.plant.measurement(self.t)
        self._prev_vel = self._truth()[1].copy()
        wall0 = time.perf_counter()
        tm.wall_start = wall0
        speed = self.opts.speed
        self._emit()
        self.ready.set()
        while not stop.is_set() and not self._stop.is_set():
            self._poll(0.0)
            self._physics_step()
            if self.opts.lockstep:
                # telemetry of the new step first, then wait for the client's answer to it
                self._emit()
                self._wait_lockstep(stop)
            else:
                deadline = wall0 + self.t / speed
                now = time.perf_counter()
                late = now - deadline
                if late > 0.001:
                    tm.late_steps += 1
                    if late > tm.max_late:
                        tm.max_late, tm.max_late_t = late, self.t
                if late > 0.2:  # suspended or starved: skip ahead instead of bursting
                    tm.resyncs += 1
                    wall0 += late
                while True:
                    remaining = deadline - time.perf_counter()
                    if remaining <= 0 or stop.is_set():
                        break
                    self._poll(remaining)
                self._emit()
        tm.wall_end = time.perf_counter()
        return tm

    def _wait_lockstep(self, stop: threading.Event) -> None:
        """Release the next step when a setpoint newer than the last telemetry arrives, or
        after lockstep_timeout s (wall). While no client streams setpoints (none within the
        last 0.5 s wall), pace at --speed instead, so arming and takeoff are not slowed.
        Only the steps a setpoint released are the client's: the ones before its first
        setpoint, and any after a timeout or a 0.5 s silence (lockstep_timeouts,
        lockstep_self_paced), fall where the wall clock puts them."""
        tm = self.timing
        seq0 = self._sp_seq
        t_start = time.perf_counter()
        streaming = t_start - self._last_sp_wall < 0.5
        if not streaming:
            wait = self.dt / self.opts.speed
            end = t_start + wait
            while not stop.is_set():
                if self._sp_seq != seq0:
                    return
                remaining = end - time.perf_counter()
                if remaining <= 0:
                    break
                self._poll(remaining)
            if seq0 > 0 and not stop.is_set():  # the client streamed before, now quiet
                tm.lockstep_self_paced += 1
            return
        end = t_start + self.opts.lockstep_timeout
        while not stop.is_set():
            if self._sp_seq != seq0:
                tm.lockstep_fresh += 1
                return
            remaining = end - time.perf_counter()
            if remaining <= 0:
                tm.lockstep_timeouts += 1
                return
            self._poll(remaining)

    # --- reporting --------------------------------------------------------------------------
    def stats(self) -> dict:
        tm = self.timing
        wall = (tm.wall_end or time.perf_counter()) - tm.wall_start
        sim = self.t
        rates, achieved = {}, {}
        for name, table in self.tables.items():
            rates[name] = {M.mavlink_map[mid].msgname: round(n / wall, 1) if wall > 0 else 0.0
                           for mid, n in table.sent.items() if n}
            achieved[name] = {M.mavlink_map[mid].msgname: [round(req, 2), round(got, 2)]
                              for mid, (req, got) in table.achieved(self.t).items()}
        return {
            "backend": self.backend, "sim_time": round(sim, 3), "wall_time": round(wall, 3),
            "real_time_factor": round(sim / wall, 3) if wall > 0 else 0.0,
            "steps": tm.steps, "late_steps": tm.late_steps, "max_late_ms": round(
                tm.max_late * 1e3, 2), "max_late_at_s": round(tm.max_late_t, 3),
            "resyncs": tm.resyncs,
            "step_ms_mean": round(tm.step_time_sum / tm.steps * 1e3, 3) if tm.steps else 0.0,
            "step_ms_max": round(tm.step_time_max * 1e3, 3),
            "lockstep_fresh": tm.lockstep_fresh, "lockstep_timeouts": tm.lockstep_timeouts,
            "lockstep_self_paced": tm.lockstep_self_paced,
            "rates_hz_wall": rates, "rates_hz_requested_achieved": achieved,
            "counters": dict(self.counters),
            "links": {lk.name: lk.stats.as_dict() for lk in self.links},
            "autopilot_stats": dict(getattr(self.autopilot, "stats", {}) or {}),
        }

    def summary(self) -> str:
        """One paragraph for the end of `offboard sim`."""
        s = self.stats()
        off = s["rates_hz_requested_achieved"].get("offboard", {})
        fastest = sorted(off.items(), key=lambda kv: -kv[1][0])[:4]
        wall_rates = s["rates_hz_wall"].get("offboard", {})
        top = ", ".join(f"{k} {got:.1f}/{req:g} ({wall_rates.get(k, 0.0):.1f} wall avg)"
                        for k, (req, got) in fastest)
        rx = s["links"].get("offboard", {})
        bad = sum(lk["rx_bad"] + lk["rx_exceptions"] for lk in s["links"].values())
        other = sum(lk["rx_other_system"] for lk in s["links"].values())
        c = s["counters"]
        mode = "lockstep" if self.opts.lockstep else f"speed {self.opts.speed:g}x"
        text = (f"Vehicle {self.sysid} ({s['backend']}, {mode}) ran {s['sim_time']:.2f} s sim "
                f"in {s['wall_time']:.2f} s wall (factor {s['real_time_factor']:.2f}), "
                f"{s['steps']} steps of {self.dt * 1e3:g} ms: {s['late_steps']} late > 1 ms "
                f"(max {s['max_late_ms']:.1f} ms at t = {s['max_late_at_s']:.2f} s), "
                f"{s['resyncs']} resyncs, step compute "
                f"{s['step_ms_mean']:.3f} ms mean / {s['step_ms_max']:.2f} ms max. "
                f"Offboard link rates, achieved/requested Hz in sim time since set: "
                f"{top or 'none'}. Received "
                f"{rx.get('rx_messages', 0)} messages, {c['setpoints']} setpoints "
                f"({c['setpoints_rejected']} rejected), {c['commands']} commands "
                f"({c['commands_unsupported']} unsupported); ignored {bad} bad packets and "
                f"{other} for other systems.")
        if self.opts.lockstep:
            text += (f" Lockstep: {s['lockstep_fresh']} steps released by a setpoint, "
                     f"{s['lockstep_timeouts']} by the timeout, {s['lockstep_self_paced']} "
                     f"paced by the clock after the setpoints stopped.")
        return text


# MAVLink FTP opcodes (requests 0-15, responses 128/129) and NAK error codes (PX4 mavlink_ftp.h)
FTP_ACK, FTP_NAK = 128, 129
FTP_ERR_INVALID_SESSION, FTP_ERR_EOF, FTP_ERR_UNKNOWN_COMMAND = 4, 6, 7
FTP_ERR_FILE_PROTECTED, FTP_ERR_FILE_NOT_FOUND = 9, 10


def _ftp_error(opcode: int, path: bytes) -> int | None:
    """The NAK error for an FTP request to an empty, read-only file system (None: ACK)."""
    if opcode in (0, 2):  # None, ResetSessions
        return None
    if opcode in (1, 5, 7, 15):  # TerminateSession, ReadFile, WriteFile, BurstReadFile
        return FTP_ERR_INVALID_SESSION  # no session can ever be open
    if opcode == 3:  # ListDirectory: the root exists and is empty, nothing else does
        return FTP_ERR_EOF if path.strip(b"/") == b"" else FTP_ERR_FILE_NOT_FOUND
    if opcode in (4, 14):  # OpenFileRO, CalcFileCRC32
        return FTP_ERR_FILE_NOT_FOUND
    if opcode in (6, 8, 9, 10, 11, 12, 13):  # create/remove/write/truncate/rename
        return FTP_ERR_FILE_PROTECTED
    return FTP_ERR_UNKNOWN_COMMAND


def _ftp_reply(req: bytes) -> bytes:
    """The reply payload (unpadded) to the FTP request payload req: ACK or NAK + error code."""
    seq, session, opcode = struct.unpack_from("<HBB", req)
    error = _ftp_error(opcode, req[12:12 + req[4]].split(b"\0", 1)[0])
    if error is None:  # kCmdNone, ResetSessions: PX4 ACKs them (nothing to do)
        return struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, FTP_ACK, 0, opcode,
                           0, 0, 0)
    return struct.pack("<HBBBBBBIB", (seq + 1) & 0xFFFF, session, FTP_NAK, 1, opcode,
                       0, 0, 0, error)


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0].strip()


_HANDLERS = {
    "SET_ATTITUDE_TARGET": Vehicle.on_set_attitude_target,
    "SET_ACTUATOR_CONTROL_TARGET": Vehicle.on_set_actuator_control_target,
    "SET_POSITION_TARGET_LOCAL_NED": Vehicle.on_set_position_target_local_ned,
    "MANUAL_CONTROL": Vehicle.on_manual_control,
    "COMMAND_LONG": Vehicle.on_command_long,
    "COMMAND_INT": Vehicle.on_command_int,
    "PARAM_REQUEST_LIST": Vehicle.on_param_request_list,
    "PARAM_REQUEST_READ": Vehicle.on_param_request_read,
    "PARAM_SET": Vehicle.on_param_set,
    "TIMESYNC": Vehicle.on_timesync,
    "FILE_TRANSFER_PROTOCOL": Vehicle.on_file_transfer_protocol,
}


# --- in-process and subprocess runners ---------------------------------------------------------
@contextlib.contextmanager
def start_vehicle(opts: VehicleOptions | None = None, **kw) -> Iterator[Endpoints]:
    """Run a vehicle in a daemon thread for the duration of the `with` block."""
    opts = opts or VehicleOptions.ephemeral(**kw)
    vehicle = Vehicle(opts)
    stop = threading.Event()
    err: list[BaseException] = []

    def target():
        try:
            vehicle.run(stop)
        except BaseException as e:  # surfaced on exit of the with-block
            err.append(e)
            vehicle.ready.set()

    th = threading.Thread(target=target, name=f"vehicle-{vehicle.sysid}", daemon=True)
    th.start()
    vehicle.ready.wait(10.0)
    try:
        yield vehicle.endpoints()
    finally:
        stop.set()
        th.join(5.0)
        vehicle.close()
    if err:
        raise err[0]


@contextlib.asynccontextmanager
async def run_vehicle(opts: VehicleOptions | None = None, **kw) -> AsyncIterator[Endpoints]:
    """`async with run_vehicle(VehicleOptions(...)) as ep:` (the loop runs in its own thread
    so the client's event loop never starves it)."""
    with start_vehicle(opts, **kw) as ep:
        yield ep


READY_PREFIX = "offboard sim: ready "


@contextlib.contextmanager
def spawn_vehicle(args: list[str] | None = None, timeout: float = 20.0,
                  stderr_path: str | Path | None = None, **kw) -> Iterator[Endpoints]:
    """Start `python -m sim ARGS` in a subprocess (its own GIL, real timing) and yield its
    endpoints once it is ready. Without --port-offboard, a free port is chosen. On exit the
    process gets SIGTERM (its timing summary is in ep.process's stdout/stderr, or in the file
    stderr_path: the vehicle's own account of the run, from its first line to its summary)."""
    args = list(args or [])
    if "--port-offboard" not in args:
        args += ["--port-offboard", str(free_udp_port())]
    if "--local-port-offboard" not in args:
        args += ["--local-port-offboard", "0"]
    if "--port-gcs" not in args and "--no-gcs" not in args:
        args += ["--no-gcs"]
    for k, v in kw.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    err_file = open(stderr_path, "w") if stderr_path is not None else None  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-m", "sim", *args, "--ready-json"],
                            stdout=subprocess.PIPE, text=True, env=env,
                            stderr=subprocess.PIPE if err_file is None else err_file)
    ep = None
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith(READY_PREFIX):
                d = json.loads(line[len(READY_PREFIX):])
                ep = Endpoints(**d, vehicle=None, process=proc)
                break
        if ep is None:
            proc.kill()
            out, errout = proc.communicate(timeout=5)
            if err_file is not None:  # the vehicle wrote its error into the file
                errout = Path(stderr_path).read_text()
            raise RuntimeError(f"vehicle did not start: {errout.strip()[-500:]}")
        yield ep
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        if err_file is not None:
            err_file.close()


def pack_int_param(v: int) -> float:
    """Bytewise INT32 -> float for PARAM_SET from a raw client (what MAVSDK does for PX4)."""
    return struct.unpack("<f", struct.pack("<i", int(v)))[0]


def unpack_int_param(f: float) -> int:
    return struct.unpack("<i", struct.pack("<f", f))[0]

