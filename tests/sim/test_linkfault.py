"""The link fault injector (tools/linkfault.py) with plain UDP sockets: seeded loss within binomial
tolerance, Gilbert-Elliott burst lengths, measured delay and jitter, outages that drop exactly
their window, duplicate and reorder counts that match what a receiver sees, and the CLI's
one-line errors."""

from __future__ import annotations

import math
import socket
import struct
import subprocess
import sys
import threading
import time

import pytest

from sim.vehicle import free_udp_port
from tools.linkfault import DirectionFaults, LinkFaultProxy, VehicleWatch, px4_mode_name

pytestmark = pytest.mark.timeout(60)

PKT = struct.Struct("<Id")  # sequence number, sender's proxy-clock time s


class Pair:
    """A fake vehicle (sends to the proxy's vehicle port) and a fake app (binds app_port)."""

    def __init__(self, **kw) -> None:
        self.app = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.app.bind(("127.0.0.1", 0))
        self.app.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.veh = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.veh.bind(("127.0.0.1", 0))
        self.veh.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.proxy = LinkFaultProxy(0, self.app.getsockname()[1], **kw).start()
        self.to_proxy = ("127.0.0.1", self.proxy.vehicle_port)

    def send_down(self, n: int, rate: float = 2000.0) -> None:
        """n datagrams vehicle -> app at `rate` per s (paced: the proxy must not be flooded)."""
        t0 = time.perf_counter()
        for i in range(n):
            wait = t0 + i / rate - time.perf_counter()
            if wait > 0.0:
                time.sleep(wait)  # not a busy wait: it would hold the GIL from the proxy
            self.veh.sendto(PKT.pack(i, self.proxy.now()), self.to_proxy)

    def receive(self, sock: socket.socket, quiet: float = 0.3) -> list[tuple[int, float, float]]:
        """(seq, sent proxy time, received proxy time) until `quiet` s without a datagram."""
        sock.settimeout(quiet)
        out = []
        while True:
            try:
                data, _ = sock.recvfrom(2048)
            except TimeoutError:
                return out
            seq, t = PKT.unpack(data[:PKT.size])
            out.append((seq, t, self.proxy.now()))

    def receive_while(self, sock: socket.socket, send,
                      quiet: float = 0.5) -> list[tuple[int, float, float]]:
        """receive() on a thread while `send()` runs here, so arrivals are stamped on arrival
        (not after the sender is done)."""
        out: list = []
        th = threading.Thread(target=lambda: out.extend(self.receive(sock, quiet)))
        th.start()
        send()
        th.join(30.0)
        return out

    def close(self) -> None:
        self.proxy.stop()
        self.app.close()
        self.veh.close()


@pytest.fixture
def pair_factory():
    made: list[Pair] = []

    def make(**kw) -> Pair:
        p = Pair(**kw)
        made.append(p)
        return p

    yield make
    for p in made:
        p.close()


def _within_binomial(k: int, n: int, p: float, sigmas: float = 4.0) -> bool:
    return abs(k - n * p) <= sigmas * math.sqrt(n * p * (1 - p))


def test_loss_rate_is_binomial_and_counts_add_up(pair_factory):
    n, p = 4000, 0.2
    pr = pair_factory(down=DirectionFaults(loss=p), seed=3)
    pr.send_down(n)
    got = pr.receive(pr.app)
    s = pr.proxy.stats()["down"]
    assert s["rx"] == n  # the kernel lost nothing: every drop below is the proxy's
    assert s["dropped_loss"] == n - len(got) == s["rx"] - s["tx"]
    assert _within_binomial(s["dropped_loss"], n, p), s
    assert s["reordered"] == 0 and s["duplicated"] == 0
    # seeded: the same seed drops the same datagrams
    pr2 = pair_factory(down=DirectionFaults(loss=p), seed=3)
    pr2.send_down(n)
    assert [g[0] for g in pr2.receive(pr2.app)] == [g[0] for g in got]


def test_burst_loss_lengths_follow_gilbert_elliott(pair_factory):
    n, p_enter, p_leave = 5000, 0.02, 0.25
    pr = pair_factory(down=DirectionFaults(burst_enter=p_enter, burst_leave=p_leave), seed=5)
    pr.send_down(n, rate=3000.0)
    seqs = {g[0] for g in pr.receive(pr.app)}
    runs, run = [], 0
    for i in range(n):
        if i in seqs:
            if run:
                runs.append(run)
            run = 0
        else:
            run += 1
    s = pr.proxy.stats()["down"]
    assert s["rx"] == n and s["dropped_burst"] == n - len(seqs)
    assert len(runs) == s["bursts"] or len(runs) == s["bursts"] - 1  # the last may be open
    mean_run = sum(runs) / len(runs)
    assert 2.8 < mean_run < 5.5, (mean_run, len(runs))  # geometric, mean 1/p_leave = 4
    bad_fraction = (n - len(seqs)) / n
    assert 0.04 < bad_fraction < 0.12  # stationary p_enter / (p_enter + p_leave) = 0.074


def test_delay_and_jitter_are_measured_at_the_receiver(pair_factory):
    pr = pair_factory(down=DirectionFaults(delay_ms=30.0, jitter_ms=5.0), seed=1)
    got = pr.receive_while(pr.app, lambda: pr.send_down(400, rate=400.0))
    assert len(got) == 400
    lat = sorted((r - t) * 1e3 for _, t, r in got)
    mean = sum(lat) / len(lat)
    # never earlier than delay - jitter (without the delay the loopback takes ~0.1 ms): that
    # bound is exact. Later only by scheduling slop, which a loaded 2-core host makes tens of
    # ms (measured mean 62 ms with four engineers' runs beside it), so above the mean the
    # check is the proxy's own schedule (below), not the receiver's clock
    assert lat[0] > 24.0 and mean > 28.5, (lat[0], mean)
    assert lat[len(lat) // 2] < 30.0 + 5.0 + 100.0, lat[len(lat) // 2]
    s = pr.proxy.stats()["down"]
    assert 29.0 < s["delay_mean_ms"] < 31.0 and s["delay_max_ms"] <= 35.0
    # 2.5 ms between datagrams and +-5 ms jitter: some overtake, and the count matches
    seen_max, overtaken = -1, 0
    for seq, _, _ in got:
        if seq < seen_max:
            overtaken += 1
        seen_max = max(seen_max, seq)
    assert overtaken == s["reordered"] > 0


def test_outage_drops_exactly_its_window_both_ways(pair_factory):
    pr = pair_factory(seed=0)
    start = pr.proxy.now() + 0.4
    pr.proxy.add_outage(start, 0.5)
    # 1.2 s; the receiver waits out the 0.5 s of silence the cut makes
    got = pr.receive_while(pr.app, lambda: pr.send_down(1200, rate=1000.0), quiet=1.5)
    margin = 0.003  # s: the stamp is taken just before the send
    # the proxy cuts by its own read time: a datagram sent inside the window may get through
    # only if the proxy read it after the window (a starved proxy thread on a loaded host
    # drains a backlog late), and then it reaches the app after the window too
    inside = [(t, r) for _, t, r in got if start + margin < t < start + 0.5 - margin]
    assert all(r >= start + 0.5 - margin for _, r in inside), inside[:5]
    s = pr.proxy.stats()["down"]
    assert s["rx"] == 1200 and s["dropped_outage"] == 1200 - len(got)
    assert 480 <= s["dropped_outage"] <= 520  # 0.5 s at 1 kHz
    # the uplink is cut too: the app answers to the proxy's app-side port, the "vehicle"
    # (whose address the proxy learned) hears nothing inside a second outage
    pr.proxy.add_outage(pr.proxy.now(), 0.3)
    app_side = ("127.0.0.1", pr.proxy.app_side_port)
    for i in range(50):
        pr.app.sendto(PKT.pack(i, pr.proxy.now()), app_side)
        time.sleep(0.002)
    time.sleep(0.35)
    for i in range(50, 60):
        pr.app.sendto(PKT.pack(i, pr.proxy.now()), app_side)
    up = pr.receive(pr.veh)
    assert [g[0] for g in up] == list(range(50, 60))
    assert pr.proxy.stats()["up"]["dropped_outage"] == 50


def test_duplicates_and_explicit_reorder_match_the_receiver(pair_factory):
    n = 3000
    pr = pair_factory(down=DirectionFaults(dup=0.05, reorder=0.05, reorder_ms=6.0), seed=11)
    pr.send_down(n, rate=1000.0)
    got = pr.receive(pr.app)
    s = pr.proxy.stats()["down"]
    assert len(got) == n + s["duplicated"] == s["tx"]
    assert _within_binomial(s["duplicated"], n, 0.05)
    assert _within_binomial(s["held_for_reorder"], n * 1.05, 0.05)
    seen_max, overtaken = -1, 0
    for seq, _, _ in got:
        if seq < seen_max:
            overtaken += 1
        seen_max = max(seen_max, seq)
    assert overtaken == s["reordered"]
    # a 6 ms hold at 1 ms spacing is always overtaken
    assert s["reordered"] >= s["held_for_reorder"] * 0.9


def test_uplink_waits_for_the_vehicle_address(pair_factory):
    pr = pair_factory()
    app_side = ("127.0.0.1", pr.proxy.app_side_port)
    pr.app.sendto(PKT.pack(0, 0.0), app_side)
    time.sleep(0.05)
    assert pr.proxy.stats()["up"]["dropped_no_peer"] == 1
    pr.send_down(1)
    assert len(pr.receive(pr.app, 0.2)) == 1
    pr.app.sendto(PKT.pack(1, 0.0), app_side)
    assert [g[0] for g in pr.receive(pr.veh, 0.2)] == [1]


def test_vehicle_watch_reads_px4_heartbeats():
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    offboard = 6 << 16
    hb = mav.heartbeat_encode(2, 12, 128 | 1, offboard, 4).pack(mav)
    pos = mav.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0, 0, 0).pack(mav)
    w = VehicleWatch()
    w.feed(pos + hb, 1.0)  # several messages in one datagram, as PX4 packs them
    snap = w.snapshot()
    assert snap["mode"] == "OFFBOARD" and snap["armed"] is True and snap["z"] == -3.0
    assert px4_mode_name((4 << 16) | (3 << 24)) == "AUTO.LOITER"
    assert px4_mode_name((4 << 16) | (6 << 24)) == "AUTO.LAND"


@pytest.mark.parametrize("args,word", [
    (["--vehicle-port", "14542", "--app-port", "15000", "--loss", "2"], "--loss"),
    (["--vehicle-port", "14542", "--app-port", "15000", "--outage", "5"], "--outage"),
    (["--vehicle-port", "14542", "--app-port", "15000", "--burst", "0.1"], "--burst"),
    (["--vehicle-port", "x", "--app-port", "15000"], "--vehicle-port"),
    (["--app-port", "15000"], "--vehicle-port"),
])
def test_cli_bad_flags_are_one_line(args, word):
    p = subprocess.run([sys.executable, "-m", "offboard", "linkfault", *args],
                       capture_output=True, text=True, timeout=30)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and word in lines[0], p.stderr


@pytest.mark.slow
def test_cli_runs_and_reports(tmp_path):
    import json

    app = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    app.bind(("127.0.0.1", 0))
    vport = free_udp_port()
    proc = subprocess.Popen([sys.executable, "-m", "offboard", "linkfault", "--vehicle-port",
                             str(vport), "--app-port", str(app.getsockname()[1]), "--loss",
                             "0.5", "--seed", "2", "--duration", "2.5", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the proxy is bound once it printed its one-line banner (interpreter start-up varies)
    assert "offboard linkfault: vehicle ->" in proc.stderr.readline()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as veh:
        for i in range(200):
            veh.sendto(PKT.pack(i, 0.0), ("127.0.0.1", vport))
            time.sleep(0.001)
    out, rest = proc.communicate(timeout=20)
    err = rest
    app.close()
    assert proc.returncode == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert s["down"]["rx"] == 200 and _within_binomial(s["down"]["dropped_loss"], 200, 0.5)
    assert "down (vehicle -> app): in 200" in err


def test_cli_delay_jitter_dup_reorder_outage_per_direction(tmp_path):
    """The CLI's fault flags reach the directions they name: a 20 ms +-2 ms (normal) delay down
    only, 30 % duplicates and 20 % reorder holds of 6 ms up only, an outage of the downlink
    only from 1.5 s to 2.5 s after the proxy started."""
    import json
    import re

    app = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    app.bind(("127.0.0.1", 0))
    app.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    vport = free_udp_port()
    proc = subprocess.Popen([sys.executable, "-m", "offboard", "linkfault", "--vehicle-port",
                             str(vport), "--app-port", str(app.getsockname()[1]),
                             "--down-delay-ms", "20", "--jitter-ms", "2", "--jitter", "normal",
                             "--up-dup", "0.3", "--up-reorder", "0.2", "--reorder-ms", "6",
                             "--outage", "1.5:1:down", "--seed", "5", "--duration", "2.5",
                             "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    banner = proc.stderr.readline()
    t_banner = time.monotonic()  # the proxy's clock started a little before this
    app_side = ("127.0.0.1", int(re.search(r"\(from [\d.]+:(\d+)\)", banner).group(1)))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as veh:
        veh.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        for i in range(100):  # downlink before the outage (the proxy learns the vehicle)
            veh.sendto(PKT.pack(i, 0.0), ("127.0.0.1", vport))
            time.sleep(0.002)
        for i in range(300):  # uplink: app -> the proxy's app-side port -> vehicle
            app.sendto(PKT.pack(i, 0.0), app_side)
            time.sleep(0.002)
        time.sleep(max(0.0, t_banner + 1.7 - time.monotonic()))
        for i in range(50):  # both ways inside the downlink-only outage
            veh.sendto(PKT.pack(i, 0.0), ("127.0.0.1", vport))
            app.sendto(PKT.pack(300 + i, 0.0), app_side)
            time.sleep(0.002)
    out, err = proc.communicate(timeout=20)
    app.close()
    assert proc.returncode == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    up, down = s["up"], s["down"]
    assert (down["faults"]["delay_ms"], up["faults"]["delay_ms"]) == (20.0, 0.0)
    assert up["faults"]["jitter_ms"] == down["faults"]["jitter_ms"] == 2.0
    assert up["faults"]["jitter"] == down["faults"]["jitter"] == "normal"
    # the effects, direction by direction (the schedule the proxy applied)
    assert 19.0 < down["delay_mean_ms"] < 21.0 and up["delay_mean_ms"] < 5.0, (up, down)
    assert up["rx"] == 350 and _within_binomial(up["duplicated"], 350, 0.3), up
    assert _within_binomial(up["held_for_reorder"], up["rx"] + up["duplicated"], 0.2), up
    assert down["duplicated"] == 0 and down["held_for_reorder"] == 0, down
    assert up["dropped_outage"] == 0, up
    assert down["rx"] == 150 and down["dropped_outage"] == 50, down  # the cut is down only


def test_uplink_setpoints_are_counted_per_window_and_the_longest_gap_is_placed(pair_factory):
    """A sender that streams setpoints at 100 Hz, pauses 0.3 s, then streams again: the
    proxy's count says where the setpoints stopped (a 'no offboard signal' failsafe's cause),
    and counts neither HEARTBEATs nor non-setpoint messages."""
    from pymavlink.dialects.v20 import common as M

    from tools.linkfault import SETPOINT_WINDOW_S, setpoint_report

    pr = pair_factory()
    pr.send_down(1)  # the proxy learns the vehicle's address
    pr.receive(pr.app, 0.1)
    mav = M.MAVLink(None, srcSystem=1, srcComponent=191)
    sp = M.MAVLink_set_attitude_target_message(0, 1, 1, 0, [1, 0, 0, 0], 0, 0, 0, 0.5).pack(mav)
    hb = M.MAVLink_heartbeat_message(18, 8, 0, 0, 0, 3).pack(mav)
    app_side = ("127.0.0.1", pr.proxy.app_side_port)

    def stream(n: int, setpoints: bool = True) -> None:
        for _ in range(n):
            if setpoints:
                pr.app.sendto(sp, app_side)
            pr.app.sendto(hb, app_side)  # heartbeats go on through the pause
            time.sleep(0.01)

    stream(50)
    t_pause = pr.proxy.now()
    stream(30, setpoints=False)
    stream(50)
    time.sleep(0.05)
    up = pr.proxy.stats()["up"]
    assert up["setpoints"] == 100 and up["rx"] == 230, up
    gap = up["setpoint_gap_max_ms"]
    assert 290.0 < gap < 700.0, gap  # 30 x 10 ms sleeps, longer on a busy host
    assert abs(up["setpoint_gap_max_at_s"] - t_pause) < 0.05, (up["setpoint_gap_max_at_s"],
                                                               t_pause)
    w = up["setpoint_windows"]
    assert sum(w) == 100
    empty = [i for i in range(next(i for i, n in enumerate(w) if n), len(w)) if not w[i]]
    # the pause leaves its whole 100 ms windows empty (2-3 for 0.3 s), right after it began
    assert gap // 100 - 1 <= len(empty) <= gap // 100 and len(empty) >= 2, (empty, gap, w)
    assert abs(empty[0] * SETPOINT_WINDOW_S - t_pause) < 0.15, (empty, t_pause)
    assert "longest gap" in setpoint_report(up) and "setpoints 100" in setpoint_report(up)


def test_proxy_in_its_own_process_forwards_counts_and_takes_outages_and_faults():
    """tools/linkfault_process.py: the same proxy behind a pipe (open_vehicle's faults= path):
    datagrams both ways, an outage and a fault change made from here act there, a port in use
    is one OSError."""
    from tools.linkfault_process import LinkFaultProcess

    app = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    app.bind(("127.0.0.1", 0))
    veh = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    veh.bind(("127.0.0.1", 0))
    try:
        with LinkFaultProcess(0, app.getsockname()[1], seed=2) as proxy:
            assert abs(proxy.now() - proxy._call("now")) < 0.05  # one clock on both sides
            to_proxy = ("127.0.0.1", proxy.vehicle_port)
            app.settimeout(1.0)
            for i in range(20):
                veh.sendto(PKT.pack(i, 0.0), to_proxy)
                assert PKT.unpack(app.recvfrom(2048)[0])[0] == i
            app.sendto(PKT.pack(99, 0.0), ("127.0.0.1", proxy.app_side_port))
            veh.settimeout(1.0)
            assert PKT.unpack(veh.recvfrom(2048)[0])[0] == 99
            o = proxy.add_outage(proxy.now(), 0.3)
            assert o.duration == 0.3
            for i in range(10):
                veh.sendto(PKT.pack(i, 0.0), to_proxy)
            time.sleep(0.4)
            proxy.set_faults(DirectionFaults(), DirectionFaults(loss=1.0))
            for i in range(10):
                veh.sendto(PKT.pack(i, 0.0), to_proxy)
            time.sleep(0.1)
            s = proxy.stats()["down"]
            assert (s["rx"], s["tx"], s["dropped_outage"], s["dropped_loss"]) == (40, 20, 10, 10)
            assert proxy.stats()["up"]["rx"] == 1 and proxy.watch.snapshot()["armed"] is None
            assert "down (vehicle -> app): in 40" in proxy.summary()
            with pytest.raises(OSError, match="link fault proxy process: OSError"):
                LinkFaultProcess(proxy.vehicle_port, app.getsockname()[1])
    finally:
        app.close()
        veh.close()
