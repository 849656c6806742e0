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
    # the PX4 comparison (results.md, px4.md), two campaigns (faults.md), Table 1, its sweep,
    # placements and their sweep, Section 6.1 (reproduction.md)
    assert blocks >= 9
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


def test_placements_view_shows_each_placement_and_the_nominal_run_from_the_stored_table1():
    import json

    from tools.doc_tables import render_placement_sweep, render_placements

    data = json.loads((RESULTS / "table1.json").read_text())
    out = render_placements(data, terms=("controller",)).splitlines()
    assert len(out) == 2 + 2 + len(data["placements"])  # header, rule, paper, nominal, each
    ctl = data["placements"]["controller"]["controllers"]
    row = next(r for r in out if r.startswith("| controller |"))
    assert f"| {ctl['ehgo-fl']['rmse']:.4f} (" in row  # the terms shown where asked
    assert f"{data['placements']['controller']['improvement_pct']:+.2f} %" in row
    nominal = next(s for s in data["sweep"] if s["relative"] == 0.0)
    assert out[3].startswith(f"| nominal, p = 0 | {nominal['ehgo-rls-di']['rmse']:.4f} | ")
    sweep = render_placement_sweep(data, placements=("controller",)).splitlines()
    ps = [s["relative"] for s in data["placements"]["controller"]["sweep"]]
    assert [r.split(" |")[0] for r in sweep[2:]] == [f"| {p:g}" for p in sorted(ps)]


def test_discrete_renders_every_response_and_a_diverged_one_with_its_reason():
    from tools.doc_tables import render_discrete

    ok = {"diverged": False, "rise_0_100": 0.6211, "rise_10_90": 0.413, "peak": 0.864,
          "overshoot_pct": 7.69, "settling": 1.276}
    ideal = {**ok, "k1": 22.0, "k2": 6.0}
    data = {"T_s": 0.004, "settling_band": 0.02,
            "paper": {"rise_s": 0.628, "peak_s": 0.848, "settling_s": 1.5},
            "steps": {"x": {"remedy": ok, "literal": ok, "ideal_second_order": ideal,
                            "literal_at_once": {"diverged": True, "reason": "blew up",
                                                "stopped_at_s": 0.02}}}}
    out = render_discrete(data).splitlines()
    assert out[0].endswith("| settling 2 % |")
    assert "| x step, remedy | 0.621 | 0.413 | 0.864 | 7.7 % | 1.276 |" in out
    assert "| x literal, at once | DIVERGED: blew up (0.020 s after the step) |  |  |  |  |" in out
    assert out[-1].startswith("| x ideal s^2+6s+22 | ")


def test_hardware_renders_one_mission_by_difference_and_pair():
    from tools.doc_tables import render_hardware

    def row(mission, pair, diff, rls, fl):
        return {"mission": mission, "pair": pair, "difference": diff,
                "ehgo-rls-di": {"rmse": {"total": rls}, "status": "ok"},
                "ehgo-fl": {"rmse": {"total": fl}, "status": "ok"},
                "improvement_pct": {"total": 100 * (fl - rls) / fl}}

    data = {"rows": [row("m", "a", "baseline", 0.45, 0.45), row("m", "b", "baseline", 0.9, 1.2),
                     row("m", "a", "lag", 1.0, 0.5), row("other", "a", "baseline", 9, 9)]}
    out = render_hardware(data, mission="m").splitlines()
    assert out[0] == "| m | a | b |"
    assert out[2] == "| baseline | 0.4500 / 0.4500 (+0.0 %) | 0.9000 / 1.2000 (+25.0 %) |"
    assert out[3] == "| lag | 1.0000 / 0.5000 (-100.0 %) |  |"
    assert len(out) == 4  # the other mission is not shown


def test_sweep_view_lists_every_p_of_the_stored_table1_with_statuses():
    import json

    from tools.doc_tables import render_sweep

    data = json.loads((RESULTS / "table1.json").read_text())
    out = render_sweep(data).splitlines()
    assert len(out) == 2 + len(data["sweep"])
    for row, s in zip(out[2:], data["sweep"], strict=True):
        rls = s["ehgo-rls-di"]
        want = f"{rls['rmse']:.4f}" if rls["rmse"] is not None else rls["status"]
        assert row.startswith(f"| {s['relative']:g} | {want} | "), row
        assert row.endswith(" |  |") == (s["improvement_pct"] is None), row
