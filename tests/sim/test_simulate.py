import json
import math

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.cli import main
from offboard.log import read_log
from offboard.mission import load_mission
from offboard.simulate import simulate
from offboard.types import Command
from sim.environment import Environment, load_environment

HW = load_airframe("paper_hw")


class Falling:
    """A controller that does nothing: the vehicle falls (divergence must be flagged)."""

    name = "falling"
    dt = 0.004

    def reset(self, meas, ref):
        pass

    def update(self, meas, ref):
        return Command(0.0, [0, 0, 0], [0, 0, 0], [0, 0, 0])


class NanAfter(Falling):
    name = "nan"

    def update(self, meas, ref):
        T = float("nan") if meas.t > 0.1 else HW.mass * HW.g
        return Command(T, [0, 0, 0], [0, 0, 0], [0, 0, 0])


@pytest.mark.parametrize("name", ["ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid"])
def test_every_controller_holds_hover(name):
    r = simulate(name, "hold_circle_hold", HW, "default", t_end=10.0)
    assert not r.diverged
    assert r.rmse["total"] < 0.05, r.rmse
    # it started hovering at x_init = (0, 0, -start_altitude) and stayed there
    assert np.allclose([r.arrays["x_true"][-1], r.arrays["y_true"][-1]], 0, atol=0.05)
    assert r.arrays["z_true"][-1] == pytest.approx(-5.0, abs=0.05)


@pytest.mark.slow
def test_hold_circle_hold_in_wind_through_the_rotors():
    env = load_environment("windy")
    r = simulate("ehgo-rls-di", "hold_circle_hold_smooth", HW, env, output="rotors", seed=1)
    assert not r.diverged and r.steps == 17501
    assert r.rmse_window == (0.0, 70.0)
    # regression pin for the smooth mission in 3.2 m/s gusts: measured 0.70 total (seeds 0
    # and 1), of which y 0.55-0.60 m is the steady offset the paper_hw second-order EHGO
    # leaves against the mean-wind drag (0.45 m/s^2); DOB-CSMC flies the same wind at 0.04
    assert r.rmse["total"] < 1.2
    assert r.rmse["z"] < 0.1
    # the wind was really there: gusts vary, mean blows east (from 270 deg); the 70 s mean of
    # a gust with an 11 s correlation time wanders, so allow 3 sigma_u = 1.9 m/s
    assert np.mean(r.arrays["wind_y"]) == pytest.approx(3.2, abs=1.9)
    assert abs(np.mean(r.arrays["wind_x"])) < 1.9
    assert np.std(r.arrays["wind_y"]) > 0.05


def test_same_seed_same_flight_and_other_seed_differs():
    env = load_environment("windy")
    a = simulate("ehgo-fl", "hold_circle_hold_smooth", HW, env, t_end=3.0, seed=5)
    b = simulate("ehgo-fl", "hold_circle_hold_smooth", HW, env, t_end=3.0, seed=5)
    c = simulate("ehgo-fl", "hold_circle_hold_smooth", HW, env, t_end=3.0, seed=6)
    assert np.array_equal(a.arrays["y"], b.arrays["y"])
    assert not np.allclose(a.arrays["y"], c.arrays["y"])


def test_divergence_stops_early_and_is_flagged():
    sim_af = load_airframe("paper_sim")  # no drag: an exact free fall
    r = simulate(Falling(), "hold_circle_hold", sim_af, Environment(), diverge_bound=10.0)
    assert r.diverged and "position error" in r.reason
    # free fall from rest: 10 m error after sqrt(2 * 10 / g) s
    assert r.arrays["t"][-1] == pytest.approx(math.sqrt(20 / sim_af.g), abs=0.005)
    assert math.isnan(r.rmse["total"])
    n = simulate(NanAfter(), "hold_circle_hold", HW, Environment())
    assert n.diverged and "non-finite" in n.reason and n.arrays["t"][-1] < 0.2


def test_absolute_mission_starts_on_the_reference_or_given_state():
    m = load_mission("paper_sim")
    r = simulate(Falling(), m, load_airframe("paper_sim"), Environment(), t_end=0.04)
    assert np.allclose([r.arrays["x_true"][0], r.arrays["y_true"][0], r.arrays["z_true"][0]],
                       m.reference(0.0).position)
    r = simulate(Falling(), m, load_airframe("paper_sim"), Environment(), t_end=0.04,
                 initial={"position": (1, 1, 1), "velocity": (0.2, -0.1, 0.1)})
    assert r.arrays["x_true"][0] == 1.0 and r.arrays["vy_true"][0] == -0.1


def test_log_file_matches_the_result(tmp_path):
    p = tmp_path / "sim.csv"
    r = simulate("ehgo-rls-di", "hold_circle_hold", HW, "default", t_end=16.0, log=p)
    d = read_log(p)
    assert len(d["t"]) == r.steps
    assert np.allclose(d["y"], r.arrays["y"], atol=1e-8)
    assert np.allclose(d["z_true"], r.arrays["z_true"], atol=1e-8)
    assert set(d["segment"]) == {"hold", "circle"}


def test_cli_json_and_errors(tmp_path, capsys):
    rc = main(["simulate", "--mission", "hold_circle_hold", "--controller", "ehgo-rls-di",
               "--t-end", "2", "--json", "--wind", "2.0", "--seed", "3"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and set(out["rmse"]) == {"x", "y", "z", "psi", "total"}
    assert out["seed"] == 3 and "Dryden" in out["environment"] and out["diverged"] is False
    rc = main(["simulate", "--mission", "hold_circle_hold", "--controller", "ehgo-fl",
               "--t-end", "1", "--json", "--window", "0.5:"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["window_s"] == [0.5, 1.0]
    assert main(["simulate", "--mission", "hold_circle_hold", "--controller", "ehgo-fl",
                 "--window", "x"]) == 2
    assert "--window" in capsys.readouterr().err
    assert main(["simulate", "--mission", "nope", "--controller", "ehgo-rls-di"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err
    assert main(["simulate", "--mission", "hold_circle_hold", "--controller", "bogus"]) == 2
    assert "unknown controller" in capsys.readouterr().err
    assert main(["simulate", "--mission", "hold_circle_hold", "--controller", "pid",
                 "--wind", "-1"]) == 2
    assert main(["simulate", "--mission", "hold_circle_hold", "--controller", "pid",
                 "--log", "/proc/no/such.csv"]) == 2
    assert "--log: cannot write" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("noise: {position: -1}\n")
    assert main(["simulate", "--mission", "hold_circle_hold", "--controller", "pid",
                 "--sim", str(bad)]) == 2
    assert "noise.position" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_table_and_plot(tmp_path, capsys):
    png = tmp_path / "f.png"
    rc = main(["simulate", "--mission", "hold_circle_hold", "--controller", "ehgo-fl",
               "--t-end", "1", "--plot", str(png)])
    out = capsys.readouterr().out
    assert rc == 0 and "paper" in out and "0.7714" in out  # Table 2 EHGO-FL total beside ours
    assert png.stat().st_size > 10_000


def test_offline_loop_speed(monkeypatch):
    """The plant side must leave room for >= 10,000 control steps/s (issue 2): that number is
    reported by `offboard bench` (tests/sim/test_bench.py checks it is there). Here: the compiled
    kernel is in use, i.e. the loop (zero-cost controller: only loop, plant, mission and
    recording count) is much faster than the same loop on the kernel's pure-Python source,
    both measured in this run."""
    import sim.plant as plant

    class Hover(Falling):
        def update(self, meas, ref):
            return Command(HW.mass * HW.g, [0, 0, 0], [0, 0, 0], [0, 0, 0])

    kernels = {k: getattr(plant, k) for k in ("_rhs", "_ground", "_step")}
    simulate(Hover(), "hold_circle_hold", HW, Environment(), t_end=0.1)  # warm up (jit cache)
    compiled, pure = [], []
    for _ in range(3):  # interleaved, best of 3: a burst of load hits one run, not the ratio
        compiled.append(simulate(Hover(), "hold_circle_hold", HW, Environment(),
                                 t_end=2.0).steps_per_s)
        for k, f in kernels.items():  # no numba: the same functions as plain Python
            monkeypatch.setattr(plant, k, getattr(f, "py_func", f))
        pure.append(simulate(Hover(), "hold_circle_hold", HW, Environment(),
                             t_end=0.2).steps_per_s)
        monkeypatch.undo()
    ratio = max(compiled) / max(pure)
    # bound: same-run ratio, measured 6-16x idle and with 2 CPU hogs; 1x when the kernel is lost
    assert ratio >= 3.0, f"compiled {max(compiled):,.0f} vs pure {max(pure):,.0f} steps/s"
