"""`offboard tune` end to end on a LocalCluster: 1 + 2 candidates of EHGO-RLS-DI gains on a
2-point grid of 1 s flights, the gains file it writes, resume, and refusing the paper's files."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from offboard.cli import main
from offboard.control.gains import load_gains

REPO = Path(__file__).resolve().parents[2]
GRID = """\
name: tgrid
mission: hold_circle_hold_smooth
t_end: 1.0
sim: windy
controllers: [ehgo-rls-di]
seeds: [0]
grid:
  wind: [0.0, 6.0]
fixed:
  position_error_m: 0.5
"""
TUNE = """\
name: {name}
controller: ehgo-rls-di
base_gains: paper_hw_ekf
grid: {grid}
compare: [dob-csmc]
search: {{candidates: 2, seed: 3}}
parameters:
  translational.k1: [0.5, 2.0]
  rate_lookahead: [0.5, 2.0]
"""


def specs(tmp_path: Path, name: str = "tuned_test") -> Path:
    (tmp_path / "grid.yaml").write_text(GRID)
    t = tmp_path / "tune.yaml"
    t.write_text(TUNE.format(name=name, grid=tmp_path / "grid.yaml"))
    return t


def tune(capsys, *args) -> tuple[int, dict]:
    rc = main(["tune", *args, "--json"])
    return rc, json.loads(capsys.readouterr().out.strip().splitlines()[-1])


@pytest.mark.slow  # starts Dask workers or an `offboard` subprocess
def test_tune_writes_the_best_feasible_candidate_and_resumes(tmp_path, capsys):
    spec = specs(tmp_path)
    out, gdir = tmp_path / "out", tmp_path / "gains"
    gdir.mkdir()
    rc, r = tune(capsys, "--spec", str(spec), "--out", str(out), "--workers", "1",
                 "--gains-dir", str(gdir))
    assert rc == 0
    assert r["flights"] == 3 * 2 + 2 and r["flown_this_run"] == 8
    with open(out / "candidates.csv", newline="") as f:
        cands = list(csv.DictReader(f))
    assert [c["candidate"] for c in cands] == ["0", "1", "2"]
    assert cands[0]["translational.k1"] == "1.0"  # candidate 0 is the base, unchanged
    feas = [c for c in cands if c["feasible"] == "True"]
    best = min(feas, key=lambda c: float(c["median_rmse"]))
    assert r["best"]["index"] == int(best["candidate"])
    assert r["best"]["median_rmse"] == pytest.approx(float(best["median_rmse"]))
    assert r["base"]["median_rmse"] == pytest.approx(float(cands[0]["median_rmse"]))
    assert r["baselines"]["dob-csmc"]["flown"] == 2
    # the written file extends the base and carries the best candidate's factors
    path = Path(r["written"])
    assert path.parent == gdir and path.name == "tuned_test.yaml"
    text = path.read_text()
    assert text.startswith("# written by offboard tune") and "Rerun: offboard tune" in text
    g, base = load_gains(path), load_gains("paper_hw_ekf")
    f_k1 = float(best["translational.k1"])
    assert g.kx1 == pytest.approx(tuple(v * f_k1 for v in base.kx1))
    assert g.eps2 == base.eps2  # untuned keys come from the base
    # resume: nothing flown again, same answer
    rc, r2 = tune(capsys, "--spec", str(spec), "--out", str(out), "--workers", "1",
                  "--gains-dir", str(gdir))
    assert rc == 0 and r2["flown_this_run"] == 0 and r2["best"] == r["best"]


@pytest.mark.slow  # starts Dask workers or an `offboard` subprocess
def test_tune_never_overwrites_a_gains_file_it_did_not_write(tmp_path):
    spec = specs(tmp_path, name="paper_hw")  # the paper's set in config/gains
    before = (REPO / "config/gains/paper_hw.yaml").read_text()
    p = subprocess.run([sys.executable, "-m", "offboard", "tune", "--spec", str(spec),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True,
                       cwd=REPO, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    line, = p.stderr.strip().splitlines()
    assert "name:" in line and "never overwritten" in line
    assert not (tmp_path / "o" / "flights.csv").exists()  # refused before flying
    assert (REPO / "config/gains/paper_hw.yaml").read_text() == before
