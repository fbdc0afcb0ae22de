"""Units at the boundary: pint strings -> SI, dimension checks, material files and overrides."""
import math

import pytest

from adhesio import limestone
from adhesio.errors import ParameterError
from adhesio.units import (load_material_toml, parse_assignment, parse_force, parse_quantity,
                           resolve_material)


@pytest.mark.parametrize("text, dim, si", [
    ("20nN", "force", 20e-9), ("1.2um", "length", 1.2e-6), ("1.2 µm", "length", 1.2e-6),
    ("150GPa", "pressure", 150e9), ("300MPa", "pressure", 3e8), ("150 kN/mm^2", "pressure", 150e9),
    ("3.8e-20J", "energy", 3.8e-20), ("0.336nm", "length", 0.336e-9), ("0.28", "dimensionless", 0.28),
    ("5kPa", "pressure", 5e3),
])
def test_parse_quantity_to_si(text, dim, si):
    assert math.isclose(parse_quantity("x", text, dim), si, rel_tol=1e-12)


@pytest.mark.parametrize("text, dim", [
    ("20nm", "force"), ("1.2GPa", "length"), ("3 m", "dimensionless"), ("abc", "force"),
    ("", "force"), ("nan nN", "force"), ("inf GPa", "pressure"), ("20 nN nN", "force"),
])
def test_parse_quantity_refuses_wrong_dimension_or_garbage(text, dim):
    with pytest.raises(ParameterError) as e:
        parse_quantity("x", text, dim)
    assert "x" in str(e.value) and "\n" not in str(e.value)


def test_force_needs_a_unit_on_the_command_line():
    with pytest.raises(ParameterError, match="give a unit"):
        parse_force("20")
    assert parse_force("-2nN") == pytest.approx(-2e-9)


def test_assignment_converts_and_names_the_key():
    assert parse_assignment("E=150GPa") == ("E", pytest.approx(150e9))
    assert parse_assignment("d=1.2um") == ("d", pytest.approx(1.2e-6))
    assert parse_assignment("kappa_p=0.1") == ("kappa_p", pytest.approx(0.1))
    assert parse_assignment("F_H0=derived") == ("F_H0", None)
    with pytest.raises(ParameterError, match="KEY=VALUE"):
        parse_assignment("E150GPa")
    with pytest.raises(ParameterError, match="unknown key"):
        parse_assignment("Young=150GPa")
    with pytest.raises(ParameterError, match="parameter E "):
        parse_assignment("E=1.2um")


def test_resolve_material_overrides_on_top_of_the_preset():
    m = resolve_material("limestone", ["E=100GPa", "d=2um", "kappa_p=0.1"])
    base = limestone()
    assert m.E1 == pytest.approx(100e9) and m.r1 == pytest.approx(1e-6)
    assert m.kappa_p == pytest.approx(0.1) and m.kappa_p_source == "given"
    assert m.mu_i == base.mu_i and m.F_H0 == base.F_H0
    d = resolve_material("limestone", ["F_H0=derived", "kappa_p=derived"])
    assert d.F_H0_source.startswith("derived") and d.F_H0 == pytest.approx(base.F_H0_eq1)
    assert d.kappa_p == pytest.approx(base.p_vdw_eq9 / base.p_f)


def test_resolve_material_unknown_name():
    with pytest.raises(ParameterError, match="granite"):
        resolve_material("granite")


LIME_TOML = """
d = "1.2um"
C_H = "3.8e-20 J"
a0 = "0.336nm"
F_H0 = "2.64nN"
p_f = "300MPa"
kappa_A = 0.8333333333333334
kappa_p = 0.153
E = "150GPa"
nu = 0.28
mu_i = 0.76
"""


def test_toml_with_unit_strings_equals_the_preset(tmp_path):
    f = tmp_path / "lime.toml"
    f.write_text(LIME_TOML)
    m = load_material_toml(f)
    base = limestone()
    for k in ("r12", "E_star", "G_star", "kappa", "F_H0", "h_yield", "F_N_yield"):
        assert getattr(m, k) == pytest.approx(getattr(base, k), rel=1e-12), k
    assert m.name == "lime"


def test_toml_with_si_numbers_and_tables(tmp_path):
    f = tmp_path / "two.toml"
    f.write_text("[a]\nd = 1.2e-6\nC_H = 3.8e-20\na0 = 3.36e-10\np_f = 3e8\nkappa_A = 0.8333\n"
                 "E = 1.5e11\nnu = 0.28\nmu_i = 0.76\n\n[b]\nd = \"2um\"\nC_H = 3.8e-20\n"
                 "a0 = 3.36e-10\np_f = 3e8\nkappa_A = 0.8333\nE = 1.5e11\nnu = 0.28\nmu_i = 0.5\n")
    with pytest.raises(ParameterError, match="table"):
        load_material_toml(f)
    b = load_material_toml(f, "b")
    assert b.r1 == pytest.approx(1e-6) and b.mu_i == 0.5 and b.F_H0_source.startswith("derived")


@pytest.mark.parametrize("content, match", [
    ("d = [1.2\n", "TOML"),                       # malformed
    ('d = "1.2GPa"\n', "parameter d "),           # wrong dimension
    ('d = "1.2um"\nbogus = 3\n', "unknown key"),
])
def test_bad_toml_files(tmp_path, content, match):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    with pytest.raises(ParameterError, match=match):
        load_material_toml(f)


def test_missing_toml_file(tmp_path):
    with pytest.raises(ParameterError, match="existing TOML"):
        resolve_material(str(tmp_path / "nope.toml"))


def test_overridden_material_is_named_after_its_changes():
    m = resolve_material("limestone", ["d=5um", "E=70GPa"])
    assert m.name == "limestone (d=5um, E=70GPa)" and "with d=5um" in m.description
    assert resolve_material("limestone").name == "limestone"
