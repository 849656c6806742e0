"""Live terminal dashboard (rich) for a flight, rendered in a separate process.

Why a process: rendering a rich layout takes milliseconds of Python; in the flight process it
would compete for the GIL with the 250 Hz loop and show up as period jitter. The loop only
sends a small state dict through a pipe at <= 10 Hz (Dashboard.update) and the events as they
happen (Dashboard.event); the child renders: mission segment and time, position vs reference
and error per axis, running RMSe, thrust and torques, loop period and latency, flight mode,
link age and failsafe state, and the last flight events.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time

from offboard.rotation import wrap_angle


class Dashboard:
    """Context manager; update()/event() are cheap and never raise."""

    def __init__(self, title: str = "offboard", refresh_hz: float = 5.0) -> None:
        self.title = title
        self.min_dt = 1.0 / refresh_hz
        self._last = 0.0
        self._conn = None
        self._proc = None
        self._per = []  # periods/latencies since the last update, for jitter
        self._lat = []

    def __enter__(self) -> Dashboard:
        ctx = mp.get_context("spawn")
        recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(recv, self.title), daemon=True)
        self._proc.start()
        recv.close()
        self._conn = send
        return self

    def _send(self, item) -> None:
        if self._conn is None:
            return
        try:
            self._conn.send(item)
        except (BrokenPipeError, OSError, ValueError):
            self._conn = None

    def update(self, state: dict) -> None:
        self._per.append(state.get("period_ms", 0.0))
        self._lat.append(state.get("latency_ms", 0.0))
        now = time.perf_counter()
        if now - self._last < self.min_dt:
            return
        self._last = now
        per = [p for p in self._per if p > 0]
        state = dict(state)
        if per:
            state["rate_hz"] = 1e3 * len(per) / max(sum(per), 1e-9)
            state["jitter_ms"] = max(abs(p - 4.0) for p in per)
        state["latency_max_ms"] = max(self._lat) if self._lat else 0.0
        self._per.clear()
        self._lat.clear()
        self._send(("state", state))

    def event(self, t: float, msg: str) -> None:
        self._send(("event", t, msg))

    def __exit__(self, *exc) -> None:
        self._send(("stop",))
        if self._proc is not None:
            self._proc.join(timeout=3.0)
            if self._proc.is_alive():
                self._proc.terminate()
        if self._conn is not None:
            self._conn.close()


# ---------------------------------------------------------------------- child process
def _fmt(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.4f}"


def _render(title: str, st: dict | None, events: list):
    from rich.console import Group
    from rich.panel import Panel
    from rich.table import Table
    from rich.text import Text

    if st is None:
        body = Text("waiting for the control loop ...", style="dim")
    else:
        head = Text()
        head.append(f"{st.get('phase', '?'):>9} ", style="bold cyan")
        head.append(f"segment {st.get('segment', '')}  ")
        head.append(f"t = {st.get('t', 0.0):6.2f} / {st.get('duration', 0.0):.0f} s  ")
        head.append(f"mode {st.get('mode', '?')}  ", style="bold")
        fs, tk = st.get("failsafe"), st.get("takeover")
        if tk:  # the pilot or PX4 has the vehicle: the app only logs
            head.append(f"YIELDED: {tk}", style="bold yellow")
        else:
            head.append(f"FAILSAFE: {fs}" if fs else "no failsafe",
                        style="bold red" if fs else "green")
        tab = Table(expand=True)
        for c in ("axis", "measured", "reference", "error", "RMSe"):
            tab.add_column(c, justify="right")
        rm = st.get("rmse") or [math.nan] * 4
        pos, ref = st["pos"], st["ref"]
        for i, ax in enumerate("xyz"):
            tab.add_row(f"{ax} (m)", f"{pos[i]:8.3f}", f"{ref[i]:8.3f}",
                        f"{pos[i] - ref[i]:+8.3f}", _fmt(rm[i]))
        epsi = wrap_angle(st["psi"] - st["psir"])
        tab.add_row("psi (rad)", f"{st['psi']:8.3f}", f"{st['psir']:8.3f}", f"{epsi:+8.3f}",
                    _fmt(rm[3]))
        tot = sum(rm) if st.get("rmse") else math.nan
        tab.add_row("total", "", "", "", _fmt(tot), style="bold")
        tq = st.get("torque", [0, 0, 0])
        inputs = Text(f"thrust {st.get('thrust', 0):6.2f} N   torque "
                      f"{tq[0]:+.4f} {tq[1]:+.4f} {tq[2]:+.4f} N m")
        loop = Text(f"loop {st.get('rate_hz', 0):6.1f} Hz   max |period-4ms| "
                    f"{st.get('jitter_ms', 0):.3f} ms   latency {st.get('latency_ms', 0):.3f} "
                    f"(max {st.get('latency_max_ms', 0):.3f}) ms   telemetry age "
                    f"{st.get('link_age_ms', 0):.1f} ms")
        body = Group(head, tab, inputs, loop)
    ev = Text("\n".join(f"[{t:8.3f} s] {m}" for t, m in events[-8:]), style="dim")
    return Panel(Group(body, Panel(ev, title="events")), title=title)


def _child(conn, title: str) -> None:
    import signal

    from rich.console import Console
    from rich.live import Live

    # Ctrl-C reaches the whole process group: the parent lands the vehicle, we keep drawing
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    state, events = None, []
    console = Console(stderr=False)
    try:
        with Live(_render(title, state, events), console=console, refresh_per_second=5,
                  transient=False) as live:
            while True:
                if conn.poll(0.1):
                    try:
                        item = conn.recv()
                    except EOFError:
                        break
                    if item[0] == "stop":
                        break
                    if item[0] == "state":
                        state = item[1]
                    elif item[0] == "event":
                        events.append((item[1], item[2]))
                    live.update(_render(title, state, events))
    finally:
        conn.close()
