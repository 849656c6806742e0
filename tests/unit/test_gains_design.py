"""offboard gains design: the px4_sih derivation as code reproduces the hand-made file on its own
airframe, and moves the poles the way the rule says on a slower, heavier vehicle."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.control.gains import load_gains
from offboard.gains_design import design


def _compare(a, b) -> list[str]:
    """Names of the Gains fields that differ (numbers to 1e-6 relative)."""
    out = []
    for f in dataclasses.fields(a):
        if f.name in ("name", "file", "source", "notes"):
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x):
            out += [f"{f.name}.{n}" for n in _compare(x, y)]
        elif isinstance(x, (tuple, np.ndarray, float, int)) and not isinstance(x, bool):
            if not np.allclose(np.asarray(x, float), np.asarray(y, float), rtol=1e-6, atol=0):
                out.append(f.name)
        elif x != y:
            out.append(f.name)
    return out


def test_design_on_px4_sih_reproduces_the_hand_made_gains(tmp_path):
    out = tmp_path / "d.yaml"
    out.write_text(design(load_airframe("px4_sih"), "d").yaml("px4_sih"))
    assert _compare(load_gains(out), load_gains("px4_sih")) == []


def test_design_slows_down_for_a_heavy_laggy_vehicle(tmp_path):
    heavy = dataclasses.replace(load_airframe("px4_sih"), mass=2.4, rotor_max_thrust=9.0,
                                motor_time_constant=0.08, delay=0.005)
    d = design(heavy, "heavy")
    assert d.lam < 1.0 and d.yaw_pole < 2.5  # less margin through 80 ms motors
    # T/W 1.53: the tilt limit and the climb margin, not the attitude loop, limit x/y and z
    assert d.max_tilt < 0.785 and d.s_t[2] < d.s_t[0] <= d.lam
    assert d.obs_q == pytest.approx(0.25 / 0.08)
    fast = dataclasses.replace(load_airframe("px4_sih"), motor_time_constant=0.02)
    assert design(fast, "fast").obs_q == 5.0  # never faster than px4_sih's (delay tolerance)
    out = tmp_path / "h.yaml"
    out.write_text(d.yaml("heavy"))
    assert load_gains(out).kx1 == pytest.approx([8 * v ** 2 for v in d.s_t])


def test_design_from_the_identified_default_sih_is_within_15_percent_of_px4_sih(tmp_path):
    """config/airframes/sih_default_id.yaml: `offboard identify` of PX4's default SIH quad
    (motor lag 46 ms against 50, delay 4 ms). Every designed number within 15 % of the hand-made
    px4_sih gains (the issue's bar): gains and, for the observers, their poles (the design
    variable)."""
    out = tmp_path / "d.yaml"
    out.write_text(design(load_airframe("sih_default_id"), "d").yaml("sih_default_id"))
    a, b = load_gains(out), load_gains("px4_sih")
    pairs = {"kx1": (a.kx1, b.kx1), "kx2": (a.kx2, b.kx2), "tilt": (a.max_tilt, b.max_tilt),
             "k_theta": ((a.k_theta1, a.k_theta2), (b.k_theta1, b.k_theta2)),
             "k_psi": (a.k_psi, b.k_psi), "lookahead": (a.rate_lookahead, b.rate_lookahead),
             "obs_t": (np.sort(a.observer.poles("translational").real),
                       np.sort(b.observer.poles("translational").real)),
             "obs_r": (np.sort(a.observer.poles("rotational").real),
                       np.sort(b.observer.poles("rotational").real))}
    far = {k: (x, y) for k, (x, y) in pairs.items()
           if not np.allclose(np.asarray(x, float), np.asarray(y, float), rtol=0.15)}
    assert not far, far
