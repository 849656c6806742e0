"""tools/linkfault.py's proxy in its own process, so its delayed sends are not scheduled behind
the GIL of an app flying in the caller's process (in process, that added 7-12 ms to the 10 %
loss flight's measured round trip: tests/e2e/test_linkfault_flight.py).

    with LinkFaultProcess(0, app_port, up=DirectionFaults(loss=0.1), seed=4) as proxy:
        ... the vehicle sends to proxy.vehicle_port ...
        proxy.add_outage(proxy.now() + 1.0, 2.0)
        proxy.stats(), proxy.watch.snapshot()

The same calls as LinkFaultProxy's that a caller makes from outside (now, add_outage,
send_to_vehicle, send_to_app, stats, summary, watch.snapshot, set_faults), each one request
over a pipe. A down_transform (a caller's own function) is not supported: use LinkFaultProxy."""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from dataclasses import asdict

from tools.linkfault import DirectionFaults, LinkFaultProxy, Outage

#: s to wait for the proxy process to bind its sockets and answer
START_TIMEOUT = 20.0


def _serve(conn, vehicle_port: int, app_port: int, up: dict, down: dict, seed: int) -> None:
    """The proxy process: start the proxy, answer requests until "stop" or the pipe closes."""
    try:
        proxy = LinkFaultProxy(vehicle_port, app_port, up=DirectionFaults(**up),
                               down=DirectionFaults(**down), seed=seed).start()
    except (OSError, ValueError) as e:
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ok", (proxy.vehicle_port, proxy.app_side_port, proxy.t0)))
    try:
        while True:
            try:
                cmd, args = conn.recv()
            except EOFError:
                break
            if cmd == "stop":
                break
            if cmd == "snapshot":
                out = proxy.watch.snapshot()
            elif cmd == "add_outage":
                out = asdict(proxy.add_outage(*args))
            elif cmd == "set_faults":
                out = proxy.set_faults(DirectionFaults(**args[0]), DirectionFaults(**args[1]))
            else:  # stats, summary, send_to_vehicle, send_to_app
                out = getattr(proxy, cmd)(*args)
            conn.send(("ok", out))
    finally:
        proxy.stop()
        try:
            conn.send(("ok", None))  # the answer to "stop"
        except OSError:
            pass  # the caller is gone


class _Watch:
    def __init__(self, proc: LinkFaultProcess) -> None:
        self._proc = proc

    def snapshot(self) -> dict:
        """The vehicle watch (LinkFaultProxy.watch.snapshot) in the proxy process."""
        return self._proc._call("snapshot")


class LinkFaultProcess:
    """LinkFaultProxy(vehicle_port, app_port, up, down, seed) in a child process (spawned).
    vehicle_port / app_side_port / t0 as LinkFaultProxy's; thread-safe."""

    def __init__(self, vehicle_port: int, app_port: int, up: DirectionFaults | None = None,
                 down: DirectionFaults | None = None, seed: int = 0) -> None:
        ctx = mp.get_context("spawn")  # not fork: the caller may have MAVSDK's threads
        self._conn, child = ctx.Pipe()
        self._lock = threading.Lock()
        self._process = ctx.Process(
            target=_serve, name="linkfault", daemon=True,
            args=(child, vehicle_port, app_port, asdict(up or DirectionFaults()),
                  asdict(down or DirectionFaults()), seed))
        self._process.start()
        child.close()
        if not self._conn.poll(START_TIMEOUT):
            self._kill()
            raise OSError(f"link fault proxy process: no answer within {START_TIMEOUT:g} s")
        status, out = self._conn.recv()
        if status != "ok":
            self._kill()
            raise OSError(f"link fault proxy process: {out}")
        self.vehicle_port, self.app_side_port, self.t0 = out
        self.watch = _Watch(self)

    def _call(self, cmd: str, *args):
        with self._lock:
            self._conn.send((cmd, args))
            status, out = self._conn.recv()
        return out

    def now(self) -> float:
        """The proxy's clock, s (perf_counter is one system-wide monotonic clock on Linux)."""
        return time.perf_counter() - self.t0

    def add_outage(self, start: float, duration: float, direction: str = "both") -> Outage:
        return Outage(**self._call("add_outage", start, duration, direction))

    def set_faults(self, up: DirectionFaults, down: DirectionFaults) -> None:
        """Both directions' faults from now on (each direction keeps its random draws)."""
        self._call("set_faults", asdict(up), asdict(down))

    def send_to_vehicle(self, data: bytes) -> bool:
        return self._call("send_to_vehicle", data)

    def send_to_app(self, data: bytes) -> bool:
        return self._call("send_to_app", data)

    def stats(self) -> dict:
        return self._call("stats")

    def summary(self) -> str:
        return self._call("summary")

    def stop(self) -> None:
        if self._process.is_alive():
            try:
                self._call("stop")
            except (EOFError, OSError, BrokenPipeError):
                pass
            self._process.join(5.0)
        self._kill()

    def _kill(self) -> None:
        if self._process.is_alive():
            self._process.kill()
            self._process.join(5.0)
        self._conn.close()

    def __enter__(self) -> LinkFaultProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
