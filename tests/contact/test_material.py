"""Material parameters: derived quantities (with the paper's numbers) and refusal of bad input."""
import math

import pytest

from adhesio import TomasMaterial, limestone, load_toml, preset, preset_names
from adhesio.errors import ParameterError


def test_limestone_given_and_derived(lime):
    assert lime.r12 == pytest.approx(0.3e-6)                      # Eq. 2, d/4
    assert lime.r == pytest.approx(0.6e-6)                        # lever arm d/2 (R5)
    assert lime.E_star == pytest.approx(1.5e11 / (1 - 0.28 ** 2))  # Eq. 4 with its factor 2
    assert lime.G == pytest.approx(1.5e11 / 2.56)
    assert lime.G_star / 1e9 == pytest.approx(34.0, abs=0.1)      # Sect. 3.7 (5): 34 kN/mm^2
    assert lime.kappa == pytest.approx(0.224, abs=0.0015)         # Sect. 3.7 (3), Eq. 18
    assert lime.F_H0 == 2.64e-9 and lime.F_H0_source == "given"
    assert lime.kappa_p == 0.153 and lime.kappa_p_source == "given"
    assert lime.p_vdw == pytest.approx(0.153 * 3e8)              # R2


def test_limestone_given_values_differ_from_formulas(lime):
    # spec Sect. 6: Eq. 1 gives > 6x the stated F_H0; Eq. 10 gives ~16 % above 0.153
    assert lime.F_H0_eq1 / lime.F_H0 > 6
    assert lime.p_vdw_eq9 / lime.p_f / lime.kappa_p == pytest.approx(1.16, abs=0.01)


def test_derived_when_not_given(lime):
    m = lime.with_(F_H0=None, kappa_p=None)
    assert m.F_H0_source == "derived (Eq. 1)" and m.kappa_p_source == "derived (Eq. 10)"
    assert m.F_H0 == pytest.approx(3.8e-20 * 0.3e-6 / (6 * 0.336e-9 ** 2))
    assert m.kappa_p == pytest.approx(3.8e-20 / (6 * math.pi * 0.336e-9 ** 3 * 3e8))
    assert m.kappa == pytest.approx(m.kappa_p / (m.kappa_A - m.kappa_p))


def test_yield_point_below_abscissa(lime):
    # Sect. 3.1: Y "located here below the abscissa"; Eq. 5 is the Eq. 3 / Eq. 7 intersection
    assert -lime.F_H0 < lime.F_N_yield < 0
    hertz = 2 / 3 * lime.E_star * math.sqrt(lime.r12 * lime.h_yield ** 3) - lime.F_H0
    assert hertz == pytest.approx(lime.F_N_yield, rel=1e-12)


def test_unequal_spheres_and_materials():
    m = TomasMaterial(r1=1e-6, r2=3e-6, C_H=1e-20, a0=0.4e-9, p_f=1e8, E1=1e11, nu1=0.3,
                      E2=5e10, nu2=0.2, mu_i=0.5, kappa_A=0.8)
    assert m.r12 == pytest.approx(0.75e-6)
    assert m.E_star == pytest.approx(2 / ((1 - 0.09) / 1e11 + (1 - 0.04) / 5e10))
    assert m.G_star == pytest.approx(2 / ((2 - 0.3) / m.G1 + (2 - 0.2) / m.G2))


def test_presets_and_toml(tmp_path):
    assert "limestone" in preset_names()
    f = tmp_path / "mine.toml"
    f.write_text("d = 2e-6\nC_H = 4e-20\na0 = 0.4e-9\np_f = 1e8\nE = 1e11\nnu = 0.3\n"
                 "mu_i = 0.5\nkappa_A = 0.75\n")
    m = load_toml(f)
    assert m.r12 == pytest.approx(0.5e-6) and m.F_H0_source.startswith("derived")
    f.write_text("not = [toml")
    with pytest.raises(ParameterError, match="TOML"):
        load_toml(f)
    with pytest.raises(ParameterError, match="material"):
        preset("chalk-that-does-not-exist")


BAD = [
    ("E", 0.0), ("E", -1e9), ("d", 0.0), ("d", -1e-6), ("p_f", 0.0), ("a0", 0.0), ("a0", -1e-10),
    ("C_H", 0.0), ("nu", -1.0), ("nu", 0.51), ("mu_i", -0.1), ("kappa_A", 0.6), ("kappa_A", 1.01),
    ("kappa_p", 0.9), ("kappa_p", 0.8333333333333334), ("kappa_p", -0.1), ("F_H0", -1e-9),
    ("E", float("nan")), ("d", float("inf")), ("mu_i", float("nan")), ("p_f", float("inf")),
    ("kappa_A", float("nan")), ("F_H0", float("nan")),
]


@pytest.mark.parametrize("name,value", BAD)
def test_bad_input_refused(lime, name, value):
    with pytest.raises(ParameterError) as exc:
        lime.with_(**{name: value})
    msg = str(exc.value)
    assert "valid range" in msg and repr(value) in msg


def test_unknown_key_refused(lime):
    with pytest.raises(ParameterError, match="unknown key"):
        lime.with_(Young=1e9)


def test_frozen(lime):
    with pytest.raises(Exception):
        lime.E1 = 1.0


def test_with_keeps_metadata_and_errors_name_the_shorthand(lime):
    m = lime.with_(d=2e-6)
    assert m.source == lime.source and m.description == lime.description
    with pytest.raises(ParameterError, match=r"parameter nu = 0\.7"):
        lime.with_(nu=0.7)
    with pytest.raises(ParameterError, match=r"parameter E = -1"):
        lime.with_(E=-1.0)
