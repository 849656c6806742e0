"""`offboard campaign` end to end (bundled vehicle, real time): a case that completes and one
that must fail safe, through the real CLI, proxy and vehicle, and the table they write. (30 %
loss is flown from offboard on in test_linkfault_flight: the campaign applies it from arming, as
a bad radio would, where a start-up command can still be lost three times over.)"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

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
    # the stale hold (0.5 s) then the failsafe, timed from the cut
    assert 0.4 < rows["outage2"]["react_s"] < 1.0, rows["outage2"]["react_s"]
    for r in rows.values():
        assert all(v["ok"] for v in r["logs"].values()), r["logs"]
        assert "disarmed" in r["vehicle"], r["vehicle"]
    md = (out / "campaign.md").read_text()
    assert md.count("| intact |") == 2, md
