"""Unit tests of the app's pure parts: safety limits/monitor, output adapters, unit conversion."""

import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.app.link.mavsdk_link import DEG, Latest
from offboard.app.output import make_output
from offboard.app.safety import SafetyMonitor, load_safety
from offboard.config import ConfigError
from offboard.types import Command, Measurement


def _cmd(thrust=11.4, torque=(0.0, 0.0, 0.0), rates=(0.1, -0.2, 0.3), est=None):
    return Command(thrust, np.array(torque), np.zeros(3), np.array(rates), est or {})


def test_default_limits_load():
    lim = load_safety()
    assert lim.geofence_radius > 2.5  # the 2.5 m circle must fit
    assert 0 < lim.tilt_limit < math.pi / 2
    assert lim.prestream_time > 1.0  # PX4 needs > 1 s of setpoints


def test_bad_safety_file_one_line(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("geofence: {radius: 10, altitude_min: 5, altitude_max: 2}\ntilt_limit: 40\n"
                 "stale: {cycles: 3, hold_time: 0.1}\nlink_lost_time: 2\nland_on_failsafe: true\n")
    with pytest.raises(ConfigError) as e:
        load_safety(p)
    assert "altitude_max" in str(e.value) and "\n" not in str(e.value)
    # an unknown key in an otherwise valid file is named (a typo must not silently keep the
    # default limit)
    p.write_text(p.read_text().replace("altitude_min: 5, altitude_max: 2",
                                       "altitude_min: 1, altitude_max: 20") + "tilt_limt: 3\n")
    with pytest.raises(ConfigError) as e:
        load_safety(p)
    assert "tilt_limt" in str(e.value) and "\n" not in str(e.value)


def test_monitor_geofence_tilt_nan():
    mon = SafetyMonitor(load_safety(), home=np.zeros(3))
    ok = Measurement(0.0, [1.0, 1.0, -5.0], [0.1, 0.1, 0.0])
    assert mon.check_measurement(ok) is None
    assert mon.check_measurement(Measurement(0, [20.0, 0, -5], [0, 0, 0])).startswith("geofence")
    assert "altitude" in mon.check_measurement(Measurement(0, [0, 0, -30.0], [0, 0, 0]))
    low = Measurement(0, [0, 0, -0.1], [0, 0, 0])
    assert mon.check_measurement(low, tracking=True).startswith("geofence")
    assert mon.check_measurement(low, tracking=False) is None
    assert mon.check_measurement(Measurement(0, [0, 0, -5], [1.2, 0, 0])).startswith("tilt")
    assert mon.check_measurement(Measurement(0, [np.nan, 0, -5], [0, 0, 0])).startswith("nan")
    assert mon.check_command(_cmd()) is None
    assert mon.check_command(_cmd(thrust=np.inf)).startswith("nan")
    bad = mon.check_command(_cmd(est={"sigma_X": np.array([0.0, np.nan, 0.0])}))
    assert "sigma_X" in bad


def test_actuator_output_round_trip():
    af = load_airframe("paper_hw")
    out = make_output("actuator", af)
    sp = out.convert(_cmd(thrust=af.mass * af.g, torque=(0.05, -0.02, 0.01)))
    assert sp.shape == (4,)
    assert 0 < sp[3] < 1 and sp[0] > 0 > sp[1]
    thrust, tau = out.norm.from_actuator(sp)
    assert thrust == pytest.approx(af.mass * af.g)
    assert np.allclose(tau, [0.05, -0.02, 0.01])
    assert out.neutral()[3] == pytest.approx(sp[3])


def test_rates_output_passes_body_rates_and_thrust():
    af = load_airframe("paper_hw")
    out = make_output("rates", af)
    sp = out.convert(_cmd(thrust=af.mass * af.g, rates=(0.1, -0.2, 0.3)))
    assert np.allclose(sp[:3], [0.1, -0.2, 0.3])
    assert sp[3] == pytest.approx(af.hover_thrust)
    with pytest.raises(ValueError):
        make_output("torque", af)
    with pytest.raises(ValueError, match="needs the px4-native controller"):
        make_output("position", af).convert(_cmd(thrust=af.mass * af.g, rates=(0, 0, 0)))


def test_latest_keeps_only_newest():
    slot = Latest("x")
    assert slot.age() == math.inf
    for i in range(100):
        slot.put(i)
    assert slot.sample.value == 99 and slot.seq == 100
    assert 0 <= slot.age() < 1.0
    assert 180 * DEG == pytest.approx(math.pi)


def test_tlog_reencodes_json_messages_readable_by_pymavlink(tmp_path):
    from pymavlink import mavutil

    from offboard.app.tlog import TlogWriter

    w = TlogWriter(tmp_path / "x.tlog")
    w._q.append((1000.0, "ATTITUDE", 1, 1, '{"time_boot_ms": 1234, "roll": 0.1, "pitch": -0.2,'
                 ' "yaw": 0.3, "rollspeed": 0, "pitchspeed": 0, "yawspeed": 0}'))
    w._q.append((1000.1, "STATUSTEXT", 1, 1, '{"severity": 4, "text": "Failsafe: offboard lost",'
                 ' "id": 0, "chunk_seq": 0}'))
    w._q.append((1000.2, "SET_ACTUATOR_CONTROL_TARGET", 245, 190,
                 '{"time_usec": 5, "group_mlx": 0, "target_system": 1, "target_component": 1,'
                 ' "controls": [0.1, 0.2, 0.3, 0.5, 0, 0, 0, 0]}'))
    w._q.append((1000.3, "NOT_A_MESSAGE", 1, 1, "{}"))
    w.close()
    assert w.written == 3 and w.skipped == 1
    m = mavutil.mavlink_connection(str(tmp_path / "x.tlog"))
    msgs = []
    while (msg := m.recv_match()) is not None:
        msgs.append(msg)
    assert [x.get_type() for x in msgs] == ["ATTITUDE", "STATUSTEXT",
                                            "SET_ACTUATOR_CONTROL_TARGET"]
    assert msgs[0].time_boot_ms == 1234 and abs(msgs[0].pitch + 0.2) < 1e-6
    assert msgs[1].text == "Failsafe: offboard lost"
    assert abs(msgs[2].controls[3] - 0.5) < 1e-6 and msgs[2].get_srcSystem() == 245
    assert abs(msgs[0]._timestamp - 1000.0) < 1e-3


def test_rate_lookahead_formula_makes_pxs_rate_loop_deliver_the_torque():
    """t_r = (I + K D S) / (K P S): PX4's rate loop (offboard.control.cascade.RateController,
    the one the bundled vehicle runs, with PX4's torque per unit S) fed omega_sp = omega +
    t_r alpha_d gives the angular acceleration alpha_d, before its integrator has had time to
    add (first 40 ms). Without the D term's share (t_r = I / (K P S)) it falls ~25 % short."""
    from offboard.allocation import px4_torque_scale
    from offboard.control.cascade import RateController, RateGains
    from offboard.lookahead import rate_lookahead_from_params

    af = load_airframe("px4_sih")
    params = {f"MC_{ax}RATE_{k}": v for ax, (p, d) in
              {"ROLL": (0.15, 0.003), "PITCH": (0.15, 0.003), "YAW": (0.2, 0.0)}.items()
              for k, v in (("P", p), ("D", d), ("K", 1.0))}
    tr = rate_lookahead_from_params(params, af)
    assert tr == pytest.approx((0.0789, 0.0789, 0.375), abs=5e-4)
    S, inertia = px4_torque_scale(af), np.asarray(af.inertia)

    def achieved(t_r):
        rc = RateController(RateGains(yaw_torque_cutoff=0.0), S)
        w, dt, alpha_d = np.zeros(3), 0.001, np.array([2.0, -1.0, 0.0])
        for _ in range(40):
            w = w + dt * rc.update(dt, w, w + np.asarray(t_r) * alpha_d) / inertia
        return w[:2] / (40 * dt) / alpha_d[:2]

    assert np.allclose(achieved(tr), 1.0, atol=0.12)
    naive = tuple(inertia[i] / (0.15 * S[i]) for i in range(3))
    assert np.all(achieved(naive) < 0.85)


def test_link_command_unanswered_is_sent_again_and_a_refusal_is_not():
    """MavsdkLink._act: a TIMEOUT (MAVSDK's own retries all lost, as on a bursty radio: the
    campaign's burst-loss flight gave up at start-up) is sent again, up to 3 in all; a refusal
    (DENIED) is final at once; the error is one line saying how many attempts were made."""
    import asyncio
    import enum

    from offboard.app.link.mavsdk_link import LinkError, MavsdkLink

    class Result(enum.Enum):
        TIMEOUT = 1
        DENIED = 2
        PARAMETER_ERROR = 3

    class Err(Exception):
        def __init__(self, result):
            super().__init__(result.name)
            self.result = result

    def command(answers):
        calls = []

        async def call():
            calls.append(1)
            a = answers[len(calls) - 1]
            if a is not None:
                raise Err(a)
        return call, calls

    link = MavsdkLink()  # no connection: _act only calls what it is given
    link.authority.claim("AUTO.LOITER")  # flight commands need the app to hold authority
    call, calls = command([Result.TIMEOUT, Result.TIMEOUT, None])
    asyncio.run(link._act("arm", call))
    assert len(calls) == 3
    call, calls = command([Result.TIMEOUT] * 3)
    with pytest.raises(LinkError, match=r"^arm failed \(3 attempts\): TIMEOUT$"):
        asyncio.run(link._act("arm", call))
    call, calls = command([Result.DENIED])
    with pytest.raises(LinkError, match=r"^arm failed: DENIED$"):
        asyncio.run(link._act("arm", call))
    assert len(calls) == 1
    call, calls = command([Result.PARAMETER_ERROR, None])  # a lost parameter echo, if said so
    asyncio.run(link._act("set takeoff altitude", call, lost=("TIMEOUT", "PARAMETER_ERROR")))
    assert len(calls) == 2
    call, calls = command([Result.TIMEOUT, None])
    with pytest.raises(LinkError, match=r"^offboard stop failed: TIMEOUT$"):
        asyncio.run(link._act("offboard stop", call, repeat=False))
    assert len(calls) == 1


def test_check_logs_owes_no_flight_log_for_an_app_that_stopped_before_arming(tmp_path):
    """offboard.campaign.check_logs: no flight.csv is fine before arming, lost after it."""
    from offboard.campaign import check_logs

    (tmp_path / "events.txt").write_text(
        "[   0.010 s] connected to udpin://0.0.0.0:1: autopilot found in 1.72 s\n")
    assert check_logs(tmp_path, None)["csv"] == {"ok": True, "rows": 0, "no_flight": True}
    # armed, then no flight.csv: that is a lost log
    (tmp_path / "events.txt").write_text("[   0.010 s] connected\n[   1.000 s] armed\n")
    assert check_logs(tmp_path, None)["csv"]["ok"] is False


@pytest.mark.parametrize("text, msg", [
    ("params: {EKF2_GYR_NOISE: fast}", "params.EKF2_GYR_NOISE: expected a number"),
    ("params: {ekf2_gyr_noise: 0.09}", "params.ekf2_gyr_noise: expected a PX4 parameter name"),
    ("parms: {EKF2_GYR_NOISE: 0.09}", "params"),
])
def test_px4_sitl_params_file_errors_are_one_line(tmp_path, text, msg):
    from offboard.config import ConfigError
    from offboard.px4_sitl import load_sitl_params, param_environment

    p = tmp_path / "px4_sitl.yaml"
    p.write_text(text + "\n")
    with pytest.raises(ConfigError) as e:
        load_sitl_params(p)
    assert msg in str(e.value) and "\n" not in str(e.value) and str(p) in str(e.value)
    # the shipped file: SIH's noise, as PX4_PARAM_* for rcS
    env = param_environment(load_sitl_params())
    assert env["PX4_PARAM_EKF2_GYR_NOISE"] == "0.09" and env["PX4_PARAM_EKF2_ACC_NOISE"] == "1"


def test_battery_check_acts_after_the_hold_time_and_ignores_unknown_readings():
    from offboard.app.safety import BatteryCheck, load_safety

    lim = load_safety("default")
    assert lim.battery_min_remaining == pytest.approx(0.20)
    b = BatteryCheck(lim)
    assert b.update(0.0, None) is None
    assert b.update(0.0, (float("nan"), float("nan"))) is None  # not reported
    assert b.update(0.0, (-1.0, 12.0)) is None  # MAVLink's "unknown" remaining
    assert b.update(1.0, (0.19, 11.0)) is None  # below, not yet for hold_time
    assert b.update(2.0, (0.25, 11.5)) is None  # a dip that recovered resets the timer
    assert b.update(3.0, (0.18, 11.0)) is None
    reason = b.update(3.0 + lim.battery_hold_time, (0.17, 11.0))
    assert reason is not None and reason.startswith("battery low: 17 % remaining < 20 %")
