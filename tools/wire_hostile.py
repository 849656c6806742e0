"""Hostile telemetry on the wire: what a broken or confused vehicle link feeds the app's MAVLink
parser, injected between a real vehicle and the app.

Two tools, both used with tools/linkfault.py's LinkFaultProxy (so they work in front of the
bundled vehicle and PX4 SITL alike, and the vehicle itself stays honest):

- `WireRewriter`: a downlink transform (LinkFaultProxy(down_transform=...)). Idle it passes
  datagrams through untouched (no parsing); once `start(mode)` is called it decodes each
  datagram's MAVLink frames (pymavlink), rewrites the ones the mode concerns and re-encodes
  them with their original system, component and sequence number:
    "nan_position"   LOCAL_POSITION_NED x = NaN;
    "no_position"    LOCAL_POSITION_NED dropped, everything else passes (an estimator that
                     stopped publishing while the attitude loop runs on);
    "nan_attitude"   ATTITUDE roll = NaN;
    "roll_range"     ATTITUDE roll = 7 rad (outside +-pi: a corrupt field, not a tilt);
    "replay"         every 4th ATTITUDE is followed by a copy of the one sent 0.2 s earlier
                     (timestamps going backwards, as a replaying or reordering radio does);
    "reboot"         every time_boot_ms / time_usec field restarts from 0.1 s at start() and
                     runs on from there, as after an autopilot reboot mid-flight.
- `SecondAutopilot`: a thread that sends HEARTBEAT (PX4, armed, OFFBOARD), ATTITUDE and
  LOCAL_POSITION_NED at 50 Hz with the real vehicle's system and component id, into the
  app's socket (LinkFaultProxy.send_to_app), on its own clock that starts at 0 (a freshly
  booted second autopilot answering to the same id).

Counts: `rewritten` (frames changed), `inserted` (replayed copies), `SecondAutopilot.sent`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from tools.background import BackgroundThread

MODES = ("nan_position", "no_position", "nan_attitude", "roll_range", "replay", "reboot")
#: fields that carry the vehicle's boot clock, per unit (s per count)
_CLOCK_FIELDS = {"time_boot_ms": 1e-3, "time_usec": 1e-6}


@dataclass
class RewriteStats:
    rewritten: int = 0
    inserted: int = 0
    undecodable: int = 0


class WireRewriter:
    """Downlink transform; thread-safe start/stop (read by the proxy's loop thread)."""

    def __init__(self) -> None:
        self.mode: str | None = None
        self.stats = RewriteStats()
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._clock_shift: dict[str, float] = {}  # field -> counts to subtract (reboot)
        self._t_start = 0.0
        self._att_history: deque[tuple[float, bytes]] = deque(maxlen=200)
        self._att_count = 0

    def start(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"wire mode: expected one of {', '.join(MODES)}, got {mode!r}")
        self._t_start = time.monotonic()
        self._clock_shift = {}
        self.mode = mode

    def stop(self) -> None:
        self.mode = None

    # ------------------------------------------------------------------ the transform
    def __call__(self, data: bytes) -> bytes | None:
        mode = self.mode
        if mode is None:
            return data
        try:
            msgs = self._parser.parse_buffer(data) or []
        except mavlink.MAVError:
            self.stats.undecodable += 1
            return data
        if not msgs:
            return data  # not (whole) MAVLink frames: pass as it came
        out = bytearray()
        for m in msgs:
            out += self._rewrite(m, mode)
        return bytes(out) if out else None  # None: every frame in it was dropped

    def _encoder(self, m) -> mavlink.MAVLink:
        key = (m.get_srcSystem(), m.get_srcComponent())
        enc = self._encoders.get(key)
        if enc is None:
            enc = self._encoders[key] = mavlink.MAVLink(None, srcSystem=key[0],
                                                        srcComponent=key[1])
        enc.seq = m.get_seq()
        return enc

    def _pack(self, m) -> bytes:
        self.stats.rewritten += 1
        return m.pack(self._encoder(m), force_mavlink1=False)

    def _rewrite(self, m, mode: str) -> bytes:
        name = m.get_type()
        raw = bytes(m.get_msgbuf())
        if mode == "no_position" and name == "LOCAL_POSITION_NED":
            self.stats.rewritten += 1
            return b""
        if mode == "nan_position" and name == "LOCAL_POSITION_NED":
            m.x = math.nan
            return self._pack(m)
        if mode in ("nan_attitude", "roll_range") and name == "ATTITUDE":
            m.roll = math.nan if mode == "nan_attitude" else 7.0
            return self._pack(m)
        if mode == "replay" and name == "ATTITUDE":
            now = time.monotonic()
            self._att_history.append((now, raw))
            self._att_count += 1
            if self._att_count % 4 == 0:
                old = next((b for t, b in self._att_history if now - t <= 0.2), None)
                if old is not None and old is not raw:
                    self.stats.inserted += 1
                    return raw + old
            return raw
        if mode == "reboot":
            changed = False
            for f, unit in _CLOCK_FIELDS.items():
                if f in m.get_fieldnames():
                    v = getattr(m, f)
                    if f not in self._clock_shift:  # the clock restarts at 0.1 s now
                        self._clock_shift[f] = v - 0.1 / unit
                    setattr(m, f, max(int(v - self._clock_shift[f]), 0))
                    changed = True
            return self._pack(m) if changed else raw
        return raw


class SecondAutopilot(BackgroundThread):
    """A second PX4 with the same system id on the app's link (see the module docs).

    send(data) -> bool puts one datagram on the app's side (LinkFaultProxy.send_to_app);
    sysid/compid: the real vehicle's; position NED m where it claims to hover; rate Hz."""

    def __init__(self, send, sysid: int = 1, compid: int = 1,
                 position: tuple[float, float, float] = (0.0, 0.0, -3.0),
                 rate: float = 50.0) -> None:
        self.send = send
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.position = position
        self.period = 1.0 / rate
        self.sent = 0
        super().__init__("second-autopilot")

    def _run(self) -> None:
        t0 = time.monotonic()
        k = 0
        x, y, z = self.position
        offboard = 6 << 16  # PX4 custom_mode main mode OFFBOARD
        while not self._stop.is_set():
            t = time.monotonic() - t0
            ms = int(t * 1e3)
            msgs = [self.mav.attitude_encode(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                    self.mav.local_position_ned_encode(ms, x, y, z, 0.0, 0.0, 0.0)]
            if k % int(1.0 / self.period) == 0:  # 1 Hz, as PX4
                msgs.append(self.mav.heartbeat_encode(
                    mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                    mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                    offboard, mavlink.MAV_STATE_ACTIVE))
            for m in msgs:
                if self.send(m.pack(self.mav)):
                    self.sent += 1
            k += 1
            self._stop.wait(max(t0 + k * self.period - time.monotonic(), 0.0))
