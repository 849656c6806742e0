"""`offboard missions`: one line per bundled mission; a bad file is one line and exit 2."""

import json
import subprocess
import sys

import pytest

from offboard.cli import main
from offboard.mission import bundled_missions, load_mission


def test_lists_every_bundled_mission(capsys):
    assert main(["missions"]) == 0
    lines = capsys.readouterr().out.splitlines()
    missions = [load_mission(p) for p in bundled_missions()]
    assert len(lines) == len(missions) >= 6
    for line, m in zip(lines, missions, strict=True):
        assert line.split()[0] == m.name
        assert f"{m.duration:.1f} s" in line and m.frame in line and m.description in line
    hch = next(line for line in lines if line.startswith("hold_circle_hold "))
    assert "70.0 s" in hch and "exact" in hch and "circle r=2.5m T=20s 40s" in hch


def test_json_and_single_mission(capsys):
    assert main(["missions", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["errors"] == [] and len(data["missions"]) == len(bundled_missions())
    assert main(["missions", "hold_circle_hold"]) == 0
    out = capsys.readouterr().out
    assert "15.00 -   55.00 s  circle" in out


def test_bad_file_is_one_line_and_exit_2(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("frame: relative\nstart_altitude: 1\nsegments:\n  - {type: hover, duration: 1}\n")
    p = subprocess.run([sys.executable, "-m", "offboard", "missions", str(f)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.strip().splitlines() == [
        f"offboard missions: error: {f}: segments[0].type: expected one of takeoff, hold, line, "
        "circle, figure_eight, sinusoid, land, excite, got 'hover'"]


@pytest.mark.slow
def test_plot_one_mission(tmp_path, capsys):
    out = tmp_path / "m.png"
    assert main(["missions", "hold_circle_hold_smooth", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert main(["missions", "--plot", str(out)]) == 2  # a plot needs one mission
    assert "--plot needs a mission" in capsys.readouterr().err
