"""Bad mission files fail with one exact line naming the file, the key and the rule."""

import math

import numpy as np
import pytest

from offboard.config import ConfigError
from offboard.mission import load_mission
from offboard.mission.loader import _parse_angle

HEAD = "frame: relative\nstart_altitude: 5\n"
HOLD = "  - {type: hold, duration: 2}\n"


@pytest.mark.parametrize("body,message", [
    (HEAD + "segments:\n  - {type: spiral, duration: 3}\n",
     "segments[0].type: expected one of takeoff, hold, line, circle, figure_eight, sinusoid, "
     "land, excite, got 'spiral'"),
    (HEAD + "segments:\n  - {duration: 3}\n", "segments[0].type: missing required key"),
    (HEAD + "segments:\n" + HOLD + "  - {type: circle, radius: 2, period: 10}\n",
     "segments[1].duration: missing required key"),
    (HEAD + "segments:\n  - {type: circle, duration: 5, radius: -2, period: 10}\n",
     "segments[0].radius: expected a number > 0, got -2"),
    (HEAD + "segments:\n  - {type: circle, duration: 5, radius: 2, period: 0}\n",
     "segments[0].period: expected a number > 0, got 0"),
    (HEAD + "segments:\n  - {type: line, by: [1, 0, 0], speed: 0}\n",
     "segments[0].speed: expected a number > 0, got 0"),
    (HEAD + "segments:\n  - {type: hold, duration: -1}\n",
     "segments[0].duration: expected a number > 0, got -1"),
    (HEAD + "segments:\n  - {type: hold, duration: 2, radius: 3}\n",
     "segments[0].radius: unknown key (misspelt?)"),
    (HEAD + "segmnts: []\n", "segments: missing required key"),
    (HEAD + "segments: []\n", "segments: expected a non-empty list"),
    (HEAD + "segments:\n  - hold\n", "segments[0]: expected a mapping"),
    ("frame: global\nstart_altitude: 5\nsegments:\n" + HOLD,
     "frame: expected one of relative, absolute, got 'global'"),
    ("start_altitude: 5\nsegments:\n" + HOLD, "frame: missing required key"),
    ("frame: relative\nsegments:\n" + HOLD, "start_altitude: missing required key"),
    ("frame: relative\nstart_altitude: -1\nsegments:\n" + HOLD,
     "start_altitude: expected a number >= 0.0, got -1"),
    (HEAD + "joins: literal\nsegments:\n" + HOLD,
     "joins: expected one of smooth, exact, got 'literal'"),
    (HEAD + "durration: 3\nsegments:\n" + HOLD, "durration: unknown key (misspelt?)"),
    (HEAD + "segments:\n  - {type: circle, duration: 5, radius: 2, period: 9, direction: left}\n",
     "segments[0].direction: expected one of cw, ccw, got 'left'"),
    (HEAD + "segments:\n  - {type: circle, duration: 5, radius: 2, period: 9, yaw: north}\n",
     "segments[0].yaw: expected an angle in rad or tangent or center, got 'north'"),
    (HEAD + "segments:\n  - {type: hold, duration: 5, yaw: tangent}\n",
     "segments[0].yaw: expected an angle in rad, got 'tangent'"),
    (HEAD + "segments:\n  - {type: sinusoid, duration: 5, amplitude: 1, phase: [0, x, 0]}\n",
     "segments[0].phase: expected 3 angles in rad (or one for all axes), got [0, 'x', 0]"),
    (HEAD + "segments:\n  - {type: line, to: [1, 0, 0], by: [1, 0, 0]}\n",
     "segments[0].to: expected exactly one of to or by"),
    (HEAD + "segments:\n  - {type: line, by: [0, 0, 0]}\n",
     "segments[0].by: expected a move of non-zero length"),
    (HEAD + "segments:\n  - {type: line, to: [1, 0]}\n",
     "segments[0].to: expected a list of 3 numbers, got [1, 0]"),
    (HEAD + "segments:\n  - {type: line, by: [4, 0, 0], speed: 1, accel: 1, duration: 2}\n",
     "segments[0].duration: expected >= 5.875 s (the move needs that at speed 1), got 2"),
    (HEAD + "segments:\n  - {type: takeoff, altitude: 4}\n",
     "segments[0].altitude: expected above the segment's start (5 m above home), got 4"),
    (HEAD + "segments:\n  - {type: land, altitude: 6}\n",
     "segments[0].altitude: expected below the segment's start (5 m above home), got 6"),
    (HEAD + "blend: 0\nsegments:\n" + HOLD, "blend: expected a number > 0, got 0"),
    (HEAD + "joins: exact\nblend: 1\nsegments:\n" + HOLD, "blend: only used with joins: smooth"),
    (HEAD + "joins: exact\nsegments:\n  - {type: hold, duration: 2, blend: 1}\n",
     "segments[0].blend: only used with joins: smooth"),
    ("- just\n- a list\n", "expected a mapping of keys at top level"),
    (HEAD + "segments: [\n", "not valid YAML at line 4"),
])
def test_bad_mission_files(tmp_path, body, message):
    f = tmp_path / "bad.yaml"
    f.write_text(body)
    with pytest.raises(ConfigError) as e:
        load_mission(f)
    assert str(e.value) == f"{f}: {message}"
    assert "\n" not in str(e.value)


def test_missing_mission_names_the_path():
    with pytest.raises(ConfigError, match=r"^no_such_mission: file not found$"):
        load_mission("no_such_mission")


def test_minimal_file_defaults(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(HEAD + "segments:\n" + HOLD)
    m = load_mission(f)
    assert (m.name, m.description, m.joins, m.duration) == ("mine", "", "smooth", 2.0)
    assert m.segments[0].name == "hold"


def test_angles_accept_pi_text():
    assert _parse_angle("pi/2") == math.pi / 2
    assert _parse_angle("-pi") == -math.pi
    assert _parse_angle("3pi/2") == 1.5 * math.pi
    assert _parse_angle("1.5*pi") == 1.5 * math.pi
    assert _parse_angle(0.25) == 0.25
    assert _parse_angle("pie") is None and _parse_angle(True) is None
    assert _parse_angle("pi/0") is None


def test_excite_segment_carries_its_doublets_into_the_reference(tmp_path):
    from offboard.mission import load_mission

    f = tmp_path / "x.yaml"
    f.write_text(HEAD + "segments:\n" + HOLD + "  - {type: excite, axis: pitch, amplitude: 1.2, "
                 "width: 0.2, count: 2, gap: 0.5}\n")
    m = load_mission(f).with_origin((0.0, 0.0, -5.0), 0.0)
    t0 = m.segments[1].t_start
    assert m.segments[1].t_end - t0 == pytest.approx(2 * (2 * 0.2 + 0.5))
    assert m.reference(t0 - 0.1).excitation is None
    assert m.reference(t0 + 0.1).excitation.body_rates == (0.0, 1.2, 0.0)
    assert m.reference(t0 + 0.3).excitation.body_rates == (0.0, -1.2, 0.0)
    assert m.reference(t0 + 0.5).excitation.body_rates == (0.0, 0.0, 0.0)
    ref = m.reference(t0 + 0.1)
    assert ref.position == pytest.approx(m.reference(t0 - 0.1).position)  # holds position
    f.write_text(HEAD + "segments:\n  - {type: excite, axis: thrust, amplitude: 0.7}\n")
    with pytest.raises(ConfigError, match=r"segments\[0\].amplitude: expected a thrust fraction"):
        load_mission(f)


def test_excite_chirp_sweeps_from_f0_to_f1_then_rests(tmp_path):
    from offboard.mission import load_mission

    f = tmp_path / "x.yaml"
    f.write_text(HEAD + "segments:\n" + HOLD + "  - {type: excite, axis: roll, shape: chirp, "
                 "amplitude: 1.0, f0: 2.0, f1: 12.0, width: 5.0, count: 1, gap: 1.0}\n")
    m = load_mission(f).with_origin((0.0, 0.0, -5.0), 0.0)
    seg = m.segments[1]
    assert seg.t_end - seg.t_start == pytest.approx(6.0)
    t = np.arange(0.0, 6.0, 0.001)
    v = np.array([m.reference(seg.t_start + x).excitation.body_rates[0] for x in t])
    assert np.max(np.abs(v)) == pytest.approx(1.0, abs=1e-3) and np.all(v[t > 5.0] == 0.0)
    # frequency from the zero crossings: f0 + (f1 - f0) t / width, 2 Hz at 0 and 12 Hz at 5 s
    z = t[2:5000][np.diff(np.signbit(v[1:5000])) != 0]
    for a, b in ((z[0], z[1]), (z[-2], z[-1])):
        assert 1 / (2 * (b - a)) == pytest.approx(2.0 + 2.0 * (a + b) / 2, rel=0.02)
    assert z[0] < 0.3 and z[-1] > 4.9
    f.write_text(HEAD + "segments:\n  - {type: excite, axis: yaw, shape: chirp, amplitude: 1, "
                 "f0: 5, f1: 3}\n")
    with pytest.raises(ConfigError, match=r"segments\[0\].f1: expected f1 above f0"):
        load_mission(f)
