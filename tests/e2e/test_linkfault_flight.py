"""End-to-end flights through the link fault injector: the real bundled vehicle in its own
process in real time (so delays are real), the real MAVSDK app (offboard.app.flight.fly), and
tools/linkfault.py between them. No mocks. A short mission (2 m line) keeps each flight ~20 s."""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from dataclasses import asdict
from pathlib import Path

import pytest

from offboard.app.authority import Start
from offboard.app.flight import Events, FlyOptions, fly
from offboard.vehicles import LinkFaults, VehicleKind, open_vehicle
from sim.vehicle import free_udp_port, spawn_vehicle
from tests.app_support import assert_log_intact, short_line_mission, wait_until
from tools.linkfault import DirectionFaults, LinkFaultProxy, first_msgid, setpoint_report

pytestmark = [pytest.mark.slow, pytest.mark.timeout(150)]



@contextlib.contextmanager
def _vehicle_behind_proxy(faults: DirectionFaults, in_process: bool):
    """(proxy, app's MAVSDK URL): the bundled vehicle (config default, seed 3) in its own
    process, behind the fault proxy (seed 4, `faults` both ways). The proxy runs in its own
    process (open_vehicle's faults= path), unless in_process: a hook that rewrites the
    downlink needs the proxy in this process."""
    if not in_process:
        lf = LinkFaults(up=asdict(faults), down=asdict(faults), seed=4)
        with open_vehicle(VehicleKind.BUNDLED, None, sim="default", seed=3, faults=lf) as v:
            yield v.proxy, v.url
        return
    app_port = free_udp_port()
    with LinkFaultProxy(0, app_port, up=faults, down=DirectionFaults(**vars(faults)),
                        seed=4) as proxy, \
            spawn_vehicle(["--config", "default", "--seed", "3", "--port-offboard",
                           str(proxy.vehicle_port)]):
        yield proxy, f"udpin://0.0.0.0:{app_port}"


def _fly_through(tmp_path: Path, faults: DirectionFaults | None = None,
                 outage_after_offboard: tuple[float, float] | None = None,
                 faults_from_offboard: DirectionFaults | None = None, hook=None):
    """One flight through a fresh proxy and vehicle. outage_after_offboard: (s after the app's
    "OFFBOARD active" event, duration s); faults_from_offboard: both directions' faults from
    that event on (before it: `faults`); hook(proxy, t, msg, marks): called with each event
    (the proxy then runs in this process). Returns (FlightResult, proxy stats, marks, wall s)."""
    mission = short_line_mission(tmp_path, final_hold=3.0)
    faults = faults or DirectionFaults()
    with _vehicle_behind_proxy(faults, in_process=hook is not None) as (proxy, url):
        ev = Events(tmp_path / "events.txt", echo=False)
        marks: dict[str, float] = {}

        def on_event(t: float, msg: str) -> None:
            if msg.startswith("OFFBOARD active") and faults_from_offboard:
                marks["fault_start"] = t
                proxy.set_faults(faults_from_offboard,
                                 DirectionFaults(**vars(faults_from_offboard)))
            if msg.startswith("OFFBOARD active") and outage_after_offboard:
                marks["fault_start"] = t + outage_after_offboard[0]
                proxy.add_outage(proxy.now() + outage_after_offboard[0],
                                 outage_after_offboard[1])
            if (msg.startswith("FAILSAFE") or msg.startswith("LINK LOST")) and \
                    "failsafe_at" not in marks:
                marks["failsafe_at"] = t
            if hook is not None:
                hook(proxy, t, msg, marks)

        ev.listeners.append(on_event)
        opts = FlyOptions(start=Start.AUTO, fc_log=False, url=url,
                          mission=str(mission),
                          output="rates", log_dir=str(tmp_path / "run"), echo_events=False)
        t0 = time.monotonic()
        res = asyncio.run(fly(opts, events=ev))
        ev.close()
        wall = time.monotonic() - t0
        # the vehicle's own view (its raw downlink, before the faults): down and disarmed
        assert wait_until(lambda: proxy.watch.snapshot()["armed"] is False, 40.0), \
            proxy.watch.snapshot()
        stats = proxy.stats()
    return res, stats, marks, wall


@pytest.mark.timeout(300)
def test_ten_percent_loss_and_delay_completes_within_20_percent_of_clean(tmp_path):
    """Issue 9's goal: 10 % loss each way and 20 +- 10 ms delay complete with total RMSe within
    20 % of the clean flight (same vehicle seed, through the same proxy). Measured in the
    campaign (windy, linkfault mission): clean 0.0565, faulted 0.0552. The 5 mm on top is
    real-time run-to-run variation at this level; before the rate lookahead kept its margin
    the faulted flight was 5-7x clean (a 2 Hz yaw limit cycle, psi 0.25-0.37 rad)."""
    (tmp_path / "clean").mkdir()
    clean, clean_stats, _, _ = _fly_through(tmp_path / "clean")
    # a "no offboard signal" end (the vehicle's failsafe; seen once at load 4-8) says where the
    # app's setpoints stopped reaching the proxy
    assert clean.end == "complete", (clean.failsafe, setpoint_report(clean_stats["up"]))
    res, stats, _, _ = _fly_through(tmp_path, DirectionFaults(loss=0.1, delay_ms=20.0,
                                                              jitter_ms=10.0))
    assert res.end == "complete", (res.failsafe, setpoint_report(stats["up"]))
    assert res.rmse is not None and math.isfinite(res.rmse["total"])
    assert res.rmse["total"] <= 1.2 * clean.rmse["total"] + 0.005, (res.rmse, clean.rmse)
    assert res.rmse["psi"] < 0.02, res.rmse  # no yaw limit cycle
    for d in ("up", "down"):
        s = stats[d]
        assert s["rx"] > 1000 and 0.07 < s["loss_rate"] < 0.13, (d, s)
        assert 18.0 < s["delay_mean_ms"] < 22.0
    assert_log_intact(res.log)
    # the link-quality probes timed the link in flight: ~1 ms clean, and through the proxy the
    # 40 +- 10 ms it applied (its own record) on top of that; about 19 % of round trips lost.
    # The clean round trip is the hosts' own latency (both ends' scheduling): 1 ms on a quiet
    # machine, 6.4 ms on a busy CI one. The faulted flight adds the host's scheduling of each
    # delayed send: with the proxy in this process, under the app's GIL, 7.3 ms above clean +
    # applied on CI (53.7 against 6.4 + 40.0) and 11.6 ms in a fresh-clone run (53.3 against
    # 1.7 + 40.0, app compute p99 11 ms). The proxy now runs in its own process (open_vehicle's
    # faults= path): 10.6 ms above (69.97 against 19.35 + 39.98) at load average 8-10, app
    # compute p99 29 ms, 2026-12-21; not measured on a quiet host, so the bound stays 20 ms.
    # The check is that the probes see the applied delay: not missing (below), not doubled.
    # The clean round trip is bounded by 10 ms or two of the app's own loop periods in that
    # flight, whichever is longer: a starved host (fresh-clone run 2026-12-21 10:00, loop at
    # 118 Hz for 250) gave 11.25 ms with nothing wrong on the link
    rt_clean, rt = clean.timing["link_rtt_p50_ms"], res.timing["link_rtt_p50_ms"]
    applied = stats["up"]["delay_mean_ms"] + stats["down"]["delay_mean_ms"]
    clean_bound = max(10.0, 2 * 1000.0 / clean.timing["rate_hz"])
    assert rt_clean < clean_bound and -5.0 < rt - rt_clean - applied < 20.0, \
        (rt_clean, clean_bound, rt, applied)
    timed = res.timing["link_probes_timed"] / res.timing["link_probes_sent"]
    assert 0.65 < timed < 0.95, res.timing


# a 2 s outage (longer than the stale limit) failing safe with the log intact is flown once, as
# `offboard campaign`'s outage2 case: tests/e2e/test_campaign.py holds its checks


def test_outage_longer_than_link_lost_time_ends_without_hanging(tmp_path):
    res, stats, marks, wall = _fly_through(tmp_path, outage_after_offboard=(1.0, 5.0))
    assert res.end == "link_lost", (res.end, res.failsafe)
    # the app gave the vehicle to its own failsafe at link_lost_time (3 s), not later
    react = marks["failsafe_at"] - marks["fault_start"]
    assert 0.45 < react < 0.9  # the stale failsafe first; link lost follows at 3 s
    assert wall < 60.0
    assert_log_intact(res.log)


def test_thirty_percent_loss_fails_safe_on_link_quality(tmp_path):
    # from "OFFBOARD active" on: with it from the start MAVSDK's arm command (3 tries, each
    # needing both ways) times out in ~1 of 8 flights, before there is anything to fail safe
    res, stats, marks, wall = _fly_through(tmp_path,
                                           faults_from_offboard=DirectionFaults(loss=0.3))
    assert res.end == "failsafe", (res.end, res.failsafe)
    assert res.failsafe.startswith("link quality"), res.failsafe
    # judged once a full window of probes (3 s) is old enough to count (+ 0.5 s timeout);
    # the window began in the pre-stream, before the loss started
    react = marks["failsafe_at"] - marks["fault_start"]
    assert 0.0 < react < 4.5, react  # + the host's stalls (3.64 s seen at load 10)
    # the measured round-trip loss the app reported is the proxy's, compounded both ways
    lost = float(res.failsafe.split(":")[1].split("%")[0])
    expect = 100 * (1 - (1 - stats["up"]["loss_rate"]) * (1 - stats["down"]["loss_rate"]))
    assert abs(lost - expect) < 15.0, (lost, expect)
    assert wall < 60.0
    d = assert_log_intact(res.log)
    assert str(d["failsafe"][-1]).startswith("link quality")


def test_duplicated_and_reordered_datagrams_fly_on_and_the_old_samples_are_dropped(tmp_path):
    """5 % duplicated and 5 % held 8 ms (overtaken by later ones) each way: the flight completes
    and tracks as a clean flight does, and the ATTITUDE samples older
    than the newest (the duplicates and the overtaken) are ignored and said so in events.txt.
    Bound: total < 0.1 (~2x a clean flight of the campaign's mission, 0.056), yaw < 0.02 rad."""
    res, stats, _, _ = _fly_through(tmp_path, DirectionFaults(dup=0.05, reorder=0.05,
                                                              reorder_ms=8.0))
    assert res.end == "complete", res.failsafe
    for d in ("up", "down"):
        assert stats[d]["duplicated"] > 50 and stats[d]["reordered"] > 50, (d, stats[d])
    assert res.timing["attitude_out_of_order"] > 50, res.timing
    assert any(m.startswith("telemetry: ignored") for _, m in res.events)
    assert res.rmse["total"] < 0.1 and res.rmse["psi"] < 0.02, res.rmse
    assert_log_intact(res.log)


def test_stop_confirmed_while_attitude_is_missing_is_still_reported(tmp_path):
    """The race a CI run hit on PX4 (its Land accepted while ATTITUDE paused): the loop leaves
    through its stale-telemetry branch, and must still say "offboard stopped" (the campaign
    and test_px4_faults read that line as the app having left offboard). Forced here: from
    "mission complete" on the downlink loses every ATTITUDE for 1.5 s and the first COMMAND_ACK
    (0.3 s), so the stop is confirmed by MAVSDK's retry, long after telemetry went stale."""
    ATTITUDE, COMMAND_ACK = 30, 77
    dropped = {ATTITUDE: 0, COMMAND_ACK: 0}

    def hook(proxy, t, msg, marks):
        if not msg.startswith("mission complete"):
            if msg.startswith("offboard stopped") and "stopped_at" not in marks:
                marks["stopped_at"] = t
            return
        marks["drop_at"] = t
        t0 = time.monotonic()
        until = {ATTITUDE: t0 + 1.5, COMMAND_ACK: t0 + 0.3}

        def drop(data: bytes) -> bytes | None:
            mid = first_msgid(data)
            if mid in until and time.monotonic() < until[mid]:
                dropped[mid] += 1
                return None
            return data

        proxy.down_transform = drop

    res, _, marks, _ = _fly_through(tmp_path, hook=hook)
    assert "drop_at" in marks, res.events
    # the fault did what it says: attitude gone, the first answer to the stop eaten
    assert dropped[ATTITUDE] > 50 and dropped[COMMAND_ACK] >= 1, dropped
    # the stop was confirmed (by the retry) while attitude was still missing, and said so
    assert "stopped_at" in marks, [m for _, m in res.events][-12:]
    assert 0.3 < marks["stopped_at"] - marks["drop_at"] < 1.5, marks
    assert res.timing["stale_cycles"] > 0, res.timing
    assert res.end in ("complete", "failsafe"), (res.end, res.failsafe)
    events = Path(tmp_path / "events.txt").read_text()
    assert "offboard stopped: the autopilot accepted Hold" in events
    assert "landed" in events and "disarmed" in events
    assert_log_intact(res.log)
