"""The 250 Hz offboard control loop (asyncio).

One cycle, driven by the newest telemetry sample (never a queued stale one):

    wait for a new ATTITUDE + LOCAL_POSITION_NED sample (or a timeout)
      -> Measurement (vehicle time of the sample)        link.measurement()
      -> Reference at mission time                        mission.reference(t - t_track)
      -> controller.update(meas, ref) -> Command          the pure controller core
      -> safety checks (telemetry, command)               offboard.app.safety
      -> setpoint = output.convert(cmd); send it          offboard.app.output -> MAVSDK
      -> timing + log row + dashboard state

Phases (offboard.app.authority.Phase): PRESTREAM (auto start: the controller runs on a hold
reference at the tracking origin, setpoints stream for limits.prestream_time, then the app asks
for OFFBOARD), WAIT_PILOT (pilot start: hold setpoints stream at the measured pose until the
pilot switches to OFFBOARD), TRACKING (mission time runs from the moment OFFBOARD was active),
STOPPING (the app asked for Hold or Land; setpoints stream until the autopilot has left
OFFBOARD), YIELDED (a takeover: the pilot, a ground station or a PX4 failsafe moved the vehicle
out of the modes the app asked for, or disarmed it; the app sends nothing and only logs). The
app's failsafes move to STOPPING with their reason, and act only in PRESTREAM and TRACKING;
link loss ends the loop at once.

Timing per cycle (perf_counter, s): period = interval between consecutive setpoint sends,
compute = send time - wake time, latency = send time - arrival of the ATTITUDE sample used.
"""

from __future__ import annotations

import asyncio
import gc
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from offboard.app.authority import End, Phase, Start, Takeover, TakeoverKind
from offboard.app.link.probe import LinkProbe
from offboard.app.safety import (
    SafetyLimits,
    SafetyMonitor,
    check_estimator,
    check_link_quality,
    position_lost,
)
from offboard.rotation import wrap_angle
from offboard.types import Command, Measurement, Reference

PERIOD = 0.004  # s, the control period (250 Hz)
#: fresh attitude cycles without a new local position before "stale position" may fire (with
#: stale_hold_time: both must be exceeded; PX4 sends ~120 position samples/s, 166-200 attitude)
POS_MISSING_CYCLES = 25
SWITCH_INTERVAL = 0.0005  # s, GIL switch interval while the loop runs
#: Test hook: mission time (s) after which NaN is injected into the controller's thrust.
INJECT_NAN_ENV = "OFFBOARD_INJECT_NAN"


@dataclass
class TimingStats:
    """Per-cycle timing (s) of the cycles that sent a fresh setpoint."""

    period: list[float] = field(default_factory=list)
    compute: list[float] = field(default_factory=list)
    latency: list[float] = field(default_factory=list)
    stale_cycles: int = 0
    first: float = math.nan  # perf_counter of the first and the last fresh cycle's send
    last: float = math.nan

    def add(self, period: float, compute: float, latency: float,
            t_sent: float = math.nan) -> None:
        if math.isfinite(period):
            self.period.append(period)
        self.compute.append(compute)
        self.latency.append(latency)
        if not math.isfinite(self.first):
            self.first = t_sent
        self.last = t_sent

    def rate(self) -> float:
        """Fresh cycles per second over the loop's life, Hz: the rate of usable ATTITUDE
        samples. (1 / mean period is not: stale-hold re-sends shorten the next period.)"""
        span = self.last - self.first
        return (len(self.compute) - 1) / span if span > 0 else 0.0

    def summary(self, nominal: float = PERIOD) -> dict[str, float | int]:
        """p50 / p99 / max |period - nominal|, overruns (period > 2 nominal), latency, ms."""
        per = np.asarray(self.period)
        err = np.abs(per - nominal) * 1e3 if per.size else np.zeros(1)
        lat = np.asarray(self.latency or [0.0]) * 1e3
        comp = np.asarray(self.compute or [0.0]) * 1e3

        def r(x: float) -> float:
            return round(float(x), 3)

        return {
            "cycles": len(self.compute),
            "period_mean_ms": r(per.mean() * 1e3) if per.size else 0.0,
            "period_err_p50_ms": r(np.percentile(err, 50)),
            "period_err_p99_ms": r(np.percentile(err, 99)),
            "period_err_max_ms": r(err.max()),
            "overruns": int(np.sum(per > 2 * nominal)),
            "latency_p50_ms": r(np.percentile(lat, 50)),
            "latency_p99_ms": r(np.percentile(lat, 99)),
            "latency_max_ms": r(lat.max()),
            "compute_p99_ms": r(np.percentile(comp, 99)),
            "stale_cycles": self.stale_cycles,
            "rate_hz": round(self.rate(), 1),
        }


@dataclass
class LoopResult:
    """How the loop ended (End); failsafe: the app's failsafe or link-loss reason; takeover:
    who took the vehicle when end is End.TAKEOVER."""

    end: End
    failsafe: str | None
    timing: dict
    track_start: float | None  # vehicle time s when tracking started
    track_time: float  # s of mission flown
    last_position: np.ndarray | None = None
    takeover: Takeover | None = None


def _retrieve(task: asyncio.Task) -> None:
    """Done callback: mark a background task's exception as seen (the loop reports it)."""
    if not task.cancelled():
        task.exception()


class Trigger:
    """Wakes the loop when both position and attitude delivered a new sample since the last
    cycle, or `grace` s after the first of them (the vehicle sends them back to back)."""

    def __init__(self, link, loop: asyncio.AbstractEventLoop, grace: float = 0.0008) -> None:
        self.link = link
        self.loop = loop
        self.grace = grace
        self._fut: asyncio.Future | None = None
        self._seen = (link.attitude.seq, link.posvel.seq)
        link.listen(loop, self._notify)

    def _notify(self, _name: str) -> None:
        if self._fut is not None and not self._fut.done():
            self._fut.set_result(None)

    async def _sleep_until_notify(self, timeout: float) -> None:
        fut = self.loop.create_future()
        self._fut = fut
        h = self.loop.call_later(max(timeout, 0.0), lambda: fut.done() or fut.set_result(None))
        try:
            await fut
        finally:
            h.cancel()
            self._fut = None

    async def wait(self, timeout: float) -> bool:
        """True when a new attitude sample is there (position fresh or grace over);
        False on timeout (telemetry stale)."""
        t_end = time.perf_counter() + timeout
        first: float | None = None
        while True:
            a, p = self.link.attitude.seq, self.link.posvel.seq
            new_a, new_p = a != self._seen[0], p != self._seen[1]
            now = time.perf_counter()
            if new_a and (new_p or (first is not None and now - first >= self.grace)):
                self._seen = (a, p)
                return True
            if (new_a or new_p) and first is None:
                first = now
            limit = t_end if first is None else min(t_end, first + self.grace)
            if now >= limit:
                if new_a:
                    self._seen = (a, p)
                    return True
                return False
            await self._sleep_until_notify(limit - now)


class SignalFlag:
    """SIGINT / SIGTERM turned into a flag the flight checks (instead of an exception that
    could leave the vehicle in offboard with nobody streaming)."""

    def __init__(self) -> None:
        self.name: str | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def install(self, loop: asyncio.AbstractEventLoop) -> SignalFlag:
        self._loop = loop
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, self._on_signal, sig.name)
            except (NotImplementedError, RuntimeError, ValueError):
                pass
        return self

    def remove(self) -> None:
        if self._loop is None:
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._loop.remove_signal_handler(sig)
            except (NotImplementedError, RuntimeError, ValueError):
                pass
        self._loop = None

    def _on_signal(self, name: str) -> None:
        self.name = self.name or name


class ControlLoop:
    """The 250 Hz loop of one flight. `run()` is the data path, top to bottom.

    start: Start.AUTO (the app asks for OFFBOARD after the pre-stream) or Start.PILOT (the
    loop streams hold setpoints and the mission begins when the pilot switches to OFFBOARD).
    Who is in charge is link.authority's verdict (offboard.app.authority): a takeover moves the
    loop to Phase.YIELDED at once, whatever it was doing."""

    def __init__(self, link, controller, mission, output, limits: SafetyLimits,
                 home: np.ndarray, log=None, on_event: Callable[[str], None] | None = None,
                 on_state: Callable[[dict], None] | None = None,
                 inject_nan_at: float | None = None,
                 signals: SignalFlag | None = None, place_at_start: bool = False,
                 start: Start = Start.AUTO, shadow=None) -> None:
        self.link = link
        self.auth = link.authority
        self.controller = controller
        self.mission = mission
        # a relative mission is (re)placed at the measured pose when offboard becomes active
        self.place_at_start = place_at_start and getattr(mission, "frame", "") == "relative"
        self.output = output
        self.limits = limits
        self.monitor = SafetyMonitor(limits, home)
        self.log = log
        self.on_event = on_event or (lambda msg: None)
        self.on_state = on_state
        env = os.environ.get(INJECT_NAN_ENV)
        self.inject_nan_at = inject_nan_at if inject_nan_at is not None else (
            float(env) if env else None)
        self.timing = TimingStats()
        self.signals = signals or SignalFlag()
        self.start = Start(start)
        #: shadow mode (offboard.app.shadow): a second controller stepped on the same telemetry
        #: and reference, never flown; its `columns` are logged beside the flying controller's
        self.shadow = shadow
        self._shadow_row: tuple[float, ...] | None = None
        self._shadow_off = False  # the shadow raised once: not stepped again
        self.phase = Phase.WAIT_PILOT if self.start is Start.PILOT else Phase.PRESTREAM
        self.failsafe: str | None = None
        self.takeover: Takeover | None = None
        self.stop_task: asyncio.Task | None = None
        self.stop_what = "Hold"  # what leaving offboard asked the autopilot for
        self.t_track: float | None = None  # vehicle time at tracking start
        self.t_mission = 0.0
        self.sq_err = np.zeros(4)  # running sums for the dashboard's RMSe
        self.n_err = 0
        self._t_pre: float | None = None
        self._old_reported = link.out_of_order  # ATTITUDE samples the link dropped as old
        self._pos_seq = link.posvel.seq  # the stale-position check (see _check_sources)
        self._pos_missing_since: float | None = None
        self._pos_missing_cycles = 0
        self._old_t = -math.inf

    @property
    def signal(self) -> str | None:
        return self.signals.name

    # ------------------------------------------------------------------ the loop
    async def run(self) -> LoopResult:
        # MAVSDK's receive threads call into Python for every message and the .tlog writer
        # encodes in a thread; a short GIL switch interval (default 5 ms) bounds how long the
        # loop can wait for the GIL after a native call.
        # Everything allocated so far (libraries, configs) goes to the permanent generation,
        # so the collector's passes during the flight stay short (a full pass took ~26 ms).
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        gc.collect()
        gc.freeze()
        try:
            return await self._run()
        finally:
            gc.unfreeze()
            sys.setswitchinterval(old_switch)

    async def _run(self) -> LoopResult:
        loop = asyncio.get_running_loop()
        link, lim, out, auth = self.link, self.limits, self.output, self.auth
        trigger = Trigger(link, loop)
        t_phase = time.perf_counter()
        offboard_task: asyncio.Task | None = None
        last_sp = out.neutral()  # last safe setpoint (finite, sent)
        last_send = math.nan
        stale_since: float | None = None
        meas: Measurement | None = link.measurement()
        if meas is None:
            raise RuntimeError("ControlLoop.run: no telemetry yet")
        if lim.link_probe_rate > 0:
            link.start_probe(LinkProbe(lim.link_probe_rate, lim.link_window,
                                       lim.link_reply_timeout))
        ref = self._reference(meas)
        self.controller.reset(meas, ref)
        self.on_event("waiting for the pilot: streaming hold setpoints; the mission starts "
                      "when the pilot switches to OFFBOARD" if self.phase is Phase.WAIT_PILOT
                      else "prestream: controller running, streaming setpoints")

        while True:
            # 1. newest telemetry (or a timeout when it is stale)
            fresh = await trigger.wait(PERIOD * 1.5)
            t_wake = time.perf_counter()
            link.send_probe(t_wake)

            # 2. who is in charge, before anything else: after a takeover the app only logs
            if auth.takeover is not None and self.phase is not Phase.YIELDED:
                self._yield(auth.takeover)
            if self.phase is Phase.YIELDED:
                end = self._yielded_cycle(fresh)
                if end is not None:
                    return self._result(end, meas)
                continue
            if self.phase is Phase.WAIT_PILOT:
                if auth.armed is False:  # landed and disarmed without engaging us
                    self._yield(Takeover(TakeoverKind.DISARMED, auth.mode or "?",
                                         auth.clock(), "before the pilot engaged OFFBOARD"))
                    continue
                if self.signal:
                    self.failsafe = f"interrupted ({self.signal})"
                    self.on_event(f"{self.failsafe} while waiting for the pilot: nothing sent")
                    return self._result(End.INTERRUPTED, meas)
            elif self.signal and self.failsafe is None:
                self._to_stopping(f"interrupted ({self.signal})")
            att = link.attitude.sample
            tel_age = link.attitude.age(t_wake)
            if tel_age > lim.link_lost_time:
                self.failsafe = self.failsafe or f"link lost: no telemetry for {tel_age:.1f} s"
                self.on_event(f"LINK LOST: no telemetry for {tel_age:.1f} s; the autopilot's "
                              "offboard-loss failsafe owns the vehicle")
                return self._result(End.LINK_LOST, meas)

            # 3. stale telemetry: re-send the last safe setpoint for stale_hold_time, then
            #    leave offboard and stop streaming (so the autopilot's own offboard-loss
            #    failsafe takes over even if the stop command cannot get through)
            if not fresh or tel_age > lim.stale_cycles * PERIOD:
                self.timing.stale_cycles += 1
                stale_since = stale_since or t_wake
                if t_wake - stale_since <= lim.stale_hold_time:
                    out.send(link, last_sp)
                    last_send = time.perf_counter()
                elif self.phase in (Phase.PRESTREAM, Phase.TRACKING):
                    # say how long the vehicle has been silent (or its samples too late to
                    # use), not only the newest sample's age: under load a late sample can
                    # arrive within the hold and still leave the loop without usable data
                    self._to_stopping(
                        f"stale telemetry: no usable attitude from the vehicle for "
                        f"{t_wake - stale_since + lim.stale_cycles * PERIOD:.2f} s (limit "
                        f"{lim.stale_hold_time:g} s; newest sample {tel_age * 1e3:.0f} ms "
                        "old): link down or vehicle not sending")
                # done once the autopilot confirmed Hold; if the stop command failed (no
                # link), keep waiting: telemetry comes back, or link_lost_time ends the loop
                if self._stop_done():
                    break
                continue
            stale_since = None

            # 4. measurement and phase: who flies, and the mission time
            meas = link.measurement()
            # the vehicle's clock first: after a restart or a jump meas.t means nothing, and
            # the mission clock below must not run on it (a jump read as "mission complete")
            clock_bad = self.monitor.clock.update(meas.t, att.t_arrival)
            if clock_bad is not None and self._app_in_charge():
                self._to_stopping(clock_bad)
            if self.phase is Phase.WAIT_PILOT and auth.mode == "OFFBOARD" and auth.armed:
                auth.claim("OFFBOARD")
                self._engage(meas, f"pilot switched to OFFBOARD at t = {auth.clock():.1f} s: "
                                   "tracking the mission")
            if self.phase is Phase.PRESTREAM and offboard_task is None and \
                    t_wake - t_phase >= lim.prestream_time:
                auth.request("OFFBOARD")
                offboard_task = loop.create_task(link.start_offboard())
                offboard_task.add_done_callback(_retrieve)
                self.on_event("offboard start requested")
            if self.phase is Phase.PRESTREAM and offboard_task is not None and \
                    offboard_task.done():
                if offboard_task.exception() is not None:
                    if auth.takeover is not None:
                        continue  # refused because someone else took over: step 2 says so
                    self.failsafe = f"offboard rejected: {offboard_task.exception()}"
                    self.on_event(self.failsafe)
                    return self._result(End.FAILSAFE, meas)
                self._engage(meas, "OFFBOARD active: tracking the mission")
            if self.phase is Phase.TRACKING:
                self.t_mission = meas.t - self.t_track
                if self.t_mission >= self.mission.duration:
                    self.t_mission = self.mission.duration
                    self.on_event(f"mission complete ({self.t_mission:.1f} s)")
                    self._to_stopping(None)
            ref = self._reference(meas)

            # 5. controller (pure) and the test hook. Waiting for the pilot, the observer starts
            #    afresh every cycle at the measured pose: nothing applies our commands yet, and
            #    the setpoint PX4 flies for the first moments after the pilot's switch must be
            #    a plain hold, not an observer wound up by a vehicle it did not fly
            if self.phase is Phase.WAIT_PILOT:
                self.controller.reset(meas, ref)
            cmd = self.controller.update(meas, ref)
            if self.shadow is not None:
                self._shadow_row = self._step_shadow(meas, ref) \
                    if self.phase is Phase.TRACKING and not self._shadow_off else None
            if self.inject_nan_at is not None and self.phase is Phase.TRACKING and \
                    self.t_mission >= self.inject_nan_at:
                cmd.thrust = math.nan

            # 6. safety (acted on only while the app is in charge), then the setpoint
            tracking = self.phase is Phase.TRACKING
            reason = self.monitor.check_measurement(meas, tracking=tracking)
            reason = reason or self._check_sources(t_wake)
            sp = out.convert(cmd)
            reason = reason or self.monitor.check_command(cmd, sp)
            reason = reason or self.monitor.check_following(
                meas, cmd, link.value("flight_mode"), tracking=tracking)
            if reason is not None and self._app_in_charge():
                self._to_stopping(reason)
            if clock_bad is None and (reason is None or not reason.startswith("nan")):
                if np.all(np.isfinite(sp)):
                    last_sp = sp  # computed from a sample we trust
            out.send(link, last_sp)
            t_sent = time.perf_counter()
            period = t_sent - last_send
            last_send = t_sent
            self.timing.add(period, t_sent - t_wake, t_sent - att.t_arrival, t_sent)

            # 7. log + dashboard
            self._record(meas, ref, cmd, last_sp, period, t_sent - t_wake,
                         t_sent - att.t_arrival)
            if self.stop_task is not None and self.stop_task.done():
                if self.stop_task.exception() is not None:
                    if auth.takeover is not None:
                        continue  # the stop was refused by the gate: step 2 yields
                    self.on_event(f"offboard stop failed: {self.stop_task.exception()}")
                break
        if self.stop_what == "Land":
            # left by Land, not by MAVSDK's offboard stop: end MAVSDK's own re-send too
            self.link.end_setpoint_stream()
        if self.stop_task.exception() is None:
            # both exits (fresh or stale telemetry) come here once the stop is done. Accepted is
            # not obeyed: PX4 in its own failsafe (e.g. Descend after losing position) ACKs the
            # Hold request and stays where it is; the mode it then reports comes with its
            # HEARTBEAT (fly waits for it)
            self.on_event(f"offboard stopped: the autopilot accepted {self.stop_what}")
        return self._result(End.FAILSAFE if self.failsafe else End.COMPLETE, meas)

    def _step_shadow(self, meas: Measurement, ref: Reference) -> tuple[float, ...] | None:
        """The shadow's row; a shadow that fails is switched off (said once): it must never
        end the flight the vehicle's own controller is flying."""
        try:
            return self.shadow.step(meas, ref)
        except Exception as e:  # noqa: BLE001 - any bug in the shadow, not the flight's
            self.on_event(f"shadow failed at mission time {self.t_mission:.2f} s ({e!r}): "
                          "switched off, its columns are NaN from here; the flight goes on")
            self._shadow_off = True
            return None

    # ------------------------------------------------------------------ phases
    def _app_in_charge(self) -> bool:
        """The app's own failsafes act only while the vehicle flies for the app."""
        return self.phase in (Phase.PRESTREAM, Phase.TRACKING) and self.auth.may_command()

    def _reference(self, meas: Measurement) -> Reference:
        """Waiting for the pilot: hold where the vehicle is; else the mission at its time."""
        if self.phase is Phase.WAIT_PILOT:
            return Reference(np.array(meas.position), yaw=float(meas.euler[2]))
        return self.mission.reference(self.t_mission)

    def _engage(self, meas: Measurement, what: str) -> None:
        """OFFBOARD is active (the app's start accepted, or the pilot's switch): track."""
        self.phase, self.t_track = Phase.TRACKING, meas.t
        self.t_mission = 0.0
        if self.place_at_start:
            # x_init of Section 6.4 is where tracking starts, not where the vehicle was before
            # the pre-stream: PX4's Hold wanders 0.1-0.3 m meanwhile (and a pilot flew it)
            self.mission = self.mission.with_origin(meas.position, float(meas.euler[2]))
            self.on_event("mission placed at the tracking start: NED "
                          f"{np.round(meas.position, 2).tolist()}, heading "
                          f"{math.degrees(meas.euler[2]):.1f} deg")
        # until now the autopilot ignored our setpoints: an observer that assumed they were
        # applied has booked their absence as disturbance. Start it afresh.
        self.controller.reset(meas, self.mission.reference(0.0))
        if self.shadow is not None:
            self.shadow.reset(meas, self.mission.reference(0.0))
        self.on_event(what)

    def _to_stopping(self, reason: str | None) -> None:
        """Leave OFFBOARD the app's way: Hold, or Land when the position is lost (PX4 answers
        a Hold without position TEMPORARILY_REJECTED and stays in OFFBOARD, where rates
        setpoints need no position, so its own failsafe would not fire)."""
        land = reason is not None and position_lost(reason) and self.phase is not Phase.STOPPING
        if reason is not None and self.failsafe is None:
            self.failsafe = reason
            self.on_event(f"FAILSAFE {reason}: leaving offboard "
                          f"{'(-> Land: Hold needs a position)' if land else '(-> Hold)'}")
        if self.phase is Phase.STOPPING:
            return
        self.phase = Phase.STOPPING
        self.stop_what = "Land" if land else "Hold"
        self.auth.request("AUTO.LAND" if land else "AUTO.LOITER", disarm=land)
        self.stop_task = asyncio.get_running_loop().create_task(
            self.link.land() if land else self.link.stop_offboard())
        # retrieved even when the loop ends first (link lost: the stop times out in the dead
        # link after we return), so no "exception never retrieved" traceback
        self.stop_task.add_done_callback(_retrieve)

    def _stop_done(self) -> bool:
        return self.stop_task is not None and self.stop_task.done() and \
            self.stop_task.exception() is None

    def _yield(self, takeover: Takeover) -> None:
        """Someone else has the vehicle: say who, send nothing more (the link refuses it too),
        keep logging until the vehicle is disarmed or the user stops the app."""
        when = f" (mission time {self.t_mission:.1f} s)" if self.phase is Phase.TRACKING else ""
        self.phase, self.takeover = Phase.YIELDED, takeover
        self.link.end_setpoint_stream()  # no stale stream to keep offboard available
        self.on_event(f"TAKEOVER {takeover.describe()}{when}: the app yields, sends nothing more "
                      "and keeps logging until the vehicle is disarmed (Ctrl-C ends it sooner)")

    def _yielded_cycle(self, fresh: bool) -> End | None:
        """One cycle after a takeover: log what the vehicle does; End.TAKEOVER when done."""
        self.takeover = self.auth.takeover or self.takeover  # named again by a late message
        if self.auth.armed is False or self.signal:
            why = f"interrupted ({self.signal})" if self.signal else "vehicle disarmed"
            self.on_event(f"{why}: run ends after the takeover")
            return End.TAKEOVER
        if self.link.attitude.age() > self.limits.link_lost_time:
            self.on_event("telemetry lost after the takeover: run ends")
            return End.TAKEOVER
        meas = self.link.measurement() if fresh else None
        if meas is not None:
            self._record(meas, None, None, None, math.nan, 0.0,
                         time.perf_counter() - self.link.attitude.sample.t_arrival)
        return None

    # ------------------------------------------------------------------ helpers
    def _check_sources(self, t_wake: float) -> str | None:
        """Is the telemetry still valid and current (its clock is checked in the loop, before
        the mission time)? The estimator's own verdict (ESTIMATOR_STATUS), and local
        position still arriving (PX4 keeps sending ATTITUDE when LOCAL_POSITION_NED stops;
        the loop runs on attitude)."""
        lim = self.limits
        n_old = self.link.out_of_order
        if n_old != self._old_reported and t_wake - self._old_t >= 5.0:
            # ignored, not a failsafe: the newest sample is still there; said at most every 5 s
            self.on_event(f"telemetry: ignored {n_old - self._old_reported} ATTITUDE sample(s) "
                          "older than the newest (replayed, reordered or duplicated datagrams)")
            self._old_reported, self._old_t = n_old, t_wake
        est = self.link.value("estimator")
        reason = check_estimator(None if est is None else est.flags)
        if reason is None and self.link.probe is not None:
            reason = check_link_quality(self.link.probe.loss(t_wake), lim)
        if reason is None:
            reason = self.monitor.battery.update(t_wake, self.link.value("battery"))
        # counted in fresh cycles, not by the position's age alone: after a host stall both
        # streams resume, and the first attitude may be in before the first position
        seq = self.link.posvel.seq
        if seq != self._pos_seq:
            self._pos_seq, self._pos_missing_since, self._pos_missing_cycles = seq, None, 0
        else:
            self._pos_missing_cycles += 1
            if self._pos_missing_since is None:
                self._pos_missing_since = t_wake
        gap = 0.0 if self._pos_missing_since is None else t_wake - self._pos_missing_since
        if reason is None and gap > lim.stale_hold_time and \
                self._pos_missing_cycles >= POS_MISSING_CYCLES:
            reason = (f"stale position: no local position from the vehicle for {gap:.2f} s "
                      f"while {self._pos_missing_cycles} attitude samples arrived (limit "
                      f"{lim.stale_hold_time:g} s): the autopilot's position estimate stopped")
        return reason

    def _result(self, end: End, meas: Measurement | None) -> LoopResult:
        pos = None if meas is None else np.array(meas.position)
        return LoopResult(end, self.failsafe, self.timing.summary(), self.t_track,
                          self.t_mission, pos, self.takeover)

    def _log_time(self, meas: Measurement) -> float:
        """Log time s: mission time while tracking; before, negative time to the planned
        offboard start (auto start) or NaN (waiting for the pilot: the start is the pilot's);
        after (stopping, yielded), mission time continues past the end. t_vehicle is the
        monotonic column."""
        if self.phase is Phase.PRESTREAM:
            if self._t_pre is None:
                self._t_pre = meas.t
            return meas.t - self._t_pre - self.limits.prestream_time
        if self.phase in (Phase.STOPPING, Phase.YIELDED):
            return math.nan if self.t_track is None else meas.t - self.t_track
        if self.phase is Phase.WAIT_PILOT:
            return math.nan
        return self.t_mission

    def _record(self, meas: Measurement, ref: Reference | None, cmd: Command | None,
                sp: np.ndarray | None, period: float, compute: float, latency: float) -> None:
        """One flight.csv row and dashboard state; after a takeover ref, cmd and sp are None
        (nothing commanded): their columns are NaN."""
        tracking = self.phase is Phase.TRACKING
        ref = ref or _NO_REFERENCE
        cmd = cmd or _NO_COMMAND
        sp = _NO_SETPOINT if sp is None else sp
        e = np.array([*(meas.position - ref.position),
                      wrap_angle(meas.euler[2] - ref.yaw)])
        if tracking and np.all(np.isfinite(e)):
            self.sq_err += e * e
            self.n_err += 1
        phase = self.phase.value
        segment = self.mission.segment_at(self.t_mission) if tracking else phase
        if self.log is not None:
            row = {
                "t": self._log_time(meas),
                "x": meas.position[0], "y": meas.position[1], "z": meas.position[2],
                "xr": ref.position[0], "yr": ref.position[1], "zr": ref.position[2],
                "vxr": ref.velocity[0], "vyr": ref.velocity[1], "vzr": ref.velocity[2],
                "phi": meas.euler[0], "theta": meas.euler[1], "psi": meas.euler[2],
                "psir": ref.yaw, "thrust": cmd.thrust,
                "tau_x": cmd.torque[0], "tau_y": cmd.torque[1], "tau_z": cmd.torque[2],
                "phi_v": cmd.attitude[0], "theta_v": cmd.attitude[1],
                "p_sp": cmd.body_rates[0], "q_sp": cmd.body_rates[1], "r_sp": cmd.body_rates[2],
                "segment": segment,
                "t_vehicle": meas.t,
                **{c: float(v) for c, v in zip(self.output.columns, sp, strict=True)},
                "period_ms": period * 1e3 if math.isfinite(period) else 0.0,
                "compute_ms": compute * 1e3, "latency_ms": latency * 1e3,
                "phase": phase, "failsafe": self.failsafe or "",
            }
            if self.shadow is not None:
                vals = self._shadow_row if tracking and self._shadow_row is not None else \
                    (math.nan,) * len(self.shadow.columns)
                row.update(zip(self.shadow.columns, vals, strict=True))
            self.log.write_row(row)
        if self.on_state is not None:
            self.on_state({
                "phase": phase, "segment": segment, "t": self.t_mission,
                "duration": self.mission.duration,
                "pos": meas.position.tolist(), "ref": ref.position.tolist(),
                "psi": float(meas.euler[2]), "psir": float(ref.yaw),
                "rmse": (np.sqrt(self.sq_err / self.n_err).tolist() if self.n_err else None),
                "thrust": float(cmd.thrust), "torque": cmd.torque.tolist(),
                "period_ms": period * 1e3 if math.isfinite(period) else 0.0,
                "latency_ms": latency * 1e3, "failsafe": self.failsafe,
                "takeover": self.takeover.describe() if self.takeover else None,
                "mode": self.link.value("flight_mode", "?"),
                "link_age_ms": self.link.attitude.age() * 1e3,
            })


_NAN3 = np.full(3, math.nan)
_NO_REFERENCE = Reference(_NAN3, _NAN3, _NAN3, math.nan, math.nan, math.nan)
_NO_COMMAND = Command(math.nan, _NAN3, _NAN3, _NAN3)
_NO_SETPOINT = np.full(4, math.nan)
