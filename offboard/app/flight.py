"""One flight of a mission on a MAVLink vehicle through MAVSDK: fly(FlyOptions) -> FlightResult,
what `offboard fly` (offboard/commands/fly.py), demo, compare, campaign and the tests run.

Sequence (each step is an event with its time, in events.txt, the dashboard and stderr):
connect -> wait for a healthy position estimate -> telemetry at 250 Hz, then by --start:
  pilot (default): wait for the pilot to arm and take off -> stream hold setpoints -> the
    pilot switches to OFFBOARD -> run the mission placed where that happened -> Hold (or land
    with --at-end land); the pilot lands;
  auto (simulators): arm -> take off to mission.start_altitude -> settle -> pre-stream
    setpoints (> 1 s) -> start offboard -> run the mission -> Hold -> land -> disarm.
Failsafes: see offboard/app/safety.py. Who is in charge: offboard/app/authority.py (a mode change
the app did not ask for, or a disarm, ends the app's authority for the rest of the run).

Exit codes and the command line: offboard/commands/fly.py.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import json
import math
import os
import sys
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from offboard.app.authority import AuthorityYielded, End, Start, Takeover
from offboard.app.output import OUTPUTS, make_output
from offboard.config import REPO_ROOT, ConfigError
from offboard.control.factory import FLIGHT_CONTROLLERS as CONTROLLERS

TELEMETRY_HZ = 250.0


class RateLookahead(str, enum.Enum):
    """Where the rates output's body-rate lookahead t_r comes from (offboard.lookahead)."""

    AUTOPILOT = "autopilot"  # fitted to the autopilot's own MC_*RATE_* gains at connect
    GAINS = "gains"  # the gains file's rate_lookahead as written


class AtEnd(str, enum.Enum):
    """What the app asks for once the mission is complete."""

    HOLD = "hold"  # the pilot lands (a pilot start's default)
    LAND = "land"  # the app lands and disarms (an auto start's default)


@dataclass
class FlyOptions:
    """Everything one flight needs. Paths or bare names (resolved in config/ and missions/).

    The defaults here are the `offboard fly` command's: its parser takes them from these
    fields (fly_default), and tests/unit/test_fly_defaults.py compares the two."""

    url: str
    mission: str = "hold_circle_hold"
    controller: str = "ehgo-rls-di"
    # rates: PX4 v1.14+ ignores SET_ACTUATOR_CONTROL_TARGET in offboard
    output: str = "rates"
    airframe: str = "paper_hw"
    gains: str | None = None
    safety: str = "default"
    log_dir: str | None = None
    connect_timeout: float = 10.0
    inject_nan_at: float | None = None
    echo_events: bool = True  # print events to stderr (off when the dashboard shows them)
    tlog: bool = True  # write flight.tlog (the raw MAVLink traffic)
    fc_log: bool = True  # download the flight controller's ULog after landing (flight.ulg)
    title: str = ""
    # rates output: where t_r comes from
    rate_lookahead: RateLookahead = RateLookahead.AUTOPILOT
    # who arms, takes off and engages OFFBOARD (offboard.app.authority.Start): the pilot by default
    start: Start = Start.PILOT
    # after the mission; None: the start's default (AtEnd)
    at_end: AtEnd | None = None
    # shadow mode (offboard.app.shadow): this controller runs beside PX4's own (px4-native,
    # position output), never flown, its commands logged; None: no shadow
    shadow: str | None = None

    def end_action(self) -> AtEnd:
        if self.at_end is not None:
            return AtEnd(self.at_end)
        return AtEnd.HOLD if Start(self.start) is Start.PILOT else AtEnd.LAND


def fly_default(name: str):
    """FlyOptions' default for the field `name`: the one definition the CLI uses too."""
    return FlyOptions.__dataclass_fields__[name].default


#: what flies a shadow flight (--shadow) unless told: PX4's own controller on position setpoints
SHADOW_FLOWN = {"controller": "px4-native", "output": "position"}


@dataclass
class FlightResult:
    end: End
    failsafe: str | None
    rmse: dict | None
    timing: dict
    log: str
    events: list[tuple[float, str]] = field(default_factory=list)
    tlog: str | None = None
    track_time: float = 0.0
    takeover: Takeover | None = None

    def summary_json(self) -> dict:
        t = self.timing
        return {"rmse": self.rmse,
                "timing": {"period_err_p99_ms": t.get("period_err_p99_ms"),
                           "latency_p99_ms": t.get("latency_p99_ms"),
                           "overruns": t.get("overruns")},
                "failsafe": self.failsafe, "log": self.log,
                "takeover": None if self.takeover is None else {
                    "kind": self.takeover.kind.value, "mode": self.takeover.mode,
                    "t": round(self.takeover.t, 3), "reason": self.takeover.reason,
                    "text": self.takeover.describe()}}


class Events:
    """Timestamped flight steps: kept, written to events.txt, echoed to stderr if asked."""

    def __init__(self, path: Path | None, echo: bool) -> None:
        self.t0 = time.perf_counter()
        self.items: list[tuple[float, str]] = []
        self.echo = echo
        self._f = open(path, "w") if path else None  # noqa: SIM115 - closed in close()
        self.listeners: list = []

    def __call__(self, msg: str) -> None:
        t = time.perf_counter() - self.t0
        self.items.append((t, msg))
        line = f"[{t:8.3f} s] {msg}"
        if self._f:
            self._f.write(line + "\n")
            self._f.flush()
        if self.echo:
            print(line, file=sys.stderr, flush=True)
        for cb in self.listeners:
            cb(t, msg)

    def close(self) -> None:
        if self._f:
            self._f.close()
            self._f = None


def new_run_dir(base: str | Path | None = None, tag: str = "") -> Path:
    """runs/<UTC timestamp>[-tag]/ (or base as given), created."""
    if base is not None:
        p = Path(base)
    else:
        stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        p = REPO_ROOT / "runs" / (stamp + (f"-{tag}" if tag else ""))
        i = 1
        while p.exists():
            p = p.with_name(f"{p.name.split('.')[0]}.{i}")
            i += 1
    p.mkdir(parents=True, exist_ok=True)
    return p


def flight_gains(opts: FlyOptions) -> str | None:
    """--gains, else FLIGHT_GAINS (paper_hw_ekf) for the EHGO controllers, else the baseline's."""
    from offboard.control.factory import EHGO_CONTROLLERS, FLIGHT_GAINS

    if opts.gains is None and opts.controller in EHGO_CONTROLLERS:
        return FLIGHT_GAINS
    return opts.gains


def prepare(opts: FlyOptions):
    """Load and validate every input before touching the vehicle (ConfigError on bad input)."""
    from offboard.airframe import load_airframe
    from offboard.app.safety import load_safety
    from offboard.control import build_controller
    from offboard.mission import load_mission

    if opts.controller not in CONTROLLERS:
        raise ConfigError(f"--controller: expected one of {', '.join(CONTROLLERS)}, "
                          f"got {opts.controller!r}")
    if opts.output not in OUTPUTS:
        raise ConfigError(f"--output: expected one of {', '.join(OUTPUTS)}, got {opts.output!r}")
    try:
        opts.start = Start(opts.start)
    except ValueError:
        raise ConfigError(f"--start: expected one of {', '.join(s.value for s in Start)}, got "
                          f"{opts.start!r}") from None
    if opts.shadow is not None:
        _check_shadow(opts)
    if opts.at_end is not None and opts.at_end not in {a.value for a in AtEnd}:
        raise ConfigError(f"--at-end: expected one of {', '.join(a.value for a in AtEnd)}, got "
                          f"{opts.at_end!r}")
    if opts.rate_lookahead not in {r.value for r in RateLookahead}:
        raise ConfigError(f"--rate-lookahead: expected one of "
                          f"{', '.join(r.value for r in RateLookahead)}, got "
                          f"{opts.rate_lookahead!r}")
    # PX4's own controller is fed position setpoints; position setpoints only come from it
    if (opts.controller == "px4-native") != (opts.output == "position"):
        raise ConfigError(f"--output {opts.output}: px4-native flies with --output position "
                          "(PX4's position controller), every other controller with actuator "
                          "or rates")
    airframe = load_airframe(opts.airframe)
    mission = load_mission(opts.mission)
    # a shadow flight's --gains are the shadow's (px4-native has none)
    gains = None if opts.shadow is not None else flight_gains(opts)
    controller = build_controller(opts.controller, airframe, gains, dt=0.004)
    limits = load_safety(opts.safety)
    return airframe, mission, controller, limits


def _check_shadow(opts: FlyOptions) -> None:
    """--shadow: PX4 flies (px4-native, position output), the shadow is an EHGO controller."""
    from offboard.app.shadow import SHADOW_CONTROLLERS

    if opts.shadow not in SHADOW_CONTROLLERS:
        raise ConfigError(f"--shadow: expected one of {', '.join(SHADOW_CONTROLLERS)}, got "
                          f"{opts.shadow!r}")
    if opts.controller != "px4-native" or opts.output != "position":
        raise ConfigError(f"--shadow: PX4's own controller flies a shadow flight (--controller "
                          f"px4-native --output position, the defaults with --shadow), got "
                          f"--controller {opts.controller} --output {opts.output}")


def shadow_gains(opts: FlyOptions) -> str | None:
    """The shadow's gains: --gains, else the flying default of its controller."""
    return flight_gains(FlyOptions(url=opts.url, controller=opts.shadow, gains=opts.gains))


async def _build_shadow(opts: FlyOptions, link, airframe, ev):
    """The shadow (offboard.app.shadow.Shadow) on this link: its controller with the rate
    lookahead it would fly with, fed PX4's motor outputs and attitude target."""
    import dataclasses

    from offboard.app.output import RatesOutput
    from offboard.app.shadow import Px4Outputs, Shadow, motor_outputs
    from offboard.control import build_controller

    as_flown = dataclasses.replace(opts, controller=opts.shadow, output="rates",
                                   gains=shadow_gains(opts), shadow=None)
    ctl = build_controller(opts.shadow, airframe, as_flown.gains, dt=0.004)
    ctl = await _fit_rate_lookahead(as_flown, link, airframe, ctl, ev)
    channels, ranges, note = await motor_outputs(link)
    src = Px4Outputs(airframe, channels, ranges).attach(link)
    ev(f"shadow: {ctl.name} (gains {as_flown.gains}) computes beside PX4, never flown; its "
       "observer is fed PX4's motor outputs (SERVO_OUTPUT_RAW) and attitude target "
       f"(ATTITUDE_TARGET), asked for at 250 Hz; {note}")
    return Shadow(ctl, RatesOutput(airframe), src)


class Interrupted(Exception):
    """SIGINT / SIGTERM while waiting for a flight step (str: the signal name)."""


async def _wait_for(pred, timeout: float, what: str, poll: float = 0.02,
                    signals=None, authority=None) -> None:
    """Poll pred until true; LinkError after timeout s, Interrupted on a signal,
    AuthorityYielded when the pilot or PX4 took the vehicle meanwhile."""
    from offboard.app.link.mavsdk_link import LinkError

    t_end = time.perf_counter() + timeout
    while not pred():
        if signals is not None and signals.name:
            raise Interrupted(signals.name)
        if authority is not None and authority.takeover is not None:
            raise AuthorityYielded(f"{what}: {authority.takeover.describe()}")
        if time.perf_counter() > t_end:
            raise LinkError(f"timed out after {timeout:g} s waiting for {what}")
        await asyncio.sleep(poll)


class _Waits:
    """_wait_for bound to the flight's signal flag and authority."""

    def __init__(self, signals, authority) -> None:
        self.signals = signals
        self.authority = authority

    async def __call__(self, pred, timeout: float, what: str) -> None:
        await _wait_for(pred, timeout, what, signals=self.signals, authority=self.authority)


SETTLE_TIMEOUT = 20.0  # s after reaching the takeoff altitude


class Settle:
    """When is the vehicle done with its takeoff? The autopilot says so itself (PX4 leaves
    AUTO.TAKEOFF for AUTO.LOITER when it is at the takeoff altitude), and the position must be
    steady: moved less than `radius` m over the last `window` s. Position, not the EKF's
    velocity: PX4's velocity estimate wanders 0.3-0.6 m/s in a steady hover (0.17 m/s standing
    on the ground), while its position estimate is smooth."""

    def __init__(self, link, window: float = 1.0, radius: float = 0.2) -> None:
        self.link = link
        self.window = window
        self.radius = radius
        self._hist: deque[tuple[float, np.ndarray]] = deque()
        self.spread = math.inf

    def done(self) -> bool:
        pv = self.link.posvel.sample
        if pv is None:
            return False
        now = pv.t_arrival
        if not self._hist or self._hist[-1][0] != now:
            self._hist.append((now, np.array(pv.value.position)))
        while self._hist and now - self._hist[0][0] > self.window:
            self._hist.popleft()
        if self.link.value("flight_mode") == "AUTO.TAKEOFF":
            return False
        pts = np.array([p for _, p in self._hist])
        self.spread = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
        return now - self._hist[0][0] >= 0.8 * self.window and self.spread < self.radius

    def describe(self) -> str:
        return (f"mode {self.link.value('flight_mode', '?')}, position within "
                f"{self.spread:.2f} m over {self.window:g} s")


def _altitude(link, home) -> float:
    pv = link.posvel.sample
    return math.nan if pv is None else -(pv.value.position[2] - home[2])


async def _refuse_ignored_output(link, output: str) -> None:
    """LinkError (one line; link closed) if the autopilot would silently ignore `output`'s
    setpoints: PX4 >= 1.14 accepts offboard start with actuator setpoints and then flies
    on without them (offboard.app.output.followed_outputs has the rule and its evidence)."""
    from offboard.app.link.mavsdk_link import LinkError
    from offboard.app.output import followed_outputs

    if output in followed_outputs(None):
        return  # followed by every autopilot we know: no need to wait for the version
    version = await link.autopilot_version()
    if output in followed_outputs(version):
        return
    link.close()
    who = ("did not report its version (AUTOPILOT_VERSION) within 3 s" if version is None
           else f"is PX4 {'.'.join(map(str, version))}")
    raise LinkError(f"--output {output}: the autopilot {who}; PX4 >= 1.14 ignores "
                    "SET_ACTUATOR_CONTROL_TARGET in offboard, so nothing would fly the "
                    "setpoints; use --output rates")


async def fly(opts: FlyOptions, on_state=None, events: Events | None = None) -> FlightResult:
    """One complete flight. Raises ConfigError / LinkError before the vehicle is touched on
    bad input or no vehicle; after that every problem ends in a FlightResult."""
    from offboard.app.link.fc_log import download_flight_log
    from offboard.app.link.mavsdk_link import LinkError
    from offboard.app.runtime import SignalFlag
    from offboard.app.tlog import TlogWriter

    airframe, mission, controller, limits = prepare(opts)
    out = make_output(opts.output, airframe)
    link, t_found, checks = await _connect_and_check(opts, airframe, mission, limits)
    run_dir = new_run_dir(opts.log_dir)
    log_path = run_dir / "flight.csv"
    ev = _open_events(opts, link, run_dir, events, checks, controller, mission)
    auth = link.authority
    tlog = None
    loop_result = None
    home_z: float | None = None
    end, failsafe = End.ERROR, None
    signals = SignalFlag().install(asyncio.get_running_loop())
    waits = _Waits(signals, auth)
    try:
        ev(f"connected to {opts.url}: autopilot found in {t_found:.2f} s")
        if opts.tlog:
            tlog = TlogWriter.attach(link, run_dir / "flight.tlog")
        controller = await _fit_rate_lookahead(opts, link, airframe, controller, ev)
        shadow = None if opts.shadow is None else await _build_shadow(opts, link, airframe, ev)
        home = await _healthy_home(link, waits, ev)
        home_z = float(home[2])
        if opts.start is Start.AUTO:
            mission = await _auto_takeoff(link, mission, limits, home, waits, ev)
        else:
            await _wait_for_pilot(link, signals, ev)
        loop_result = await _run_loop(opts, link, airframe, controller, shadow, mission, out,
                                      limits, home, log_path, signals, ev, on_state)
        end, failsafe = loop_result.end, loop_result.failsafe
        if signals.name and end is not End.TAKEOVER:
            end = End.INTERRUPTED
        if shadow is not None:
            ev(f"{shadow.describe()}; PX4 messages received: {shadow.applied.counts}")
        await _after_loop(link, opts, limits, end, ev, home_z)
        if signals.name and end is End.COMPLETE:
            # a signal while landing: the landing is the safe way out, so it went on; the run
            # still ends as interrupted (exit 130), as the user asked
            end, failsafe = End.INTERRUPTED, f"interrupted ({signals.name})"
            ev(f"{failsafe} after the mission: the landing went on")
        if opts.fc_log and end is not End.LINK_LOST:
            # the flight controller's own log, once the vehicle is down (offboard.app.link.fc_log);
            # a vehicle left armed (pilot start: in Hold for the pilot) is not asked, and the
            # event line says so
            await download_flight_log(link, run_dir, ev)
    except Interrupted as e:
        # Ctrl-C / SIGTERM before offboard: land and disarm what the app itself took off
        end, failsafe = End.INTERRUPTED, f"interrupted ({e})"
        ev(f"{failsafe} before offboard")
        if auth.may_command() and link.value("armed", False):
            await _land_and_disarm(link, limits, ev, home_z)
    except AuthorityYielded as e:
        # the pilot or PX4 took the vehicle during takeoff or landing: nothing more is sent
        end = End.TAKEOVER
        ev(f"TAKEOVER {e}: the app sends nothing more")
    except LinkError as e:
        if loop_result is None and not auth.holding and auth.takeover is None:
            raise  # nothing flying for the app yet: a one-line error
        ev(f"error: {e}")
        end, failsafe = End.FAILSAFE, failsafe or f"error: {e}"
        if auth.may_command() and link.value("armed", False):
            await _land_and_disarm(link, limits, ev, home_z)
    except Exception as e:  # a bug: still try to get the vehicle down, then show it
        ev(f"internal error: {e!r}; leaving offboard and landing")
        if auth.may_command():
            with contextlib.suppress(Exception):
                await link.stop_offboard()
            with contextlib.suppress(Exception):
                await _land_and_disarm(link, limits, ev, home_z)
        raise
    finally:
        signals.remove()
        if tlog is not None:
            tlog.close()
        await _finish_pending_calls()
        link.close()
    rmse = _rmse(log_path) if log_path.exists() else None
    timing = _flight_timing(link, loop_result, ev)
    takeover = auth.takeover
    if takeover is not None:
        end = End.TAKEOVER  # also when it came during the app's own landing
    if end is End.TAKEOVER and takeover is not None:
        ev(f"run ended: {takeover.describe()}; the app sent no command after it")
    res = FlightResult(end, failsafe, rmse, timing, str(log_path), list(ev.items),
                       str(tlog.path) if tlog else None,
                       loop_result.track_time if loop_result else 0.0, takeover)
    _write_result(run_dir / "result.json", res, opts)
    if events is None:
        ev.close()
    return res


async def _connect_and_check(opts: FlyOptions, airframe, mission, limits):
    """Connect, refuse an output the autopilot would ignore, run the preflight check: (link,
    s until the autopilot was found, the check's lines). Before any run directory exists."""
    from offboard.app.link.mavsdk_link import MavsdkLink
    from offboard.app.preflight import check_before_arming

    # connect first: a bad URL or no vehicle is one line and leaves no run directory behind
    t_connect = time.perf_counter()
    link = await MavsdkLink.connect(opts.url, opts.connect_timeout)
    t_found = time.perf_counter() - t_connect
    await _refuse_ignored_output(link, opts.output)  # before arming: PX4 >= 1.14 vs actuator
    # the link budget (a serial line's stream rates), then the preflight check (offboard
    # check): a FAIL is one line, exit 2, nothing armed, no run directory; for a pilot start it
    # runs before the wait, so the pilot knows before takeoff
    checks: list[str] = []
    await check_before_arming(link, opts.url, airframe, opts.output, opts.start, limits,
                              mission=mission, log=checks.append)
    return link, t_found, checks


def _open_events(opts: FlyOptions, link, run_dir: Path, events: Events | None,
                 checks: list[str], controller, mission) -> Events:
    """The flight's Events (the caller's, or run_dir/events.txt), opened with the preflight's
    lines, takeovers reported on it, and the flight named."""
    ev = events or Events(run_dir / "events.txt", opts.echo_events)
    for line in checks:
        ev(line)
    auth = link.authority
    auth.set_clock(lambda: time.perf_counter() - ev.t0)  # takeover times as in events.txt
    auth.listeners.append(lambda tk: ev(f"authority: {tk.describe()}"))
    ev(f"{opts.title or 'fly'}: {controller.name} / {opts.output} output / mission "
       f"{mission.name} ({mission.duration:.0f} s) / start {opts.start.value} -> {run_dir}")
    return ev


async def _healthy_home(link, waits, ev) -> np.ndarray:
    """Wait for a healthy local position estimate; home: where it is then, NED m."""
    await waits(link.position_ok, 20.0, "a healthy local position estimate")
    home = np.array(link.posvel.sample.value.position)
    ev(f"position estimate healthy: home NED {np.round(home, 2).tolist()}")
    return home


async def _run_loop(opts: FlyOptions, link, airframe, controller, shadow, mission, out,
                    limits, home, log_path: Path, signals, ev, on_state):
    """The control loop (offboard.app.runtime.ControlLoop) over the mission, logging to
    log_path (flight.csv); its LoopResult."""
    from offboard.app.runtime import ControlLoop
    from offboard.log import FlightLog

    extra = ["t_vehicle", *out.columns, "period_ms", "compute_ms", "latency_ms", "phase",
             "failsafe", *(shadow.columns if shadow is not None else ())]
    meta = {"controller": controller.name, "mission": mission.name, "output": out.name,
            "airframe": airframe.name, "url": opts.url, "start": opts.start.value,
            "gains": flight_gains(opts) or "default",
            "rmse_window": "phase == tracking (offboard active, mission time 0..duration)"}
    if shadow is not None:
        meta.update(shadow=shadow.controller.name, shadow_gains=shadow_gains(opts))
    with FlightLog(log_path, extra_columns=extra, meta=meta) as log:
        cl = ControlLoop(link, controller, mission, out, limits, home, log=log,
                         on_event=ev, on_state=on_state,
                         inject_nan_at=opts.inject_nan_at, signals=signals,
                         place_at_start=True, start=opts.start, shadow=shadow)
        return await cl.run()


def _flight_timing(link, loop_result, ev) -> dict:
    """The loop's timing with the link's counts and probe round trips, said on ev; {} when
    the loop never ran."""
    timing = loop_result.timing if loop_result else {}
    if timing:  # reordered / duplicated ATTITUDE datagrams the link dropped (vehicle time)
        timing = {**timing, "attitude_out_of_order": link.out_of_order,
                  "setpoints_blocked": link.setpoints_blocked}
    if timing and link.probe is not None:  # the link-quality probes' round trips
        timing = {**timing, **link.probe.summary()}
        ev(link.probe.describe())
    if timing:
        ev(f"timing: loop rate {timing['rate_hz']:.0f} Hz (usable ATTITUDE samples from the "
           f"autopilot; asked 250 Hz; {timing['stale_cycles']} stale-hold re-sends), "
           "period error p50/p99/max {period_err_p50_ms}/{period_err_p99_ms}/"
           "{period_err_max_ms} ms, overruns {overruns}, latency p50/p99 {latency_p50_ms}/"
           "{latency_p99_ms} ms, compute p99 {compute_p99_ms} ms, {cycles} cycles".format(**timing))
    return timing


def _write_result(path: Path, res: FlightResult, opts: FlyOptions) -> None:
    """result.json: the summary, the full timing and the options flown."""
    path.write_text(json.dumps(
        {**res.summary_json(), "end": res.end.value, "timing_full": res.timing,
         "options": {**asdict(opts), "start": opts.start.value,
                     "gains": flight_gains(opts)}}, indent=1, default=str))  # Path options


async def _auto_takeoff(link, mission, limits, home, waits, ev):
    """Start.AUTO: the app claims the vehicle, arms, takes off to the mission's start altitude
    and waits until it has settled; returns the mission placed there."""
    from offboard.app.link.mavsdk_link import LinkError

    if link.value("in_air", False):
        raise LinkError("vehicle is already in the air: land it first, or let the pilot "
                        "engage OFFBOARD with --start pilot")
    auth = link.authority
    auth.claim()  # from here on a mode the app did not ask for is a takeover
    await link.arm()
    await waits(lambda: link.value("armed", False), 5.0, "armed state")
    ev("armed")
    alt = float(mission.start_altitude)
    auth.request("AUTO.TAKEOFF")
    await link.takeoff(alt)
    ev(f"takeoff to {alt:g} m")
    await waits(lambda: _altitude(link, home) > alt - 0.15, limits.takeoff_timeout,
                f"takeoff to {alt:g} m")
    settle = Settle(link)
    await waits(settle.done, SETTLE_TIMEOUT, "the vehicle to settle after takeoff "
                "(autopilot back in Hold, position steady)")
    ev(f"settled: {settle.describe()}")
    origin = np.array(link.posvel.sample.value.position)
    heading = float(link.attitude.sample.value.euler[2])
    ev(f"at {_altitude(link, home):.2f} m, tracking origin NED {np.round(origin, 2).tolist()}"
       f", heading {math.degrees(heading):.1f} deg")
    if getattr(mission, "frame", "relative") == "relative":
        # segments without their own yaw hold the heading tracking starts with (a takeoff
        # leaves the vehicle facing wherever it was armed), as Mission.with_origin says;
        # the loop places it again at the pose where offboard becomes active
        mission = mission.with_origin(origin, heading)
    return mission


async def _wait_for_pilot(link, signals, ev, poll: float = 0.05) -> None:
    """Start.PILOT: wait, commanding nothing, until the pilot has armed and taken off (the
    loop then streams hold setpoints until the pilot's switch to OFFBOARD). No timeout: the
    pilot decides; Ctrl-C ends the wait (Interrupted)."""
    ev("waiting for the pilot: arm, take off (e.g. Position mode), then switch to OFFBOARD; "
       "the app commands nothing until then")
    while not (link.value("armed", False) and link.value("in_air", False)
               and link.measurement() is not None):
        if signals.name:
            raise Interrupted(signals.name)
        await asyncio.sleep(poll)
    ev(f"vehicle armed and in the air ({link.authority.mode or link.value('flight_mode', '?')})"
       ": streaming hold setpoints")


async def _after_loop(link, opts: FlyOptions, limits, end: End, ev, home_z) -> None:
    """What the app does once the loop is over, by who is in charge (README table)."""
    if end is End.TAKEOVER:
        return  # the vehicle is the pilot's or PX4's: nothing more
    if end is End.LINK_LOST:
        ev("link lost: exiting; the autopilot's failsafe (COM_OBL_RC_ACT) is in charge")
        return
    await _report_mode_after_offboard(link, ev)
    if link.authority.takeover is not None:
        return
    if opts.start is Start.PILOT:
        if end is End.COMPLETE and opts.end_action() is AtEnd.LAND:
            await _land_and_disarm(link, limits, ev, home_z)
        else:
            ev("vehicle left in Hold for the pilot (pilot start: the pilot lands)")
            link.authority.release()
        return
    if end in (End.COMPLETE, End.INTERRUPTED) or limits.land_on_failsafe:
        if end is End.COMPLETE and opts.end_action() is AtEnd.HOLD:
            ev("vehicle left in Hold (--at-end hold)")
            link.authority.release()
            return
        await _land_and_disarm(link, limits, ev, home_z)
    else:
        ev("failsafe: vehicle left in Hold (land_on_failsafe: false)")
        link.authority.release()


async def _fit_rate_lookahead(opts: FlyOptions, link, airframe, controller, ev):
    """Rates output: the t_r of the body-rate setpoint must match the rate loop that tracks it
    (offboard.lookahead). Read the autopilot's MC_*RATE_* and MC_YAW_TQ_CUTOFF and rebuild the
    controller (EHGO or DOB-CSMC: those that turn a torque into a rate setpoint) with the t_r
    they give, shortened on an EHGO axis whose loop would lack margin through the autopilot's
    lags; keep the gains file's t_r if they cannot be read."""
    import dataclasses

    from offboard.control import build_controller
    from offboard.control.factory import EHGO_CONTROLLERS
    from offboard.lookahead import (
        RATE_PARAMS,
        YAW_CUTOFF_PARAM,
        fit_lookahead,
        rate_lookahead_from_params,
    )

    if opts.output != "rates" or opts.controller not in (*EHGO_CONTROLLERS, "dob-csmc"):
        return controller  # the PID cascade outputs rates of its own; px4-native none
    g = controller.gains
    file_tr = tuple(round(v, 3) for v in g.rate_lookahead)
    if RateLookahead(opts.rate_lookahead) is RateLookahead.GAINS:
        ev(f"rate lookahead from the gains file: {file_tr} s")
        return controller
    params = await link.get_params((*RATE_PARAMS, YAW_CUTOFF_PARAM))
    try:
        if opts.controller == "dob-csmc":  # its law is not (10)'s: the rate loop's t_r as is
            tr = rate_lookahead_from_params(params, airframe)
            ev("rate lookahead from the autopilot's MC_*RATE_P/D/K: "
               f"{tuple(round(float(v), 3) for v in tr)} s (gains file: {file_tr} s)")
        else:
            att = ((g.k_theta1, g.k_theta2), (g.k_theta1, g.k_theta2), g.k_psi)
            fit = fit_lookahead(params, airframe, att, g.fit_latency, g.fit_margin_db)
            tr = fit.t_r
            ev(f"rate lookahead: {fit.describe()} (gains file: {file_tr} s)")
    except (KeyError, ValueError) as e:
        ev(f"rate lookahead: autopilot's rate gains not usable ({e}); gains file's {file_tr} s")
        return controller
    gains = dataclasses.replace(g, rate_lookahead=tuple(tr))
    return build_controller(opts.controller, airframe, gains, dt=controller.dt)


async def _report_mode_after_offboard(link, ev, timeout: float = 1.5) -> None:
    """Say which mode the autopilot reports once it has left OFFBOARD: the mode arrives with
    its HEARTBEAT (1 Hz on PX4), so it lags the accepted request by up to a second."""
    t0 = time.monotonic()
    while link.value("flight_mode") in ("OFFBOARD", None) and time.monotonic() - t0 < timeout:
        await asyncio.sleep(0.05)
    mode = link.value("flight_mode", "?")
    if mode not in ("OFFBOARD", None):
        ev(f"autopilot reports {mode} ({time.monotonic() - t0:.1f} s after the loop ended)")
    else:
        ev(f"autopilot still reports {mode} {timeout:g} s after leaving offboard was accepted")


#: A vehicle the autopilot does not see as landed counts as crashed once it has spent
#: CRASH_TIME s (in all) tilted past the tilt limit within CRASH_HEIGHT m of home. Measured on
#: PX4 SIH after a motor failure: it flips and tumbles on the ground for good, its attitude
#: passing level on every roll-over, 0.1-0.6 m/s, motors armed, and PX4's land detector
#: never fires, so the land step would time out and leave it armed.
CRASH_TIME = 2.0  # s
CRASH_HEIGHT = 1.0  # m above home


class _CrashCheck:
    """Called while waiting for the landing: True once the vehicle has been tilted past
    limits.tilt_limit near the ground for CRASH_TIME s in all (reset when it is higher)."""

    def __init__(self, link, limits, home_z: float | None) -> None:
        self.link, self.limits = link, limits
        self.home_z = 0.0 if home_z is None else float(home_z)
        self.tilted_s = 0.0
        self.tilt = 0.0
        self._t: float | None = None

    def __call__(self) -> bool:
        m = self.link.measurement(with_rates=False)
        now = time.perf_counter()
        dt = 0.0 if self._t is None else min(now - self._t, 0.1)
        self._t = now
        if m is None:
            return False
        self.tilt = float(max(abs(m.euler[0]), abs(m.euler[1])))
        if self.home_z - float(m.position[2]) > CRASH_HEIGHT:
            self.tilted_s = 0.0
        elif self.tilt > self.limits.tilt_limit:
            self.tilted_s += dt
        return self.tilted_s >= CRASH_TIME


async def _land_and_disarm(link, limits, ev, home_z: float | None = None) -> None:
    """Land, wait for the autopilot to see the landing, disarm; force-disarm a vehicle that
    crashed instead (see _CrashCheck). home_z: NED z of home, m."""
    from offboard.app.link.mavsdk_link import LinkError

    auth = link.authority
    try:
        auth.request("AUTO.LAND", disarm=True)
        await link.land()
        ev("landing")
        crashed = _CrashCheck(link, limits, home_z)
        await _wait_for(lambda: link.value("landed_state") == "ON_GROUND"
                        or not link.value("armed", True) or crashed(),
                        limits.land_timeout, "landing", authority=auth)
        if link.value("armed", False) and link.value("landed_state") != "ON_GROUND":
            # down but not landed: a vehicle on its side or back with the motors armed, which
            # the autopilot will not disarm (no landing detected) and a plain disarm is
            # refused in "flight"
            ev(f"crashed: on the ground tilted past {math.degrees(limits.tilt_limit):.0f} deg "
               f"for {crashed.tilted_s:.1f} s (now {math.degrees(crashed.tilt):.0f} deg), the "
               "autopilot sees no landing: force disarm")
            await link.kill()
            await _wait_for(lambda: not link.value("armed", True), 3.0, "force disarm")
            ev("disarmed")
            return
        ev("landed")
        auth.on_ground()  # PX4 may show another mode before it disarms: not a takeover
        if link.value("armed", False):
            try:
                await _wait_for(lambda: not link.value("armed", True), 3.0, "auto-disarm")
            except LinkError:
                await link.disarm()
                # the ACK comes before the HEARTBEAT that says so (1 Hz on a serial line):
                # what follows (the ULog download) asks the telemetry, not the ACK
                await _wait_for(lambda: not link.value("armed", True), 3.0, "disarm")
        ev("disarmed")
    except LinkError as e:
        ev(f"land/disarm: {e}")
    except AuthorityYielded as e:
        ev(f"land/disarm: TAKEOVER {e}: the app sends nothing more")
        return
    auth.release()


def _rmse(log_path: Path) -> dict | None:
    """The paper's RMSe over the tracking window (t >= 0 in the log: offboard active)."""
    from offboard.log import read_log
    from offboard.metrics import rmse

    data = read_log(log_path)
    if "phase" not in data:
        return None
    sel = data["phase"] == "tracking"
    if not np.any(sel):
        return None
    tracked = {k: v[sel] for k, v in data.items()}
    return {k: round(float(v), 4) for k, v in rmse(tracked).items()}


def set_rt_priority(prio: int | None) -> str | None:
    """SCHED_FIFO for this process (threads and children started later inherit it).
    Returns a one-line note, or None when not asked."""
    if prio is None:
        return None
    from offboard.config import ConfigError

    if not 1 <= prio <= 99:
        raise ConfigError(f"--rt-priority: expected 1..99, got {prio}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (PermissionError, AttributeError, OSError) as e:
        return f"--rt-priority {prio}: not applied ({getattr(e, 'strerror', e)}); normal priority"
    return f"running with SCHED_FIFO priority {prio}"


def use_dashboard(args) -> bool:
    return not args.no_dashboard and not args.json and sys.stdout.isatty()


def print_result(res: FlightResult, as_json: bool, title: str = "") -> None:
    if as_json:
        print(json.dumps(res.summary_json()))
        return
    from offboard.app.results import print_rmse_table, print_timing

    print_rmse_table(res.rmse, title=title or "RMSe (tracking window)")
    print_timing(res.timing)
    if res.failsafe:
        print(f"failsafe: {res.failsafe}")
    print(f"log: {res.log}")


#: s to let autopilot commands still in flight end before MAVSDK is destroyed (MAVSDK times
#: a command out after its retries, ~1.5-3 s)
PENDING_CALLS_TIMEOUT = 10.0


async def _finish_pending_calls(timeout: float = PENDING_CALLS_TIMEOUT) -> None:
    """Wait (bounded) for the MAVSDK calls the asyncio wrapper runs in the default executor.

    After a link loss the "offboard stop" sent into the dead link is still waiting for its
    ACK; destroying MAVSDK under it leaves that call blocked for good, and asyncio.run (which
    joins the executor at exit) then hangs the app after the flight is over."""
    with contextlib.suppress(asyncio.TimeoutError, RuntimeError):
        await asyncio.wait_for(asyncio.get_running_loop().shutdown_default_executor(), timeout)


def exit_code(res: FlightResult) -> int:
    return End(res.end).exit_code


def run_flight(opts: FlyOptions, dashboard: bool):
    """Run fly() under asyncio, with the dashboard process if asked."""
    from offboard.app.link.mavsdk_link import LinkError
    from offboard.cli import UserError

    async def main():
        if not dashboard:
            return await fly(opts)
        from offboard.app.dashboard import Dashboard

        with Dashboard(title=opts.title or f"offboard fly {opts.controller}") as dash:
            run_dir = new_run_dir(opts.log_dir)
            opts.log_dir = str(run_dir)
            ev = Events(run_dir / "events.txt", echo=False)
            ev.listeners.append(dash.event)
            try:
                return await fly(opts, on_state=dash.update, events=ev)
            finally:
                ev.close()

    try:
        return asyncio.run(main())
    except LinkError as e:
        raise UserError(str(e)) from None
