"""Test helpers for flights with a pilot (tools/pilot.py): a stand-in for the app on the vehicle's
offboard link, for the bundled vehicle and PX4 SITL alike."""

from __future__ import annotations

import math
import threading
import time

from pymavlink.dialects.v20 import common as M

from sim.mavlink_io import RawClient

APP = 245  # the app's system id (MAVSDK's as a ground station)


class App:
    """A stand-in for the app on the offboard link: streams a position setpoint at 20 Hz (wall)
    and sends commands as system 245."""

    def __init__(self, port: int, target_system: int = 1, target=(0.0, 0.0, -3.0)) -> None:
        self.target_system = target_system
        self.client = RawClient(port, sysid=APP, compid=190)
        assert self.client.wait_for("HEARTBEAT", 5.0) is not None
        self.target = target
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            x, y, z = self.target
            with self._lock:
                self.client.send(M.MAVLink_set_position_target_local_ned_message(
                    0, self.target_system, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, x, y, z,
                    0, 0, 0, 0, 0, 0, 0, 0))
                self.client.recv(0.0)
            self._stop.wait(0.05)

    def set_mode(self, main: int, sub: int = 0) -> None:
        with self._lock:
            self.client.send(M.MAVLink_command_long_message(
                self.target_system, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, main, sub, 0, 0, 0, 0))

    def position(self):
        """(x, y, z) m of the newest LOCAL_POSITION_NED, or None."""
        m = self.latest("LOCAL_POSITION_NED")
        return None if m is None else (m.x, m.y, m.z)

    def vehicle_time(self) -> float:
        """The vehicle's clock, s (time_boot of the newest LOCAL_POSITION_NED; nan if none)."""
        m = self.latest("LOCAL_POSITION_NED")
        return float("nan") if m is None else m.time_boot_ms * 1e-3

    def sleep_vehicle(self, seconds: float, timeout: float = 30.0) -> None:
        """Wait `seconds` of the vehicle's clock: PX4 SITL's runs behind the wall clock on a
        host short of CPU (0.65-0.75 x seen here), and its physics with it, so a stick held for
        3 s of wall time moved it a third less."""
        t0, end = self.vehicle_time(), time.monotonic() + timeout
        assert math.isfinite(t0), "no LOCAL_POSITION_NED from the vehicle"
        while self.vehicle_time() - t0 < seconds and time.monotonic() < end:
            time.sleep(0.01)

    def latest(self, msg_type: str):
        with self._lock:
            found = [m for m in self.client.pending if m.get_type() == msg_type]
        return found[-1] if found else None

    def close(self) -> None:
        self._stop.set()
        self._th.join(2.0)
        self.client.close()
