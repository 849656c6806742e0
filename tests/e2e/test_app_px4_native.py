"""px4-native: the autopilot's own position controller fed the mission reference through the
same app (SET_POSITION_TARGET_LOCAL_NED with velocity and acceleration feed-forward), against
the bundled vehicle's PX4 v1.14 cascade in lockstep; and the option rules around it."""

import numpy as np
import pytest
from app_support import assert_log_intact, fly_against, vehicle

from offboard.app.flight import FlyOptions, prepare
from offboard.config import ConfigError
from offboard.simulate import simulate

pytestmark = pytest.mark.timeout(120)


@pytest.mark.slow
def test_px4_native_flies_the_square_through_position_setpoints(tmp_path):
    with vehicle() as ep:
        res = fly_against(ep, tmp_path, mission="square", controller="px4-native",
                          output="position")
        stats = ep.vehicle.autopilot.stats
    assert res.end == "complete" and res.failsafe is None, res.failsafe
    # one SET_POSITION_TARGET_LOCAL_NED per cycle, nothing else
    assert stats["setpoints"] > 0.9 * res.timing["cycles"]
    d = assert_log_intact(res.log)
    assert {"sp_x", "sp_vx", "sp_ax", "sp_yaw"} <= set(d)
    tracking = d["phase"] == "tracking"
    # the logged setpoint is the reference itself
    assert abs(d["sp_x"][tracking] - d["xr"][tracking]).max() < 1e-9
    # the mission starts where the vehicle is when offboard becomes active (x_init)
    i0 = int(np.argmax(tracking))
    assert all(d[a + "r"][i0] == d[a][i0] for a in "xyz"), [(d[a][i0], d[a + "r"][i0])
                                                            for a in "xyz"]
    # PX4's cascade follows a 1 m/s square to well under its 4 m legs; a vehicle ignoring the
    # setpoints would sit at the origin (RMSe ~1.5 m per moving axis)
    assert res.rmse["x"] < 0.5 and res.rmse["y"] < 0.5, res.rmse


def test_output_and_controller_must_pair(tmp_path):
    for ctrl, out in (("px4-native", "rates"), ("ehgo-rls-di", "position")):
        with pytest.raises(ConfigError, match="px4-native flies with --output position"):
            prepare(FlyOptions(url="udpin://0.0.0.0:1", controller=ctrl, output=out))


def test_px4_native_has_no_offline_form():
    with pytest.raises(ConfigError, match="px4-native flies only on a vehicle"):
        simulate("px4-native", "square")


def test_unknown_vehicle_is_a_one_line_error(tmp_path):
    from offboard.vehicles import open_vehicle

    with pytest.raises(ConfigError, match=r"--vehicle: expected one of bundled, px4, got 'ardu'"):
        with open_vehicle("ardu", tmp_path):
            pass


def test_px4_without_a_sitl_is_a_one_line_error(tmp_path, monkeypatch):
    from offboard.vehicles import open_vehicle

    monkeypatch.setenv("PX4_SITL", str(tmp_path / "nothing-here"))
    with pytest.raises(ConfigError, match="PX4_SITL") as e:
        with open_vehicle("px4", tmp_path):
            pass
    assert "\n" not in str(e.value)
