"""A study file's powder-test model: the JKR twin (model = "jkr") and the options each model takes."""
import pytest

from adhesio.dem.laws.jkr import JKR
from adhesio.material import preset
from adhesio.study import cli
from adhesio.study.spec import load_study

BASE = """[study]
name = "lime"
model = "jkr"
n = 100
seeds = [1, 2]
sigma_pre = ["2kPa", "5kPa"]
fractions = [0.3, 0.5, 0.7]
[[variant]]
name = "limestone"
material = "limestone"
"""


def test_a_jkr_study_is_read_with_the_twin_of_its_material(write):
    lime = preset("limestone")
    (v,) = load_study(write(BASE)).variants
    assert isinstance(v.law, JKR) and v.model == "jkr" and v.d50 == lime.r1 + lime.r2
    assert v.law.mu == lime.mu_i and v.law.pull_off_force(v.d50 / 4) == pytest.approx(lime.F_H0, rel=1e-12)
    assert v.info["law"] == "jkr" and v.adhesion_work == "auto" and v.mu is None
    rec = load_study(write(BASE)).record()["variants"]["limestone"]
    assert rec["law"]["mu"] == lime.mu_i and rec["resolved"]["type"] == "JKR"


def test_a_jkr_variant_takes_mu_mu_roll_and_adhesion_work(write):
    text = BASE.replace('material = "limestone"\n', 'material = "limestone"\nmu = 0.3\nmu_roll = 0.05\n'
                        'adhesion_work = "0.02J/m^2"\n')
    (v,) = load_study(write(text)).variants
    assert (v.law.mu, v.law.rolling_friction) == (0.3, 0.05) and v.law.adhesion_work == pytest.approx(0.02)
    assert v.law.rolling_stiffness > 0 and (v.mu, v.mu_roll, v.adhesion_work) == (0.3, 0.05, "0.02J/m^2")


@pytest.mark.parametrize("text, key", [
    (BASE.replace('model = "jkr"', 'model = "tomas2007"').replace('material = "limestone"\n', 'material = "limestone"\nmu = 0.3\n'),
     'mu = 0.3 is invalid: valid range is only with model = "hertz-mindlin" | "jkr"'),
    (BASE.replace('material = "limestone"\n', 'material = "limestone"\nmu = -0.3\n'), "[[variant]] limestone: mu"),
    (BASE.replace('material = "limestone"\n', 'material = "limestone"\nmu_roll = 0.1\nadhesion_work = 0\n'),
     "[[variant]] limestone: mu_roll"),
    (BASE.replace('model = "jkr"', 'model = "luding"'), "[study] model = 'luding'"),  # inherited: named where given
])
def test_bad_model_options_are_one_line(write, tmp_path, capsys, text, key):
    out = tmp_path / "out"
    assert cli.main([str(write(text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err, err
    assert not out.exists()
