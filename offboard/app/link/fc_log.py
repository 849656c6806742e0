"""The flight controller's own log: after a flight, download that flight's ULog over MAVLink
(MAVSDK's LogFiles plugin: LOG_REQUEST_LIST / LOG_REQUEST_DATA) into the run directory as
flight.ulg, beside flight.csv, and check it parses to its end (offboard.ulog.ulog_complete).

On a real vehicle this is the only way the app gets PX4's log (ground truth-free analysis and
identification read it); on PX4 SITL it is the same path, tested, instead of copying the file
from SITL's working directory.

Which entry: PX4 logs from arming to disarming by default (SDLOG_MODE 0) and closes the file on
disarm, so once the vehicle is disarmed the newest entry (highest id) is this flight's. Its size
and the link's rate bound the download time: over a 115200-baud line (PX4 sends LOG_DATA at
its link's data rate) a 5 MB ULog takes ~15 min, so a download estimated to take longer than
log_download_max_time (config/app/link.yaml) is not started, and the event line says so and
how long it would take: fetch it afterwards over a faster link (USB, Wi-Fi: the same call).
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from offboard.app.link.budget import serial_baud

ULOG_NAME = "flight.ulg"
#: s to wait for the log list (an autopilot without MAVLink log support never answers)
LIST_TIMEOUT = 1.0
#: s after disarm before asking: PX4's logger closes the file on disarm
CLOSE_WAIT = 0.5
#: B/s a LOG_DATA stream reaches over a network link to PX4 SITL (measured well above this;
#: the estimate only has to rule out hopeless serial downloads)
NETWORK_RATE = 500_000.0
#: share of a serial line's bytes that is log data (LOG_DATA: 90 data bytes in a 109-byte frame;
#: telemetry keeps running beside it)
SERIAL_LOG_SHARE = 0.5


class LogOutcome(str, Enum):
    DOWNLOADED = "downloaded"
    INCOMPLETE = "incomplete"  # downloaded, but ulog_complete says it does not parse to its end
    NO_LOGS = "no_logs"  # the autopilot offered none (or does not answer LOG_REQUEST_LIST)
    TOO_SLOW = "too_slow"  # the estimated download time exceeds max_time
    FAILED = "failed"
    ARMED = "armed"  # still armed: the log is still being written


@dataclass
class FcLog:
    """Outcome; path of the ULog (None unless downloaded), size bytes, seconds taken."""

    outcome: LogOutcome
    path: Path | None = None
    size: int = 0
    seconds: float = 0.0
    detail: str = ""

    def describe(self) -> str:
        if self.outcome in (LogOutcome.DOWNLOADED, LogOutcome.INCOMPLETE):
            ok = "parses to its end" if self.outcome is LogOutcome.DOWNLOADED else \
                "does NOT parse to its end"
            return (f"flight controller log: {self.path.name} ({self.size / 1e6:.2f} MB) "
                    f"downloaded over MAVLink in {self.seconds:.1f} s, {ok}")
        return f"flight controller log: not downloaded ({self.outcome.value}: {self.detail})"


def estimated_time(size: int, url: str) -> float:
    """s to download `size` bytes over `url` (serial: the line's log share; else NETWORK_RATE)."""
    baud = serial_baud(url)
    rate = NETWORK_RATE if baud is None else baud / 10.0 * SERIAL_LOG_SHARE
    return size / rate


async def download_flight_log(link, run_dir: str | Path, ev=None,
                              max_time: float | None = None) -> FcLog:
    """This flight's ULog -> run_dir/flight.ulg (what fly calls at the end, vehicle disarmed).
    max_time: s the download may take at most, estimated before starting (None:
    config/app/link.yaml log_download_max_time; 0: never download). Never raises: the
    outcome and one event line (ev) say what happened."""
    from mavsdk.asyncio.plugins.log_files import LogFilesAsync

    from offboard.app.link.identity import log_download_max_time
    from offboard.ulog import ulog_complete

    say = ev or (lambda _m: None)
    if max_time is None:
        max_time = log_download_max_time()
    if max_time <= 0:
        res = FcLog(LogOutcome.TOO_SLOW, detail="log_download_max_time is 0")
    else:
        res = await _download(link, Path(run_dir), max_time, LogFilesAsync, ulog_complete)
    say(res.describe())
    return res


async def _download(link, run_dir: Path, max_time: float, LogFilesAsync, ulog_complete) -> FcLog:
    if link.value("armed", False):
        return FcLog(LogOutcome.ARMED, detail="the vehicle is still armed")
    await asyncio.sleep(CLOSE_WAIT)
    if not await _offers_logs(link):
        return FcLog(LogOutcome.NO_LOGS, detail=f"no LOG_ENTRY within {LIST_TIMEOUT:g} s")
    plugin = LogFilesAsync(link.system)
    try:
        entries = await asyncio.wait_for(plugin.get_entries(), LIST_TIMEOUT)
    except asyncio.TimeoutError:
        return FcLog(LogOutcome.NO_LOGS, detail=f"no log list within {LIST_TIMEOUT:g} s")
    except Exception as e:  # noqa: BLE001 - LogFilesError (NO_LOGFILES, TIMEOUT, ...)
        res = getattr(e, "result", None)
        return FcLog(LogOutcome.NO_LOGS, detail=str(getattr(res, "result", res) or e))
    if not entries:
        return FcLog(LogOutcome.NO_LOGS, detail="the autopilot lists no logs")
    entry = max(entries, key=lambda e: e.id)
    size = int(entry.size_bytes)
    eta = estimated_time(size, link.url)
    if eta > max_time:
        return FcLog(LogOutcome.TOO_SLOW, size=size,
                     detail=f"log {entry.id} is {size / 1e6:.2f} MB, ~{eta:.0f} s over "
                            f"{link.url} (limit {max_time:g} s)")
    path = run_dir / ULOG_NAME
    t0 = time.perf_counter()
    try:
        async def run() -> None:
            async for _res, _progress in plugin.download_log_file(entry, str(path)):
                pass
        await asyncio.wait_for(run(), max(2.0 * eta, 10.0) + 10.0)
    except asyncio.TimeoutError:
        return FcLog(LogOutcome.FAILED, size=size, detail="download timed out")
    except Exception as e:  # noqa: BLE001 - LogFilesError carries the MAVSDK result
        return FcLog(LogOutcome.FAILED, size=size, detail=str(e).splitlines()[0][:200])
    dt = time.perf_counter() - t0
    got = path.stat().st_size if path.exists() else 0
    ok = got == size and ulog_complete(path)
    return FcLog(LogOutcome.DOWNLOADED if ok else LogOutcome.INCOMPLETE, path, got, dt,
                 detail="" if ok else f"{got} of {size} bytes")


async def _offers_logs(link) -> bool:
    """Ask LOG_REQUEST_LIST ourselves (MavlinkDirect) and wait up to LIST_TIMEOUT s for a
    LOG_ENTRY: an autopilot without MAVLink logs (the bundled vehicle) never answers, and
    MAVSDK's own get_entries would then hold an executor thread until its timeout, which
    the app waits for at exit."""
    loop = asyncio.get_running_loop()
    got = asyncio.Event()
    handle = link._direct.subscribe_message(
        "LOG_ENTRY", lambda _m, _ud=None: loop.call_soon_threadsafe(got.set))
    try:
        f = (f'{{"target_system": {link._target}, "target_component": 1, "start": 0, '
             f'"end": 65535}}')
        for _ in range(2):  # a lossy link may eat one
            link._direct.send_message(link._MavlinkMessage("LOG_REQUEST_LIST", 0, 0,
                                                           link._target, 1, f))
        try:
            await asyncio.wait_for(got.wait(), LIST_TIMEOUT)
        except asyncio.TimeoutError:
            return False
        return True
    finally:
        link._direct.unsubscribe_message(handle)


def run_dir_ulog(run_dir: str | Path) -> Path | None:
    """The flight controller's ULog of a run: flight.ulg (downloaded), else the newest *.ulg
    (copied from PX4 SITL's directory by `offboard demo --vehicle px4`), else None."""
    d = Path(run_dir)
    p = d / ULOG_NAME
    if p.is_file():
        return p
    logs = sorted(d.glob("*.ulg"), key=lambda q: q.stat().st_mtime)
    return logs[-1] if logs else None
