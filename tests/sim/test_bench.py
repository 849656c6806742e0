"""`offboard bench`: structure of the JSON and sanity of the numbers (never their speed)."""

from __future__ import annotations

import json
import math

from offboard.cli import main


def test_bench_json_structure_and_finite_numbers(capsys):
    rc = main(["bench", "--json", "--steps", "300"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res["step_us"]) == {"ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid"}
    for name, d in res["step_us"].items():
        assert 0 < d["median"] <= d["p99"], name
        assert math.isfinite(d["p99"]) and math.isfinite(d["mean"]), name
    assert res["sim_steps_per_s"] > 0 and math.isfinite(res["sim_steps_per_s"])
    assert res["mission_realtime_factor"] > 0
    sim = res["simulation"]
    # the whole 70 s mission was flown at 4 ms, without diverging
    assert sim["control_steps"] == 17501 and abs(sim["sim_s"] - 70.0) < 1e-6
    assert not sim["diverged"]
    comp = sim["components_us"]
    assert set(comp) == {"plant_step", "measurement", "reference", "loop_total"}
    assert all(v > 0 and math.isfinite(v) for v in comp.values())
    # steps/s and the real-time factor describe the same run: RTF = steps/s * dt (one step
    # more than periods flown)
    assert abs(res["mission_realtime_factor"] - res["sim_steps_per_s"] * 0.004) < (
        0.01 * res["mission_realtime_factor"])


def test_bench_text_output_without_simulation(capsys):
    rc = main(["bench", "--steps", "200", "--controllers", "ehgo-rls-di", "--no-sim"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "ehgo-rls-di" in out and "target: ehgo-rls-di median <= 25 us" in out
    assert "control steps/s" not in out


def test_bench_unknown_controller_is_a_one_line_error(capsys):
    rc = main(["bench", "--steps", "10", "--controllers", "lqr", "--no-sim"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert "unknown controller 'lqr'" in err and "\n" not in err


def test_bench_shadow_streams_cost_under_one_controller_step_per_cycle(capsys):
    """A shadow flight's two 250 Hz PX4 streams (SERVO_OUTPUT_RAW, ATTITUDE_TARGET) decoded in
    Python per 4 ms cycle, over EHGO-RLS-DI's step in the same run: measured 0.71-0.72 (11 + 12
    us against 33-34 us, 2026-12-21, load 2-9). Decoding through numpy arrays, pymavlink
    objects or several JSON passes per message would cross 1.5."""
    rc = main(["bench", "--json", "--steps", "3000", "--controllers", "ehgo-rls-di",
               "--no-sim"])
    assert rc == 0
    sd = json.loads(capsys.readouterr().out)["shadow_decode"]
    assert sd["per_cycle_us"] == sd["servo_output_raw_us"] + sd["attitude_target_us"]
    assert 0 < sd["per_cycle_over_step"] < 1.5, sd
