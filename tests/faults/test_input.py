"""Bad input found before the run, each as one line naming the key, its value and the range:
overflowing derived quantities, gravity too strong for the time step, memory beyond the
machine, and the folder guard of ``adhesio test``."""
from __future__ import annotations

import pytest

from adhesio.dem import io
from adhesio.dem import scenario as sc
from adhesio.errors import ParameterError

from .conftest import SCENARIO, one_line, run_cli


@pytest.mark.parametrize("old,new,key,valid", [
    ('E = "10 MPa"', 'E = "1e-300 MPa"', "materials.coh.E", ">= "),
    ('density = "2700 kg/m^3"', 'density = "1e300 kg/m^3"', "simulation.gravity", "|g| <= "),
    ('"-9.81 m/s^2"', '"-1e6 m/s^2"', "simulation.gravity", "|g| <= "),
])
def test_derived_quantities_are_refused_naming_the_key(tmp_path, capsys, old, new, key, valid):
    assert old in SCENARIO
    (tmp_path / "s.toml").write_text(SCENARIO.replace(old, new))
    assert run_cli(tmp_path / "s.toml", "--out", tmp_path / "o") == 2
    line = one_line(capsys.readouterr().err)
    assert f"parameter {key} = " in line and f"valid range is {valid}" in line
    assert not (tmp_path / "o").exists()


def test_memory_beyond_the_machine_is_refused_before_the_packing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sc.budget, "available_memory", lambda: 2 * 2 ** 30)
    need = sc.memory_estimate(1_000_000, {"tomas2007"})
    assert need > 2 * 2 ** 30
    (tmp_path / "s.toml").write_text(SCENARIO.replace("count = 40", "count = 1000000"))
    assert run_cli(tmp_path / "s.toml", "--out", tmp_path / "o") == 2
    line = one_line(capsys.readouterr().err)
    assert "particles.count = 1000000" in line and "GiB are available" in line
    assert f"{need / 2 ** 30:.3g} GiB" in line
    assert not (tmp_path / "o").exists()
    monkeypatch.setattr(sc.budget, "available_memory", lambda: None)   # unknown: no refusal on memory
    with pytest.raises(ParameterError, match="particles.count"):  # (the packing jams instead)
        sc.loads(SCENARIO.replace("count = 40", "count = 1000000"))


def test_guard_every_zero_needs_the_explicit_flag():
    with pytest.raises(ParameterError, match="output.guard_every.*unguarded"):
        sc.loads(SCENARIO.replace("[output]", "[output]\nguard_every = 0"))
    assert sc.loads(SCENARIO.replace("[output]", "[output]\nguard_every = 0\nunguarded = true")).output.unguarded


def test_results_folder_guard_of_adhesio_test(tmp_path):
    io.check_results_folder(tmp_path / "new")               # absent: fine
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "results.json").write_text("{}")
    with pytest.raises(ParameterError, match="used.*new or empty folder"):
        io.check_results_folder(tmp_path / "used")
    io.check_results_folder(tmp_path / "used", resume=True)
    (tmp_path / "f").write_text("")
    with pytest.raises(ParameterError, match="this is a file"):
        io.check_results_folder(tmp_path / "f", resume=True)
