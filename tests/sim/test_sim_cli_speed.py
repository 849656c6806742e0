"""`offboard sim --speed F`: the bundled vehicle's clock runs F times the wall clock (its own
exit statistics, and the time stamps of the ATTITUDE it sends)."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from pymavlink import mavutil

from sim.vehicle import free_udp_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(60)]


def test_speed_runs_the_vehicle_clock_faster_than_wall_time():
    port = free_udp_port()
    rx = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
    proc = subprocess.Popen([sys.executable, "-m", "offboard", "sim", "--speed", "3", "--json",
                             "--no-gcs", "--port-offboard", str(port),
                             "--local-port-offboard", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        samples = []  # (wall s, vehicle s) of ATTITUDE over ~2 s wall
        t_end = time.monotonic() + 12.0
        while time.monotonic() < t_end:
            m = rx.recv_match(type="ATTITUDE", blocking=True, timeout=1.0)
            if m is None:
                continue
            samples.append((time.monotonic(), m.time_boot_ms * 1e-3))
            if samples[-1][0] - samples[0][0] > 2.0:
                break
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        rx.close()
    assert proc.returncode == 0, err[-2000:]
    assert len(samples) > 10, samples
    # 3x asked; a loaded host can slow the vehicle's loop, never speed it up. The slope of a
    # fit over all samples, not the end points: one late arrival at the start (this process
    # descheduled, load 11) read 3.28 from the end points
    w, v = np.array(samples).T
    factor = float(np.polyfit(w - w[0], v - v[0], 1)[0])
    assert 2.4 < factor < 3.2, factor
    stats = json.loads(out.strip().splitlines()[-1])
    assert 2.4 < stats["real_time_factor"] < 3.1, stats["real_time_factor"]
    assert "speed 3x" in err
