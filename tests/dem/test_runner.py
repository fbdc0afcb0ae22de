"""``adhesio run``: a small scenario end to end, resume equals the uninterrupted run, and errors
are one line on stderr with exit status 2."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from adhesio.dem import io
from adhesio.dem.runner import main
from adhesio.dem.operations import read_energy_csv

# the shared small bed (tests/dem/data/small_bed.toml) with lid stages and outputs added
SCENARIO = (Path(__file__).parent / "data" / "small_bed.toml").read_text() + """[[stages]]
kind = "move_wall"
wall = "lid"
velocity = ["0 m/s", "0 m/s", "-0.3 m/s"]
steps = 150
[[stages]]
kind = "servo"
wall = "lid"
stress = "20 Pa"
max_speed = "0.1 m/s"
steps = 100
[output]
vtk_every = 50
contacts_vtk = true
energy_every = 25
trajectory_every = 50
checkpoint_every = 25
checkpoint_keep = 30
"""


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    (d / "s.toml").write_text(SCENARIO)
    rc = main([str(d / "s.toml"), "--out", str(d / "out"), "--quiet"])
    assert rc == 0
    return d


def test_run_writes_outputs_and_summary(full_run, capsys):
    out = full_run / "out"
    assert (out / "scenario.toml").read_text() == SCENARIO
    assert (out / "vtk" / "particles.pvd").exists() and (out / "vtk" / "contacts.pvd").exists()
    assert len(list((out / "vtk").glob("particles_*.vtu"))) == 350 // 50 + 1  # with step 0
    e = read_energy_csv(out / "energy.csv")
    np.testing.assert_array_equal(e["step"], np.arange(0, 351, 25))
    assert {"kinetic", "elastic", "balance_error", "dissipated_friction"} <= set(e)
    t = io.read_trajectory(out / "trajectory.h5")
    assert t["x"].shape == (7, 40, 3)
    values, meta = io.read_checkpoint(io.latest_checkpoint(out))
    assert meta["step"] == 350 and values["state/step"] == 350
    # the lid moved down in stage 2 and was servo-controlled in stage 3
    assert values["walls/wp"][1, 2] < 4.2e-3 - 0.29 * 150 * values["engine/dt"]


def test_summary_is_printed(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENARIO.replace("steps = 150", "steps = 10").replace("steps = 100", "steps = 10"))
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "40 particles" in out and "30 steps" in out and "particle-steps/s" in out
    assert "wall lid" in out and "energy-balance error" in out


@pytest.mark.parametrize("resume_at", [75, 100, 200])   # inside a stage, at a stage boundary
def test_resume_continues_exactly(full_run, tmp_path, resume_at):
    out = tmp_path / "out"
    shutil.copytree(full_run / "out", out)
    final_ref = io.read_checkpoint(out / "checkpoint_000000000350.h5")[0]
    for f in out.glob("checkpoint_*.h5"):
        if int(f.stem.split("_")[1]) > resume_at:
            f.unlink()
    assert main([str(full_run / "s.toml"), "--out", str(out), "--quiet", "--resume"]) == 0
    final = io.read_checkpoint(out / "checkpoint_000000000350.h5")[0]
    for k in ("state/x", "state/v", "state/omega", "contacts/hist", "contacts/i", "walls/wp", "walls/wv"):
        np.testing.assert_array_equal(final[k], final_ref[k], err_msg=k)
    e = read_energy_csv(out / "energy.csv")  # resumed series: no gaps, no duplicates
    np.testing.assert_array_equal(e["step"], np.arange(0, 351, 25))


def _err(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("change,key", [
    (('count = 40', 'count = 40\nspeed = 3'), "particles.speed"),
    (('material = "coh"\nregion', 'material = "sand"\nregion'), "particles.material"),
    (('"4.2 mm"]', '"0.5 mm"]'), "walls[1].point"),
    (('stress = "20 Pa"', 'stress = "nan Pa"'), "stages[2].stress"),
])
def test_bad_scenario_one_line_exit_2(tmp_path, capsys, change, key):
    (tmp_path / "s.toml").write_text(SCENARIO.replace(*change))
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 2
    assert key in _err(capsys)
    assert not (tmp_path / "o").exists()  # refused before anything ran


def test_cli_errors_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "missing.toml")]) == 2
    assert "scenario" in _err(capsys)
    assert main(["--bogus"]) == 2
    _err(capsys)
    (tmp_path / "s.toml").write_text(SCENARIO)
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--resume"]) == 2
    assert "--resume" in _err(capsys)
    assert main([str(tmp_path / "s.toml"), "--threads", "0"]) == 2
    assert "--threads" in _err(capsys)


def test_resume_refuses_a_changed_scenario(full_run, tmp_path, capsys):
    shutil.copytree(full_run / "out", tmp_path / "out")
    (tmp_path / "s.toml").write_text(SCENARIO.replace("seed = 7", "seed = 8"))
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--resume", "--quiet"]) == 2
    assert "changed" in _err(capsys)


def test_runaway_stops_with_checkpoint_and_names_particles(tmp_path, capsys):
    # a forced time step 60x the stable one: the lid's first contacts explode
    bad = SCENARIO.replace("seed = 7", 'seed = 7\ndt = "4e-4 s"\nforce_dt = true').replace(
        "-0.3 m/s", "-3 m/s").replace("guard_every", "x")
    (tmp_path / "s.toml").write_text(bad + "guard_every = 1\n")
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 3
    line = _err(capsys)
    assert "run stopped " in line and "particle(s)" in line and "contacts" in line
    assert "likely cause: the time step" in line and "stable limit" in line
    assert "failure_" in line and "checkpoint_healthy_000000000000.h5" in line
    # the failed state lies beside the checkpoints; the one to resume from is the healthy one
    assert list((tmp_path / "o").glob("failure_*.h5"))
    assert io.latest_checkpoint(tmp_path / "o").name.startswith("checkpoint_healthy_")


def test_time_step_above_limit_is_refused_before_the_run(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENARIO.replace("seed = 7", 'seed = 7\ndt = "4e-4 s"'))
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    line = _err(capsys)
    assert "simulation.dt" in line and "force_dt" in line
    assert not (tmp_path / "o").exists()


def test_periodic_shear_example_compacts_and_shears_at_the_servo_stress(tmp_path, capsys):
    """examples/periodic_shear.toml (shortened to 12000 + 6000 steps, ~2 s): the box servo
    brings the whole cell to 2 kPa, and the Lees-Edwards stage shears it at that stress."""
    from adhesio.dem import scenario as sc

    text = (Path(__file__).parents[2] / "examples" / "periodic_shear.toml").read_text()
    text = text.replace("steps = 20000\n\n[[stages]]", "steps = 12000\n\n[[stages]]", 1)
    text = text.replace("steps = 20000\n\n[output]", "steps = 6000\n\n[output]", 1)
    text = text.replace("vtk_every = 4000", "vtk_every = 0").replace("checkpoint_every = 10000", "checkpoint_every = 6000")
    (tmp_path / "p.toml").write_text(text)
    assert main([str(tmp_path / "p.toml"), "--out", str(tmp_path / "out")]) == 0
    summary = capsys.readouterr().out
    assert "periodic cell: sigma_zz" in summary and "shear rate 20 1/s" in summary
    scn = sc.load(tmp_path / "p.toml")
    for step, rate in ((12000, 0.0), (18000, 20.0)):
        sim = sc.build_simulation(scn, threads=1)
        io.restore_checkpoint(sim, tmp_path / "out" / f"checkpoint_{step:012d}.h5")
        s = sim.cell_stress()
        assert s[2, 2] == pytest.approx(2e3, rel=0.1), step
        assert sim.shear_rate == rate
        phi = np.sum(4 / 3 * np.pi * sim.state.radius ** 3) / (1.44e-6 * sim.box_height)
        assert phi > 0.45                  # from 0.3: compacted by the period along z
    assert 0.2 < -s[0, 2] / s[2, 2] < 1.2  # sheared: a cohesive sample resists
    e = read_energy_csv(tmp_path / "out" / "energy.csv")
    assert e["work_walls"][-1] > 0 and abs(e["balance_error"][-1]) < 0.02 * e["work_walls"][-1]
