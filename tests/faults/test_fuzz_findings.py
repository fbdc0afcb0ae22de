"""The refusals the fuzzers of the fault campaign found unnamed or missing, one test each: the
option or key that gave the value is named, and nothing is written."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from adhesio import cli
from adhesio.errors import ParameterError
from adhesio.powder import cli as powder_cli
from adhesio.powder.sample import CellSpec
from adhesio.study import cli as study_cli

from .conftest import one_line

STUDIES = Path(__file__).parents[2] / "examples" / "studies"


def refused(capsys, main, argv) -> str:
    assert main([str(a) for a in argv]) == 2
    return one_line(capsys.readouterr().err)


@pytest.mark.parametrize("argv", [["limits"], ["figures", "--out", "o"], ["report", "-o", "r.html"]])
def test_a_missing_material_names_the_option(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, cli.main, [*argv, "--material", "nothere"])
    assert "parameter --material = 'nothere'" in line
    assert list(tmp_path.iterdir()) == []


def test_a_missing_material_of_a_powder_test_names_the_option(tmp_path, capsys):
    line = refused(capsys, powder_cli.main, ["shear", "--material", "nothere.toml", "--out",
                                             tmp_path / "o", "--quiet"])
    assert "parameter --material = 'nothere.toml'" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("material", ["limestone", "glass.toml"])
def test_a_table_that_would_be_ignored_is_refused(tmp_path, monkeypatch, capsys, material):
    """--table names one material of a file holding several: with a preset or a file of one
    material it was silently ignored."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(STUDIES / "glass.toml", "glass.toml")
    line = refused(capsys, cli.main, ["limits", "--material", material, "--table", "zzz"])
    assert "parameter --table = 'zzz'" in line and "valid range is no table with" in line


def test_a_protocol_refusal_names_the_option_and_the_typed_value(tmp_path, capsys):
    line = refused(capsys, powder_cli.main, ["shear", "--fractions", ".1", "--n", "20", "--out",
                                             tmp_path / "o", "--quiet"])
    assert "parameter --fractions = '.1'" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("test", ["shear", "compression"])
def test_a_size_spread_the_boundary_layers_cannot_hold_names_sigma_ln(tmp_path, capsys, test):
    """--sigma-ln 0.3 (inside its documented [0, 0.5]) was refused naming layer_spacing, which
    no option sets, with an empty range; the spread is what is too wide."""
    line = refused(capsys, powder_cli.main, [test, "--sigma-ln", "0.3", "--n", "20", "--out",
                                             tmp_path / "o", "--quiet"])
    assert "parameter --sigma-ln = 0.3" in line and "valid range is [0, 0.208] with layer_spacing" in line
    assert not (tmp_path / "o").exists()


def test_cell_spec_names_the_field_whose_range_is_not_empty():
    with pytest.raises(ParameterError) as exc:
        CellSpec(sigma_ln=0.5, layer_spacing=1.02)
    assert exc.value.name == "sigma_ln" and "[0, 0.375]" in exc.value.valid
    with pytest.raises(ParameterError) as exc:
        CellSpec(layer_spacing=1.3)
    assert exc.value.name == "layer_spacing" and "[1.01, 1.16] d50 with sigma_ln = 0.2" == exc.value.valid
    CellSpec(sigma_ln=0.208)


def test_a_bad_study_model_is_named_in_study_not_in_the_variant(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    shutil.copy(STUDIES / "glass.toml", "glass.toml")
    text = (STUDIES / "tiny.toml").read_text()
    Path("st.toml").write_text(text.replace('model = "hertz-mindlin"', 'model = "zzz"'))
    line = refused(capsys, study_cli.main, ["st.toml", "--out", "o", "--dry-run"])
    assert line.startswith("adhesio study: error: parameter [study] model = 'zzz'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["glass.toml", "st.toml"]


@pytest.mark.parametrize("old, new, key", [
    ('material = "coh"\nregion', 'material = { zzz = 1 }\nregion', "particles.material"),
    ('material = "coh"\n[[walls]]\nname = "lid"', 'material = ["coh"]\n[[walls]]\nname = "lid"',
     "walls[0].material"),
    ("[simulation]", 'title = { zzz = 1 }\n[simulation]', "title"),
    ("[simulation]", 'description = 3\n[simulation]', "description"),
])
def test_scenario_values_of_the_wrong_kind_are_named(tmp_path, capsys, old, new, key):
    """A table or array as a material name was a TypeError traceback; a title or description
    that is not a string was accepted."""
    from adhesio.dem.runner import main as run_main

    from .conftest import SCENARIO

    assert old in SCENARIO
    (tmp_path / "s.toml").write_text(SCENARIO.replace(old, new, 1))
    line = refused(capsys, run_main, [tmp_path / "s.toml", "--out", tmp_path / "o", "--quiet"])
    assert f"parameter {key} = " in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("old, new, key", [
    ('[particles]', '[contacts]\nmodel = { zzz = 1 }\n[particles]', "contacts.model"),
    ('[particles]', '[[contacts.pair]]\nmaterials = ["coh", "coh"]\nmodel = ["x"]\n[particles]',
     "contacts.pair[0].model"),
    ('[materials.coh]\n', '[materials.coh]\nlaw = { zzz = 1 }\n', "materials.coh.law"),
])
def test_a_law_of_the_wrong_kind_is_named(tmp_path, capsys, old, new, key):
    """A table or array as a contact law was a TypeError traceback (the memory estimate read
    the laws before they were checked)."""
    from adhesio.dem.runner import main as run_main

    from .conftest import SCENARIO

    assert old in SCENARIO
    (tmp_path / "s.toml").write_text(SCENARIO.replace(old, new, 1))
    line = refused(capsys, run_main, [tmp_path / "s.toml", "--out", tmp_path / "o", "--quiet"])
    assert f"parameter {key} = " in line
    assert not (tmp_path / "o").exists()


def test_a_zero_min_strain_is_named(tmp_path, monkeypatch, capsys):
    """[protocol] min_strain = 0 was refused naming max_strain, with a range that holds it."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(STUDIES / "glass.toml", "glass.toml")
    text = (STUDIES / "tiny.toml").read_text().replace("min_strain = 0.02", "min_strain = 0")
    Path("st.toml").write_text(text)
    line = refused(capsys, study_cli.main, ["st.toml", "--out", "o", "--dry-run"])
    assert "parameter [protocol] min_strain = 0" in line and "valid range is (0, max_strain = " in line


def test_limits_refuse_a_material_whose_limits_are_lost(tmp_path, monkeypatch, capsys):
    """E = 1e300 Pa (SI, in a file): the unloading's secant stiffness is 0/0 at every force;
    `limits` printed n/a in its table and exited 0."""
    monkeypatch.chdir(tmp_path)
    text = (STUDIES / "glass.toml").read_text().replace('E = "1GPa"', "E = 1e300")
    Path("m.toml").write_text(text)
    line = refused(capsys, cli.main, ["limits", "--material", "m.toml"])
    assert "parameter --material = 'm.toml'" in line and "k_unload_secant not finite" in line


def test_a_material_file_key_is_not_taken_for_an_option(tmp_path, monkeypatch, capsys):
    """A bad key 'mu' of the material file was named as the option --mu (value None)."""
    monkeypatch.chdir(tmp_path)
    Path("m.toml").write_text((STUDIES / "glass.toml").read_text() + "mu = { zzz = 1 }\n")
    line = refused(capsys, powder_cli.main, ["shear", "--material", "m.toml", "--n", "20",
                                             "--out", "o", "--quiet"])
    assert "parameter mu = " in line and "--mu" not in line


def test_a_run_into_a_relative_folder_writes_its_vtk_frames(tmp_path, monkeypatch, capsys):
    """`adhesio run s.toml` (the default folder s_out, relative) stopped at its first VTK frame
    with a KeyError traceback: pyevtk names its file absolute, the capture keyed it as given."""
    from adhesio.dem.runner import main as run_main

    from .conftest import SCENARIO

    monkeypatch.chdir(tmp_path)
    Path("s.toml").write_text(SCENARIO.replace("steps = 100", "steps = 2")
                              .replace("steps = 60", "steps = 2"))
    assert run_main(["s.toml", "--quiet"]) == 0, capsys.readouterr().err
    assert any((tmp_path / "s_out" / "vtk").glob("particles_*.vtu"))


@pytest.mark.parametrize("old, new, key", [
    ("seed = 7", 'seed = 7\nperiodic = [{ zzz = 1 }]', "simulation.periodic"),
])
def test_a_periodic_axis_of_the_wrong_kind_is_named(tmp_path, capsys, old, new, key):
    """simulation.periodic = [{...}] was a TypeError traceback (a table looked up as an axis)."""
    from adhesio.dem.runner import main as run_main

    from .conftest import SCENARIO

    (tmp_path / "s.toml").write_text(SCENARIO.replace(old, new, 1))
    line = refused(capsys, run_main, [tmp_path / "s.toml", "--out", tmp_path / "o", "--quiet"])
    assert f"parameter {key} = " in line


def test_a_study_density_of_the_wrong_kind_is_refused(tmp_path, monkeypatch, capsys):
    """[sample] rho = { zzz = 1 } was accepted (pint read the table's text as a number)."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(STUDIES / "glass.toml", "glass.toml")
    text = (STUDIES / "tiny.toml").read_text().replace("[sample]\n", "[sample]\nrho = { zzz = 1 }\n")
    Path("st.toml").write_text(text)
    line = refused(capsys, study_cli.main, ["st.toml", "--out", "o", "--dry-run"])
    assert "parameter [sample] rho = {'zzz': 1}" in line


@pytest.mark.parametrize("argv, name", [(["--max-strain", "inf"], "--max-strain")])
def test_an_infinite_strain_limit_is_refused(tmp_path, capsys, argv, name):
    """--max-strain inf was accepted: a pre-shear that never stops unless it turns steady."""
    line = refused(capsys, powder_cli.main, ["shear", *argv, "--n", "20", "--out", tmp_path / "o",
                                             "--quiet"])
    assert f"parameter {name} = inf" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("field, value", [("max_strain_sh", float("inf")), ("max_strain_sh", 0.0),
                                          ("peak_drop", 0.0), ("peak_drop", 1.0)])
def test_protocol_limits_without_a_check_are_refused(field, value):
    from adhesio.powder.shear import ShearProtocol

    with pytest.raises(ParameterError) as exc:
        ShearProtocol(**{field: value})
    assert exc.value.name == field
