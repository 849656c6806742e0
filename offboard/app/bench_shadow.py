"""`offboard bench`'s shadow number: what PX4's two shadow streams cost the app per control cycle,
beside the cycle's own controller step, measured in the same run (a ratio, not an absolute).

A shadow flight (offboard.app.shadow) asks for SERVO_OUTPUT_RAW and ATTITUDE_TARGET at 250 Hz, and
MAVSDK 4.1's MavlinkDirect hands each to Python as one JSON string: two deliveries per 4 ms
cycle. Timed here is the Python half of one delivery as the app runs it (MavsdkLink.on_message's
decode_fields() and Px4Outputs' handler) on the strings MAVSDK 4.1 delivers (captured from the
bundled vehicle, PX4 values), against EHGO-RLS-DI's update() (bench's step_us). The native half
(MAVSDK's decode, its JSON, the ctypes call) needs a vehicle: measured with both streams at 250 Hz
from the bundled vehicle in its own process, 2026-12-21, a 2-core VM at load 2-9, all 483
messages/s together cost the app 6-8 % of one core (~150 us each), of which this Python half is
~12 us. Median over `n` calls after a warm-up, perf_counter_ns, garbage collector on.
"""

from __future__ import annotations

import time

import numpy as np

#: as MAVSDK 4.1's MavlinkDirect delivers them (keys sorted, message_id / message_name first)
SERVO_OUTPUT_RAW_JSON = (
    '{"message_id":36,"message_name":"SERVO_OUTPUT_RAW","port":0,"servo10_raw":0,'
    '"servo11_raw":0,"servo12_raw":0,"servo13_raw":0,"servo14_raw":0,"servo15_raw":0,'
    '"servo16_raw":0,"servo1_raw":1512,"servo2_raw":1498,"servo3_raw":1505,"servo4_raw":1503,'
    '"servo5_raw":900,"servo6_raw":900,"servo7_raw":900,"servo8_raw":900,"servo9_raw":0,'
    '"time_usec":21056000}')
ATTITUDE_TARGET_JSON = (
    '{"message_id":83,"message_name":"ATTITUDE_TARGET","body_pitch_rate":0.0123,'
    '"body_roll_rate":-0.0342,"body_yaw_rate":0.0011,"q":[0.99965,0.0123,-0.0211,0.0087],'
    '"thrust":0.3172,"time_boot_ms":21060,"type_mask":0}')


def _median_us(fn, n: int, warmup: int = 200) -> float:
    clock = time.perf_counter_ns
    ns = np.empty(n)
    for k in range(warmup + n):
        t0 = clock()
        fn()
        t1 = clock()
        if k >= warmup:
            ns[k - warmup] = t1 - t0
    return float(np.median(ns) / 1000.0)


def time_shadow_decode(airframe, step_median_us: float, n: int = 5000) -> dict[str, float]:
    """Median us of one SERVO_OUTPUT_RAW and one ATTITUDE_TARGET delivery (decode + handler),
    their sum per cycle, and that per-cycle cost over step_median_us (EHGO-RLS-DI's update()
    median us, from the same run)."""
    from offboard.app.link.mavsdk_link import decode_fields
    from offboard.app.shadow import Px4Outputs

    src = Px4Outputs(airframe)
    servo = _median_us(lambda: src.on_servo_output_raw(decode_fields(SERVO_OUTPUT_RAW_JSON)), n)
    target = _median_us(lambda: src.on_attitude_target(decode_fields(ATTITUDE_TARGET_JSON)), n)
    if src.motors is None or src.target is None:
        raise RuntimeError("shadow decode benchmark: a message was not taken")
    per_cycle = servo + target
    return {"servo_output_raw_us": servo, "attitude_target_us": target,
            "per_cycle_us": per_cycle, "step_us": step_median_us,
            "per_cycle_over_step": per_cycle / step_median_us}
