import pytest

from offboard.config import ConfigError, Section, hurwitz, load_yaml


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_yaml(tmp_path / "nope.yaml")
    assert "file not found" in str(e.value) and "\n" not in str(e.value)


def test_section_reports_file_key_and_rule(tmp_path):
    f = tmp_path / "a.yaml"
    f.write_text("mass: -1\nobserver: {eps: x}\nspare: 1\n")
    s = Section.from_file(f)
    with pytest.raises(ConfigError, match=r"a.yaml: mass: expected a number > 0, got -1"):
        s.number("mass", positive=True)
    with pytest.raises(ConfigError, match=r"observer.eps: expected a number"):
        s.section("observer").number("eps")
    with pytest.raises(ConfigError, match=r"spare: unknown key"):
        s.done()


def test_hurwitz():
    assert hurwitz([3, 3, 1])
    assert hurwitz([5, 5, 1])
    assert not hurwitz([1, 1, 5])  # s^3+s^2+s+5: a1*a2 < a3
    assert not hurwitz([-1, 2])


def test_exponent_without_dot_is_a_float(tmp_path):
    f = tmp_path / "e.yaml"
    f.write_text("eps3: 1e-4\nG4: 9.676e3\nn: 7\n")
    d = load_yaml(f)
    assert d["eps3"] == 1e-4 and d["G4"] == 9676.0 and d["n"] == 7
