"""Gains files: the bundled ones load; every kind of bad file fails with a one-line message
naming the file, the key and the rule; the factory's errors."""

import re
import warnings

import pytest
import yaml

from offboard.airframe import load_airframe
from offboard.config import ConfigError
from offboard.control import CONTROLLERS, build_controller, load_gains
from offboard.control.gains import GAINS_DIR, check_discrete

AF = load_airframe("paper_hw")


@pytest.mark.parametrize("name", sorted(p.stem for p in GAINS_DIR.glob("*.yaml")))
def test_bundled_files_load(name):
    g = load_gains(name)
    assert g.name == name and 0 < g.eps3 < g.eps2 < g.eps1 < 1


def test_paper_numbers_are_in_the_files():
    hw = load_gains("paper_hw")
    assert hw.kx1 == (4, 4, 5) and hw.kx2 == (5, 5, 7.5) and (hw.k1, hw.k2) == (2, 4)
    assert (hw.eps1, hw.eps2, hw.eps3) == (0.18, 0.0013, 0.0012)
    assert hw.rls.P0[0, 0] == 0.18 and hw.observer.order == 2
    sim = load_gains("paper_sim")
    assert sim.rls.U_R0 == (48, 0.5, 0.5) and sim.initial.Theta_hat[0] == 1
    assert sim.k_theta1 == pytest.approx(50 / 0.18 ** 2)
    d = load_gains("paper_discrete")
    assert d.observer.alpha_translational == (5, 5, 1) and d.kx1 == (22, 22, 22)


def _write(tmp_path, edit, base="paper_hw"):
    data = yaml.safe_load((GAINS_DIR / f"{base}.yaml").read_text())
    edit(data)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _set(path, value):
    def edit(d):
        keys = path.split(".")
        for k in keys[:-1]:
            d = d.setdefault(k, {})
        if value is _DEL:
            del d[keys[-1]]
        else:
            d[keys[-1]] = value
    return edit


_DEL = object()

BAD = [
    ("eps1", _DEL, r"eps1: missing required key"),
    ("observer.alpha", [1, 2], r"observer.alpha: unknown key"),
    ("eps2", "small", r"eps2: expected a number, got 'small'"),
    ("eps2", 0.5, r"eps2: expected eps2 < eps1 \(17\)"),
    ("eps3", 0.002, r"eps3: expected eps3 < eps2 \(17\)"),
    ("eps1", 1.5, r"eps1: expected eps1 < 1 \(17\)"),
    ("translational.k1", [4, 4, -5], r"translational.k1\[2\]: expected a number > 0"),
    ("translational.k2", [5, 5], r"translational.k2: expected a list of 3 numbers"),
    ("rotational.k2", 0, r"rotational.k2: expected a number > 0"),
    ("observer.translational", [0.074], r"observer.translational: expected a list of 2"),
    ("observer.order", 4, r"observer.order: expected 2 or 3"),
    ("observer.output", "accel", r"observer.output: expected one of position, velocity"),
    ("saturation.rate", -1, r"saturation.rate: expected a number > 0"),
    ("rls_di.P0", [[1, 0, 0], [0, -1, 0], [0, 0, 1]], r"rls_di.P0: expected a positive-definite"),
    ("rls_di.P0", [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], r"rls_di.P0: expected a symmetric"),
    ("rls_di.form", "exact", r"rls_di.form: expected one of substep, literal"),
    ("rls_di.substeps", 0, r"rls_di.substeps: expected an integer >= 1"),
    ("rate_lookahead", -0.1, r"rate_lookahead: expected a number >= 0"),
    ("rate_lookahead_fit.latency", -0.01, r"rate_lookahead_fit.latency: expected a number >= 0"),
    ("rate_lookahead_fit.margin", 6, r"rate_lookahead_fit.margin: unknown key"),
    ("time", "sometimes", r"time: expected one of continuous, discrete"),
]


@pytest.mark.parametrize("path,value,message", BAD)
def test_bad_file_is_rejected_with_one_line(tmp_path, path, value, message):
    p = _write(tmp_path, _set(path, value))
    with pytest.raises(ConfigError) as e:
        load_gains(p)
    text = str(e.value)
    assert "\n" not in text and text.startswith(str(p))
    assert re.search(message, text), text


def test_not_hurwitz(tmp_path):
    p = _write(tmp_path, _set("observer.translational", [1, 1, 5]), "paper_discrete")
    with pytest.raises(ConfigError, match=r"observer.translational: s\^3 .* is not Hurwitz"):
        load_gains(p)


def test_discrete_step_that_cannot_contract(tmp_path):
    # too few DI sub-steps for T = 0.004
    p = _write(tmp_path, _set("rls_di.substeps", 3))
    with pytest.raises(ConfigError, match=r"rls_di.substeps: 3 sub-step\(s\) .* cannot contract"):
        build_controller("ehgo-rls-di", AF, p)
    # the observer's forward-Euler step: paper_sim's eps3 = 1e-4 at 250 Hz
    with pytest.raises(ConfigError, match=r"eps3: forward-Euler observer \(26\) cannot contract"):
        check_discrete(load_gains("paper_sim"), AF, 0.004)
    # a continuous file builds (for derivative()) but refuses a discrete update()
    c = build_controller("ehgo-fl", AF, "paper_sim")
    from offboard.types import Measurement, Reference
    m = Measurement(0, [0, 0, 0], [0, 0, 0])
    c.reset(m, Reference([0, 0, 0]))
    with pytest.raises(ConfigError, match="eps3"):
        c.update(m, Reference([0, 0, 0]))


def test_literal_form_warns_one_line():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        build_controller("ehgo-rls-di", AF, "paper_hw_literal")
    assert len(w) == 1 and "\n" not in str(w[0].message)
    assert "rls_di.form: literal (27) does not contract" in str(w[0].message)


def test_factory_names_and_errors():
    assert set(CONTROLLERS) == {"ehgo-rls-di", "ehgo-fl", "dob-csmc", "pid"}
    with pytest.raises(ConfigError, match=r"unknown controller 'lqr'; expected one of "
                                          r"ehgo-rls-di, ehgo-fl, dob-csmc, pid, px4-native"):
        build_controller("lqr", AF)
    with pytest.raises(ConfigError, match="file not found"):
        build_controller("ehgo-rls-di", AF, "no_such_gains")
    c = build_controller("ehgo-rls-di", "paper_hw")  # airframe by name, default gains
    assert c.name == "ehgo-rls-di" and c.dt == 0.004 and c.gains.name == "paper_hw"


def test_extends_merges_over_the_base():
    g = load_gains("paper_hw_literal")
    assert g.rls.form == "literal" and g.rls.p_law == "discrete" and g.kx1 == (4, 4, 5)


def test_velocity_variant_needs_velocity_in_the_measurement():
    from offboard.types import Measurement, Reference

    c = build_controller("ehgo-rls-di", AF, "paper_hw_ekf")
    m = Measurement(0, [0, 0, -1], [0, 0, 0])
    c.reset(m, Reference([0, 0, -1]))
    with pytest.raises(ConfigError, match="observer.output: velocity needs Measurement.velocity"):
        c.update(m, Reference([0, 0, -1]))
    m = Measurement(0, [0, 0, -1], [0, 0, 0], velocity=[0, 0, 0], body_rates=[0, 0, 0])
    assert c.update(m, Reference([0, 0, -1])).thrust > 0


def test_missing_baseline_module_is_a_one_line_error(monkeypatch):
    from offboard.control import factory

    monkeypatch.setitem(factory._BASELINES, "pid", "offboard.control.no_such_pid_module")
    with pytest.raises(ConfigError, match=r"controller 'pid' not available"):
        build_controller("pid", AF)


def test_factory_takes_a_gains_object():
    import dataclasses

    g = dataclasses.replace(load_gains("paper_hw"), rate_lookahead=(0.05, 0.05, 0.1))
    c = build_controller("ehgo-fl", AF, g)
    assert c.gains.rate_lookahead == (0.05, 0.05, 0.1)


def test_observer_order_and_output_per_group(tmp_path):
    p = tmp_path / "mixed.yaml"
    p.write_text("extends: paper_hw\nname: mixed\nobserver:\n"
                 "  order: {translational: 3, rotational: 2}\n"
                 "  output: {translational: position, rotational: velocity}\n"
                 "  translational: [0.018, 0.000108, 2.16e-7]\n"
                 "  rotational: [0.048, 0.000576]\n"
                 "rate_lookahead: [0.08, 0.08, 0.375]\n")
    g = load_gains(p)
    assert g.observer.group("translational") == (3, "position")
    assert g.observer.group("rotational") == (2, "velocity")
    assert g.observer.uses_velocity and g.rate_lookahead == (0.08, 0.08, 0.375)
    bad = tmp_path / "bad.yaml"
    bad.write_text(p.read_text().replace("rotational: 2}", "rotationl: 2}"))
    with pytest.raises(ConfigError, match=r"observer\.order\.rotationl: unknown key"):
        load_gains(bad)
