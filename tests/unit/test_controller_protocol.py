"""Every registered controller (offboard.control.factory.FLIGHT_CONTROLLERS) satisfies the
Controller protocol and its contract: reset then update give a finite Command with the
documented fields and units, at the period it was built for, pure (the same inputs give the
same output on a second instance: no clock, no I/O, no shared state)."""

from __future__ import annotations

import numpy as np
import pytest

from offboard.airframe import load_airframe
from offboard.control import build_controller
from offboard.control.base import Controller
from offboard.control.factory import FLIGHT_CONTROLLERS
from offboard.types import Command, Measurement, Reference

AF = "paper_hw"
HOVER = Measurement(t=0.0, position=[0.0, 0.0, -2.0], euler=[0.0, 0.0, 0.0],
                    velocity=[0.0, 0.0, 0.0], body_rates=[0.0, 0.0, 0.0])


def _fly(c, n: int = 50) -> list[Command]:
    """n periods of a hover 0.2 m below a reference that moves north at 0.5 m/s."""
    out = []
    c.reset(HOVER, Reference(position=[0.0, 0.0, -2.0]))
    for k in range(1, n + 1):
        t = k * c.dt
        meas = Measurement(t=t, position=[0.0, 0.0, -1.8], euler=[0.0, 0.0, 0.0],
                           velocity=[0.0, 0.0, 0.0], body_rates=[0.0, 0.0, 0.0])
        ref = Reference(position=[0.5 * t, 0.0, -2.0], velocity=[0.5, 0.0, 0.0])
        out.append(c.update(meas, ref))
    return out


def test_every_registered_controller_is_listed():
    assert set(FLIGHT_CONTROLLERS) >= {"ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid",
                                       "px4-native"}


@pytest.mark.parametrize("name", FLIGHT_CONTROLLERS)
def test_controller_protocol_and_contract(name):
    c = build_controller(name, AF, dt=0.004)
    assert isinstance(c, Controller)
    assert c.name == name and c.dt == pytest.approx(0.004)
    cmds = _fly(c)
    for cmd in cmds:
        assert isinstance(cmd, Command) and cmd.is_finite()
        assert np.shape(cmd.torque) == (3,) and np.shape(cmd.attitude) == (3,)
        assert np.shape(cmd.body_rates) == (3,)
    last = cmds[-1]
    af = load_airframe(AF)
    m_g = af.mass * af.g
    if name == "px4-native":
        # the reference asks for no acceleration: hover thrust, level (the autopilot flies it)
        assert last.thrust == pytest.approx(m_g) and np.allclose(last.attitude[:2], 0.0)
    else:
        # 0.2 m below the reference (NED z -1.8 against -2.0): more than hover thrust, up
        assert last.thrust > m_g, (last.thrust, m_g)
        # the reference runs north ahead of the vehicle: nose down (theta_v < 0 in FRD/NED)
        assert last.attitude[1] < 0.0, last.attitude
    # pure: a second instance fed the same sequence gives the same commands
    again = _fly(build_controller(name, AF, dt=0.004))
    for a, b in zip(cmds, again, strict=True):
        assert a.thrust == b.thrust and np.array_equal(a.torque, b.torque)
        assert np.array_equal(a.body_rates, b.body_rates)
