"""Who is in charge of the vehicle: the authority contract, decided in this one place.

The pilot and the autopilot are always in charge; the app only borrows the vehicle. It holds
authority from the moment it acts on the vehicle (arms it, or the pilot switches to OFFBOARD)
and keeps it only while the vehicle stays in the modes the app itself asked for. The first
HEARTBEAT that shows any other mode (a pilot's RC switch, a ground station, a PX4 failsafe) or
a disarmed vehicle ends it for good: from then on the link refuses every command (mode, land,
arm, disarm, takeoff) and every setpoint (offboard.app.link.mavsdk_link: `_act`, `send_*`), and
the loop only logs. PX4's own rule for external modes (px4-ros2-interface-lib) is the same:
once the vehicle leaves the mode by someone else's hand, the external mode commands nothing.

Thread safety: `on_heartbeat` runs on MAVSDK's receive thread, everything else on the asyncio
loop; one lock guards the state, and `takeover` is replaced (never mutated) once.
"""

from __future__ import annotations

import enum
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass


class Start(str, enum.Enum):
    """How a flight begins. AUTO: the app arms, takes off and switches to OFFBOARD itself (for
    simulators). PILOT: a safety pilot arms, takes off and flips the vehicle to OFFBOARD; the
    app streams hold setpoints until then and never arms or takes off."""

    AUTO = "auto"
    PILOT = "pilot"


class Phase(str, enum.Enum):
    """The control loop's phase (flight.csv column `phase`)."""

    WAIT_PILOT = "wait_pilot"  # pilot start: holding setpoints stream, OFFBOARD is the pilot's
    PRESTREAM = "prestream"    # auto start: setpoints stream before the app asks for OFFBOARD
    TRACKING = "tracking"      # OFFBOARD active, the mission runs (the RMSe window)
    STOPPING = "stopping"      # the app asked to leave OFFBOARD (Hold or Land)
    YIELDED = "yielded"        # someone else took the vehicle: the app only logs


class End(str, enum.Enum):
    """How a run ended; `exit_code` is the process's exit status (documented in `fly --help`)."""

    COMPLETE = "complete"
    FAILSAFE = "failsafe"        # the app's own failsafe left OFFBOARD (Hold / Land)
    LINK_LOST = "link_lost"      # no telemetry: PX4's offboard-loss failsafe owns the vehicle
    TAKEOVER = "takeover"        # the pilot or PX4 took the vehicle (or disarmed it)
    INTERRUPTED = "interrupted"  # SIGINT / SIGTERM
    ERROR = "error"

    @property
    def exit_code(self) -> int:
        return {End.COMPLETE: 0, End.FAILSAFE: 1, End.LINK_LOST: 3, End.TAKEOVER: 4,
                End.INTERRUPTED: 130}.get(self, 1)


class TakeoverKind(str, enum.Enum):
    PILOT = "pilot"                    # a manual mode: an RC switch or a joystick's ground station
    GROUND_STATION = "ground_station"  # an autopilot mode no failsafe message explains
    FAILSAFE = "failsafe"              # PX4's own failsafe (its STATUSTEXT says so)
    DISARMED = "disarmed"              # kill switch, ground station or PX4 disarmed the vehicle


#: PX4 modes a pilot flies with the sticks (commander's manual-control modes)
MANUAL_MODES = frozenset({"MANUAL", "STABILIZED", "ALTCTL", "POSCTL", "ACRO", "RATTITUDE"})
#: modes the autopilot moves on to by itself after the one the app asked for
FOLLOWERS = {"AUTO.TAKEOFF": ("AUTO.LOITER",), "AUTO.LAND": ("AUTO.LOITER",)}
#: a STATUSTEXT at most this old (s) explains a mode change as PX4's failsafe
FAILSAFE_TEXT_AGE = 3.0
#: the failsafe's STATUSTEXT may come after the HEARTBEAT that showed its mode: a takeover no
#: message explained yet is looked at again on HEARTBEATs for this long (s)
REFINE_TIME = 2.0
FAILSAFE_WORDS = ("failsafe", "battery", "geofence", "fence", "connection lost",
                  "control lost", "emergency")


@dataclass(frozen=True)
class Takeover:
    """The end of the app's authority. t: s on the run's clock (Authority.clock), mode the
    autopilot's mode then, reason the STATUSTEXT that explains it (or "")."""

    kind: TakeoverKind
    mode: str
    t: float
    reason: str = ""

    def describe(self) -> str:
        what = {TakeoverKind.PILOT: "pilot took over",
                TakeoverKind.GROUND_STATION: "a ground station or the autopilot took over",
                TakeoverKind.FAILSAFE: "PX4 failsafe took over",
                TakeoverKind.DISARMED: "vehicle disarmed"}[self.kind]
        why = f" ({self.reason})" if self.reason else ""
        return f"{what}: {self.mode} at t = {self.t:.1f} s{why}"


class AuthorityYielded(Exception):
    """The app tried to act on a vehicle it no longer (or not yet) commands."""


class Authority:
    """The app's claim on the vehicle. Life cycle:

    - `claim(mode)`: the app starts acting (auto start: before it arms, with the vehicle's
      current mode; pilot start: when the pilot switched to OFFBOARD);
    - `request(mode)`: before each mode command of the app (AUTO.TAKEOFF, OFFBOARD,
      AUTO.LOITER, AUTO.LAND): until that mode is seen, the mode before it is still accepted
      (PX4 reports the change with its next HEARTBEAT);
    - `on_heartbeat(mode, armed)`: every HEARTBEAT of the autopilot; a mode outside the
      expected set, or a disarm the app did not ask for, is a Takeover;
    - `release()`: the app is done (mission complete, landed): nothing more is expected.

    `may_command()` is the gate the link asks before every command and setpoint."""

    def __init__(self, clock: Callable[[], float] | None = None,
                 texts: Callable[[], Iterable[tuple[float, str]]] | None = None) -> None:
        self._lock = threading.Lock()
        self._clock = clock or time.perf_counter
        self._texts = texts or (lambda: ())
        self.takeover: Takeover | None = None
        self.holding = False
        self._expected: set[str] = set()
        self._pending: str | None = None
        self._disarm_ok = False
        self._any_mode = False  # landed by the app: no mode is a takeover any more
        self.mode: str | None = None
        self.intended: str | None = None  # the newest message's intended mode (CURRENT_MODE only)
        self.armed: bool | None = None
        self.t_mode = -1.0  # perf_counter of the newest HEARTBEAT
        self._t_takeover = -1.0  # perf_counter of the HEARTBEAT that ended authority
        self.listeners: list[Callable[[Takeover], None]] = []

    # --------------------------------------------------------------------------- the app
    def claim(self, mode: str | None = None) -> None:
        with self._lock:
            if self.takeover is not None:
                return
            self.holding = True
            # the mode the app found the vehicle in (not known yet: the next HEARTBEAT's)
            mode = mode or self.mode
            self._expected = {mode} if mode else set()
            self._pending = None

    def request(self, mode: str, disarm: bool = False) -> None:
        """The app is about to command `mode` (disarm: a landing that ends disarmed)."""
        with self._lock:
            if self.takeover is not None or not self.holding:
                return
            if not self._expected and self.mode:
                self._expected = {self.mode}
            self._pending = mode
            self._expected = self._expected | {mode}
            self._disarm_ok = self._disarm_ok or disarm

    def on_ground(self) -> None:
        """The app's landing is down: whatever mode PX4 shows now (it may return to the mode
        the user last chose, OFFBOARD among them, when its own failsafe ends) and its disarm
        are no takeover; the app may still disarm."""
        with self._lock:
            self._any_mode = True
            self._disarm_ok = True

    def release(self) -> None:
        with self._lock:
            self.holding = False
            self._expected = set()

    def may_command(self) -> bool:
        return self.holding and self.takeover is None

    def check(self, what: str) -> None:
        """AuthorityYielded unless the app may act on the vehicle now."""
        if self.takeover is not None:
            raise AuthorityYielded(f"{what}: not sent, {self.takeover.describe()}")
        if not self.holding:
            raise AuthorityYielded(f"{what}: not sent, the app does not command the vehicle")

    # --------------------------------------------------------------------------- the vehicle
    def on_heartbeat(self, mode: str, armed: bool, t_arrival: float | None = None,
                     intended: str | None = None) -> None:
        """mode and armed from a HEARTBEAT (or CURRENT_MODE); intended: CURRENT_MODE's
        intended_custom_mode, the mode last chosen by a user (None: not told). PX4 keeps it
        when its own failsafe moves the vehicle, so mode != intended names PX4."""
        t_arrival = time.perf_counter() if t_arrival is None else t_arrival
        with self._lock:
            was_armed = self.armed
            self.mode, self.armed, self.t_mode = mode, armed, t_arrival
            # per message: a HEARTBEAT's mode may be newer than the last CURRENT_MODE's intention
            self.intended = intended
            if self.takeover is not None:
                fire = self._refined(t_arrival)  # its failsafe message may come late
            elif self.holding:
                fire = self._judge(mode, armed, was_armed)
            else:
                fire = None
            if fire is not None:
                if self.takeover is None:
                    self._t_takeover = t_arrival
                self.takeover = fire
                self.holding = False
        if fire is not None:
            for cb in self.listeners:
                cb(fire)

    def _judge(self, mode: str, armed: bool, was_armed: bool | None) -> Takeover | None:
        """While holding: a Takeover, or None when the vehicle is where the app put it."""
        if self._any_mode:
            return None
        if not self._expected and self._pending is None:
            self._expected = {mode}  # the first mode seen after an unknown claim
        if was_armed and not armed and not self._disarm_ok:
            return Takeover(TakeoverKind.DISARMED, mode, self.clock(), self._explain())
        if mode == self._pending:
            self._expected = {mode, *FOLLOWERS.get(mode, ())}
            self._pending = None
            return None
        if mode in self._expected:
            # the autopilot moving on by itself (takeoff -> hold) narrows nothing
            self._expected |= set(FOLLOWERS.get(mode, ()))
            return None
        return Takeover(self._kind(mode), mode, self.clock(), self._explain(mode))

    def _refined(self, now: float) -> Takeover | None:
        """The takeover again with PX4's failsafe message, if one came just after it."""
        tk = self.takeover
        if tk.kind is TakeoverKind.FAILSAFE or now - self._t_takeover > REFINE_TIME:
            return None
        why = self._explain(tk.mode)
        if not why:
            return None
        return Takeover(TakeoverKind.FAILSAFE, tk.mode, tk.t, why)

    def clock(self) -> float:
        """The run's clock, s (fly sets it to the events clock, so times match events.txt)."""
        return self._clock()

    def set_clock(self, clock: Callable[[], float]) -> None:
        self._clock = clock

    def _explain(self, mode: str | None = None) -> str:
        """PX4's own words for a mode change: a recent failsafe STATUSTEXT, else (CURRENT_MODE)
        an intended mode the vehicle is not in; "" when nothing says it was PX4."""
        if mode is not None and self.intended is not None and self.intended != mode:
            return f"the autopilot's own: the mode chosen last is still {self.intended}"
        now = time.perf_counter()
        for t, text in reversed(list(self._texts())):
            if now - t > FAILSAFE_TEXT_AGE:
                break
            if any(w in text.lower() for w in FAILSAFE_WORDS):
                return text
        return ""

    def _kind(self, mode: str) -> TakeoverKind:
        # PX4 failsafes may end in a manual mode too (COM_OBL_RC_ACT 0: Position): its message
        # (or CURRENT_MODE's intended mode) decides, then the mode
        if self._explain(mode):
            return TakeoverKind.FAILSAFE
        return TakeoverKind.PILOT if mode in MANUAL_MODES else TakeoverKind.GROUND_STATION

    @property
    def expected(self) -> frozenset[str]:
        return frozenset(self._expected)
