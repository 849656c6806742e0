"""Measured-result tables in docs/ are generated from docs/results/*.yaml (tools/doc_tables.py):
every generated table matches its data file, and the renderer computes what it claims."""

from __future__ import annotations

import yaml

from tools.doc_tables import RESULTS, documents, regenerate, render, render_campaign


def test_every_generated_table_matches_its_result_file():
    stale, blocks = [], 0
    for doc in documents():
        text = doc.read_text()
        blocks += text.count("<!-- table ")
        _, changed = regenerate(text)
        stale += [f"{doc.name}: {n}" for n in changed]
    assert blocks >= 4  # the PX4 comparison (results.md, px4.md), two campaigns (faults.md)
    assert stale == [], f"run `python -m tools.doc_tables` (or fix the data file): {stale}"


def test_render_computes_the_ratio_and_shows_axes_only_where_asked():
    data = {"controllers": ["a", "b"], "ratio": ["a", "b"],
            "runs": [{"id": "r1", "label": "m", "against": "estimate",
                      "rmse": {"a": {"total": 0.1, "x": 0.05}, "b": {"total": 0.4}}},
                     {"id": "r2", "label": "m", "against": "ground truth",
                      "rmse": {"a": {"total": 0.3, "x": 0.2}}}]}
    out = render(data, digits=2, axes="estimate").splitlines()
    assert out[2] == "| m | estimate | 0.10 (x 0.050) | 0.40 | 0.25 |"
    assert out[3] == "| m | ground truth | 0.30 |  |  |"  # no axes, no ratio without b
    assert render(data, runs=("r2",)).count("\n") == 3  # header, rule, one run


def test_a_stored_campaign_renders_as_the_campaign_formats_it():
    import json

    from offboard.campaign import CASES

    data = json.loads((RESULTS / "campaign_px4.json").read_text())
    names = {c.name for c in CASES}
    assert data["rows"] and all(r["name"] in names for r in data["rows"])
    out = render_campaign(data, cols=("fault", "rmse", "react_s")).splitlines()
    assert out[0] == "| fault | rmse | react_s |"
    gps = next(r for r in data["rows"] if r["name"] == "gps")
    assert f"| PX4 GPS loss | {gps['rmse']:.4f} | {gps['react_s']:.3f} |" in out


def test_table1_renders_the_stored_reproduction_beside_the_paper():
    import json

    from tools.doc_tables import render_table1

    data = json.loads((RESULTS / "table1.json").read_text())
    out = render_table1(data).splitlines()
    rls = data["controllers"]["ehgo-rls-di"]
    assert out[2].startswith(f"| EHGO-RLS-DI | 3.1233 | {rls['rmse']:.4f} | ")
    assert out[-1].startswith("| RLS-DI better than FL by | 15.78 % | ")


def test_result_files_name_their_command_and_every_run_is_complete():
    for f in sorted(RESULTS.glob("*.yaml")):
        text = f.read_text()
        assert "offboard " in text.split("controllers:")[0], f  # the command in the header
        data = yaml.safe_load(text)
        ids = [r["id"] for r in data["runs"]]
        assert len(ids) == len(set(ids)), f
        for r in data["runs"]:
            assert r["against"] in ("estimate", "ground truth"), (f, r["id"])
            assert set(r["rmse"]) <= set(data["controllers"]), (f, r["id"])
            assert all(v["total"] > 0 for v in r["rmse"].values()), (f, r["id"])
