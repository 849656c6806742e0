"""How soon does the app know that the pilot took over? A measurement on PX4 SITL.

The app flies `square` (auto start); 6 s into OFFBOARD a simulated pilot (tools/pilot.py, on PX4's
ground-station link) switches to POSCTL. Printed: the pilot's COMMAND_ACK and the moment the
app's authority (offboard/app/authority.py) saw the takeover, both after the pilot sent the command.
NO_CM=1 ignores CURRENT_MODE, leaving the HEARTBEAT alone to tell the mode.

    .venv/bin/python examples/takeover_latency.py          # PX4 instance 0 (UDP 14540)
    NO_CM=1 .venv/bin/python examples/takeover_latency.py

Measured 2026-12-20 (2-core host, a test suite running beside it), three runs each: with
CURRENT_MODE 0.054 / 0.064 / 0.069 s, HEARTBEAT only 0.14 / 0.18 / 0.27 s.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time

import offboard.app.link.mavsdk_link as ml
from offboard.app.authority import Start
from offboard.app.flight import FlyOptions, fly
from offboard.px4_sitl import px4_sitl
from tools.pilot import Pilot


def main(instance: int = 0) -> None:
    marks: dict = {}
    if os.environ.get("NO_CM"):
        ml.MavsdkLink._on_current_mode = lambda self, m: None
    connect = ml.MavsdkLink.connect.__func__

    async def watched(cls, *a, **k):  # the app's link, with a listener on its authority
        link = await connect(cls, *a, **k)
        link.authority.listeners.append(lambda tk: marks.setdefault("seen", time.perf_counter()))
        return link

    ml.MavsdkLink.connect = classmethod(watched)
    with px4_sitl(instance=instance, keep_workdir=False) as sitl, \
            Pilot.for_px4(instance) as pilot:
        pilot.wait_heartbeat(10)
        pilot.joystick(True)
        opts = FlyOptions(url=sitl.offboard_url, mission="square", output="rates",
                          airframe="px4_sih", gains="px4_sih", log_dir="/tmp/takeover_latency",
                          echo_events=False, start=Start.AUTO, fc_log=False)
        th = threading.Thread(target=lambda: marks.setdefault("res", asyncio.run(fly(opts))),
                              daemon=True)
        th.start()
        t_end = time.monotonic() + 120
        while pilot.mode != "OFFBOARD" and time.monotonic() < t_end:
            time.sleep(0.05)
        time.sleep(6.0)
        t0 = time.perf_counter()
        result = pilot.set_mode("POSCTL")
        t_ack = time.perf_counter() - t0
        time.sleep(3.0)
        pilot.set_mode("AUTO.LAND")
        th.join(90)
    seen = marks.get("seen", float("nan")) - t0
    print(f"POSCTL ACK {result} after {t_ack:.3f} s; the app saw the takeover after {seen:.3f} s")


if __name__ == "__main__":
    main()
