"""`offboard campaign` end to end (bundled vehicle, real time): a case that completes and one
that must fail safe, through the real CLI, proxy and vehicle, and the table they write. (30 %
loss is flown from offboard on in test_linkfault_flight: the campaign applies it from arming, as
a bad radio would, where a start-up command can still be lost three times over.)"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from app_support import assert_log_intact

pytestmark = pytest.mark.slow  # every test here flies a vehicle


@pytest.mark.timeout(400)
def test_campaign_loss10_completes_and_outage2_fails_safe_with_logs_intact(tmp_path):
    out = tmp_path / "c"
    run = subprocess.run([sys.executable, "-m", "offboard.cli", "campaign", "--faults",
                          "loss10only,outage2", "--out", str(out)],
                         capture_output=True, text=True, timeout=380)
    assert run.returncode == 0, run.stderr[-2000:]
    rows = {r["name"]: r for r in json.loads((out / "campaign.json").read_text())["rows"]}
    assert set(rows) == {"loss10only", "outage2"}
    assert rows["loss10only"]["end"] == "complete", rows["loss10only"]["end"]
    assert rows["loss10only"]["rmse"] < 0.1, rows["loss10only"]["rmse"]  # campaign: 0.053
    assert rows["outage2"]["end"].startswith("failsafe: stale telemetry"), rows["outage2"]["end"]
    # the stale hold (0.5 s) then leaving offboard: the failsafe fires 0.5-0.8 s into the
    # cut (this flight is also tests/e2e/test_linkfault_flight.py's stale-limit outage; its
    # checks moved here, one 2 s outage both ways flown once)
    o = rows["outage2"]
    assert 0.45 < o["react_s"] < 0.9, o["react_s"]
    assert "telemetry" in o["end"] and "vehicle" in o["end"], o["end"]
    # the app stops streaming into the dead link after the stale hold: the last setpoint
    # (SET_ATTITUDE_TARGET, id 82) the cut swallowed reached the proxy ~0.5-0.8 s into the 2 s
    # cut, not at its end. Timed, not counted: the busy CI machine saw 385 swallowed against
    # ~85 on a quiet one, and a count cannot tell a sender that kept going from a starved proxy
    # thread draining datagrams sent before the cut into it; the last one's time can.
    up = o["proxy"]["up"]
    last_sp = up["outage_last_t"]["82"] - o["proxy"]["outages"][0]["start"]
    assert 0.3 < last_sp < 1.2, (last_sp, up["outage_msgids"])
    d = assert_log_intact(str(Path(o["run_dir"]) / "flight.csv"))
    assert str(d["failsafe"][-1]).startswith("stale telemetry"), d["failsafe"][-1]
    events = (Path(o["run_dir"]) / "events.txt").read_text()
    assert "landed" in events and "disarmed" in events
    for r in rows.values():
        assert all(v["ok"] for v in r["logs"].values()), r["logs"]
        assert "disarmed" in r["vehicle"], r["vehicle"]
    md = (out / "campaign.md").read_text()
    assert md.count("| intact |") == 2, md
