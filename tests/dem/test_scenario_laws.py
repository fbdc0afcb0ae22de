"""Scenario materials declared for their own law: hertz-mindlin, jkr and luding sections with
their own keys and units, the Tomas (paper) section as before, walls of each law (deformable
and rigid), the JKR range sized from the particles, bad keys refused by name, and the old
Tomas-based scenarios giving the numbers they gave before materials had a law."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from adhesio.dem import scenario as sc
from adhesio.errors import ParameterError

DATA = Path(__file__).parent / "data"
DOCS = Path(__file__).parents[2] / "docs" / "dem.md"

# ----------------------------------------------------------------------------- old files
#: a hertz-mindlin run whose material is a Tomas section (E, nu, mu from the paper's
#: parameters: the form every scenario had before materials were declared for a law), with
#: a wall of a second Tomas material through a [[contacts.pair]] and a rigid floor
OLD_HM = """
[simulation]
gravity = ["0 m/s^2", "0 m/s^2", "-3000 m/s^2"]   # a bed in a few hundred steps
seed = 11
threads = 1
[domain]
lo = ["0 mm", "0 mm", "0 mm"]
hi = ["5 mm", "5 mm", "12 mm"]
[materials.coh]
d = "1 mm"
E = "10 MPa"
nu = 0.28
C_H = "1e-19 J"
a0 = "0.4 nm"
p_f = "300 kPa"
mu_i = 0.5
kappa_A = 0.8333
F_H0 = "63 uN"
kappa_p = 0.1
density = "2700 kg/m^3"
restitution = 0.6
rolling_friction = 0.05
adhesion_work = "20 mJ/m^2"
adhesion_range = "50 nm"
[materials.plate]
preset = "limestone"
d = "1 mm"
E = "30 MPa"
density = "2700 kg/m^3"
restitution = 0.8
[particles]
count = 40
radius = "0.45 mm"
radius_max = "0.55 mm"
material = "coh"
region = { lo = ["0 mm", "0 mm", "0 mm"], hi = ["5 mm", "5 mm", "4 mm"] }
[contacts]
model = "hertz-mindlin"
[[walls]]
name = "floor"
point = ["0 mm", "0 mm", "0 mm"]
normal = [0, 0, 1]
material = "coh"
rigid = true
[[walls]]
name = "lid"
point = ["0 mm", "0 mm", "4.2 mm"]
normal = [0, 0, -1]
material = "plate"
[[stages]]
kind = "settle"
steps = 300
[[stages]]
kind = "move_wall"
wall = "lid"
velocity = ["0 m/s", "0 m/s", "-2 m/s"]
steps = 100
"""

#: the same bed with the Tomas law (the default model) and the preset's own walls
OLD_TOMAS = (OLD_HM.replace('[contacts]\nmodel = "hertz-mindlin"\n', "")
             .replace('material = "plate"', 'material = "coh"')
             .replace(OLD_HM[OLD_HM.index("[materials.plate]"):OLD_HM.index("[particles]")], "")
             .replace('adhesion_work = "20 mJ/m^2"\n', "").replace('adhesion_range = "50 nm"\n', "")
             .replace("rolling_friction = 0.05", "damping = 0.1"))


def run_old(text: str) -> dict:
    """Build and run a scenario through its stages; the arrays the regression compares."""
    from adhesio.dem import scenario as sc
    from adhesio.dem.runner import apply_stage, stage_bounds

    scn = sc.loads(text)
    sim = sc.build_simulation(scn, threads=1)
    sim.setup()
    for k, (_, b) in enumerate(stage_bounds(scn)):
        apply_stage(sim, scn, k)
        sim.run(b - sim.state.step)
    st = sim.state
    order = np.argsort(st.id)
    m = sim.model
    return {"dt": np.array([sim.dt]), "params": m.params.copy(), "cutoff": m.cutoff.copy(),
            "arm": m.arm.copy(), "model_id": m.model_id.copy(), "x": st.x[order].copy(),
            "v": st.v[order].copy(), "omega": st.omega[order].copy()}


#: tolerances against the numbers stored in data/scenario_laws_head.npz, written on another
#: CPU.  Numba compiles for the host CPU (AVX-512, AVX2 or generic x86-64 code) and the contact
#: passes use fastmath, so a compiler may contract a*b+c into an FMA or reassociate a sum: the
#: last bit of a step's force moves, and 400 steps of a contact-rich bed amplify that ulp
#: (2.2e-16) about a thousandfold -- measured against the stored numbers, at most 1.6e-13 of the
#: largest value for Hertz-Mindlin on AVX2 and 4e-14 with NUMBA_CPU_NAME=generic.  The
#: tolerances leave a margin of about 600 over that, and stay far below any change of the
#: physics (a changed law or parameter moves these numbers by 1e-6 or more).
TRAJECTORY_ATOL = {"hm": 1e-10, "tomas": 1e-7}
#: the parameter rows, time step and ranges are computed in Python and numpy without fastmath;
#: numpy's vectorised transcendental functions may round differently by one ulp on another
#: instruction set, which a few ulps cover
PARAM_RTOL = 8 * np.finfo(float).eps


@pytest.mark.numerics
def test_old_tomas_based_scenarios_give_the_numbers_they_gave_before():
    """Scenario files written before materials had a law run unchanged: the hertz-mindlin twin
    of a Tomas section (with a wall of a second Tomas section through [[contacts.pair]] and a
    rigid floor) and the tomas2007 one give the time step, pair rows, ranges and contact-point
    split, and the trajectory, recorded before the change (data/scenario_laws_head.npz), to the
    tolerances the arithmetic of another CPU justifies (``TRAJECTORY_ATOL``, ``PARAM_RTOL``);
    bitwise only between two runs on this machine (:func:`test_old_scenarios_are_bitwise_repeatable`)."""
    ref = np.load(DATA / "scenario_laws_head.npz")
    for key, text in (("hm", OLD_HM), ("tomas", OLD_TOMAS)):
        got = run_old(text)
        np.testing.assert_array_equal(got["model_id"], ref[f"{key}_model_id"], err_msg=key)
        for k in ("dt", "cutoff", "arm"):
            np.testing.assert_allclose(got[k], ref[f"{key}_{k}"], rtol=PARAM_RTOL, atol=0,
                                       err_msg=f"{key} {k}")
        n = ref[f"{key}_params"].shape[-1]
        np.testing.assert_allclose(got["params"][..., :n], ref[f"{key}_params"], rtol=PARAM_RTOL,
                                   atol=0, err_msg=key)
        assert not got["params"][..., n:].any()
        assert np.abs(ref[f"{key}_omega"]).max() > 100.0   # the bed has contacts: spinning spheres
        for k in ("x", "v", "omega"):
            scale = np.abs(ref[f"{key}_{k}"]).max()
            np.testing.assert_allclose(got[k], ref[f"{key}_{k}"], rtol=0,
                                       atol=TRAJECTORY_ATOL[key] * scale, err_msg=f"{key} {k}")


def test_old_scenarios_are_bitwise_repeatable():
    """Two runs of the same scenario on the same machine agree to the last bit (the engine is
    deterministic: fixed contact order, no atomics, one thread)."""
    for text in (OLD_HM, OLD_TOMAS):
        a, b = run_old(text), run_old(text)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.numerics
def test_trajectory_tolerance_can_fail():
    """The tolerance rejects a physical change: the same bed under 0.1 % more gravity moves
    the positions far beyond ``TRAJECTORY_ATOL``."""
    ref = np.load(DATA / "scenario_laws_head.npz")
    text = OLD_HM.replace('"-3000 m/s^2"', '"-3003 m/s^2"')
    assert text != OLD_HM
    got = run_old(text)
    scale = np.abs(ref["hm_x"]).max()
    assert np.abs(got["x"] - ref["hm_x"]).max() > 1e3 * TRAJECTORY_ATOL["hm"] * scale


# ----------------------------------------------------------------------------- each law
def _scenario(materials: str, particles: str = "glass", walls=(("floor", "glass", False),),
              contacts: str = "", radius=("40 um", "50 um"), steps=30) -> str:
    """A small bed of 30 spheres of ``particles`` in a box periodic in x, y, with walls
    (name, material, rigid) at the floor and, second, a lid above."""
    text = f"""
[simulation]
gravity = ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"]
periodic = ["x", "y"]
seed = 5
threads = 1
[domain]
lo = ["0 mm", "0 mm", "0 mm"]
hi = ["0.6 mm", "0.6 mm", "1.2 mm"]
{materials}
[particles]
count = 30
radius = "{radius[0]}"
radius_max = "{radius[1]}"
material = "{particles}"
region = {{ lo = ["0 mm", "0 mm", "0 mm"], hi = ["0.6 mm", "0.6 mm", "1 mm"] }}
{contacts}
"""
    for k, (name, mat, rigid) in enumerate(walls):
        z, nz = ("0 mm", 1) if k == 0 else ("1.1 mm", -1)
        text += (f'[[walls]]\nname = "{name}"\npoint = ["0 mm", "0 mm", "{z}"]\n'
                 f'normal = [0, 0, {nz}]\nmaterial = "{mat}"\nrigid = {str(rigid).lower()}\n')
    return text + f'[[stages]]\nkind = "settle"\nsteps = {steps}\n[output]\nenergy_every = 10\n'


HM = """
[materials.glass]
law = "hertz-mindlin"
E = "70 GPa"
nu = 0.22
mu = 0.4
restitution = 0.7
rolling_friction = 0.02
adhesion_work = "0.1 J/m^2"
adhesion_range = "1 nm"
density = "2500 kg/m^3"
[materials.steel]
law = "hertz-mindlin"
E = "0.2 TPa"
nu = 0.3
mu = 0.6
density = "7800 kg/m^3"
"""

JKR = """
[materials.glass]
law = "jkr"
E = "70 GPa"
nu = 0.22
mu = 0.4
adhesion_work = "0.05 J/m^2"
rolling_stiffness = "100 N/m"
rolling_friction = 0.05
twisting_friction = 0.3
density = "2500 kg/m^3"
[materials.steel]
law = "jkr"
E = "200 GPa"
nu = 0.3
mu = 0.6
adhesion_work = "20 mJ/m^2"
density = "7800 kg/m^3"
"""

LUDING = """
[materials.glass]
law = "luding"
k1 = "2 kN/m"
k2_max = "10 kN/m"
kc = "500 N/m"
phi_f = 0.05
mu = 0.5
gamma_n = "1e-4 kg/s"
kr = "1 kN/m"
mu_r = 0.1
density = "2500 kg/m^3"
[materials.steel]
law = "luding"
k1 = "6 kN/m"
k2_max = "12 kN/m"
kc = 0
phi_f = 0.1
mu = 0.3
density = "7800 kg/m^3"
"""

WALLS = (("floor", "steel", True), ("lid", "steel", False))


def _run(text, steps=None):
    scn = sc.loads(text)
    sim = sc.build_simulation(scn, threads=1)
    sim.setup()
    sim.run(steps or scn.total_steps)
    return scn, sim


def test_hertz_mindlin_material_needs_no_tomas_key():
    from adhesio.contact.peers.hertz_mindlin import HM_ADH, HM_E, HM_RANGE
    from adhesio.dem import HertzMindlin, Rigid
    from adhesio.dem.laws import by_name

    tomas_keys = {k.name for k in by_name("tomas2007").spec_keys} - {
        k.name for k in by_name("hertz-mindlin").spec_keys}
    assert not any(f"\n{k} =" in HM for k in tomas_keys | {"preset"})
    scn, sim = _run(_scenario(HM, walls=WALLS))
    glass = scn.engine[("glass", "hertz-mindlin")]
    assert glass == HertzMindlin(E=7e10, nu=0.22, mu=0.4, restitution=0.7, rolling_friction=0.02,
                                 adhesion_work=0.1, adhesion_range=1e-9, name="glass")
    assert scn.engine[("steel", "hertz-mindlin")].restitution == 0.5   # the scenario default
    m = sim.model
    assert isinstance(m.materials[2], Rigid) and m.law(0, 2).name == "hertz-mindlin"
    # floor: rigid steel (only the particle's compliance); lid: deformable steel (both)
    E1, E2 = 7e10 / (1 - 0.22 ** 2), 2e11 / (1 - 0.3 ** 2)
    assert m.params[0, 2, HM_E] == pytest.approx(E1, rel=1e-14)
    assert m.params[0, 1, HM_E] == pytest.approx(1 / (1 / E1 + 1 / E2), rel=1e-14)
    assert m.arm[0, 2] == 1.0 and m.arm[0, 1] == pytest.approx(E2 / (E1 + E2), rel=1e-14)
    assert m.params[0, 0, HM_ADH] == pytest.approx(2 * math.pi * 0.1)
    assert m.params[0, 1, HM_ADH] == 0.0 and m.params[0, 0, HM_RANGE] == 1e-9
    assert sim.state.step == 30 and np.isfinite(sim.state.x).all()


def test_jkr_scenario_sizes_the_neck_range_from_the_particles():
    from adhesio.contact.peers.jkr import J_E, J_W, critical_overlap

    scn, sim = _run(_scenario(JKR, walls=WALLS))
    rmax = float(scn.radius.max())
    assert 4e-5 < rmax <= 5e-5
    glass = scn.engine[("glass", "jkr")]
    assert glass.max_radius == rmax and glass.twisting_friction == 0.3
    m = sim.model
    assert m.law(0, 0).name == m.law(0, 1).name == m.law(0, 2).name == "jkr"
    for b in (0, 1, 2):   # every pair's range covers its largest contact, R* = r_max at a wall
        row = m.params[0, b]
        assert m.cutoff[0, b] == pytest.approx(2 * abs(critical_overlap(row[J_E], row[J_W], rmax)),
                                               rel=1e-12)
    assert m.params[0, 1, J_W] == pytest.approx(math.sqrt(0.05 * 0.02))   # geometric mean
    assert sim.state.step == 30 and np.isfinite(sim.state.x).all()
    # a max_radius that the particles exceed is refused by key
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(JKR.replace('twisting_friction = 0.3', 'max_radius = "45 um"'), walls=WALLS))
    assert exc.value.name == "materials.glass.max_radius" and "45 um" in str(exc.value)


def test_luding_scenario_with_walls_of_its_law():
    from adhesio.contact.peers.luding import LU_K1, LU_KC

    scn, sim = _run(_scenario(LUDING, walls=WALLS))
    m = sim.model
    assert m.law(0, 1).name == "luding"
    assert m.params[0, 2, LU_K1] == pytest.approx(2 * 2e3 * 6e3 / 8e3)    # mixed with the rigid floor's
    assert m.params[0, 1, LU_KC] == 0.0                                    # a non-adhesive side
    # the overlap splits as the springs' compliances 1/k1 at the deformable lid
    assert m.arm[0, 1] == pytest.approx((1 / 2e3) / (1 / 2e3 + 1 / 6e3), rel=1e-14)
    assert m.arm[0, 2] == 1.0
    # no moduli: no Rayleigh limit; the stiffest spring sets the step
    assert sim.timestep.rayleigh == math.inf and "contact" in sim.timestep.governed_by
    assert sim.state.step == 30 and np.isfinite(sim.state.x).all()


def test_mixed_laws_need_a_pair_law_and_get_one():
    """Hertz-Mindlin particles on a luding floor: refused without a [[contacts.pair]] (the two
    materials share no law), and the pair law must take both materials."""
    mats = HM.replace(HM[HM.index("[materials.steel]"):], LUDING[LUDING.index("[materials.steel]"):])
    walls = (("floor", "steel", False),)
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(mats, walls=walls))
    assert exc.value.name == "walls[0].material" and "contacts.pair" in exc.value.valid
    bad = '[[contacts.pair]]\nmaterials = ["glass", "steel"]\nmodel = "hertz-mindlin"\n'
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(mats, walls=walls, contacts=bad))
    assert exc.value.name == "contacts.pair[0].model" and "luding material" in str(exc.value)
    # the HM particles with a Tomas-section floor through the HM twin, and a luding wall that
    # meets nothing: no interaction between the two walls' materials of different laws
    tomas = '[materials.lime]\npreset = "limestone"\nd = "0.1 mm"\ndensity = "2700 kg/m^3"\n'
    ok = _scenario(mats + tomas, walls=(("floor", "lime", True),), contacts=(
        '[[contacts.pair]]\nmaterials = ["glass", "lime"]\nmodel = "hertz-mindlin"\n'))
    scn, sim = _run(ok)
    m = sim.model
    names = scn.material_names
    ig, il, isteel = names.index("glass"), names.index("lime"), names.index("steel")
    assert m.law(ig, m.n_materials - 1).name == "hertz-mindlin"     # the rigid floor
    assert m.law(il, isteel) is None and m.law(ig, isteel) is None
    assert sim.state.step == 30


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("text, old, new, key", [
    (HM, 'E = "70 GPa"\n', "", "materials.glass.E"),                         # required
    (HM, '"70 GPa"', '"70 GPa/s"', "materials.glass.E"),                      # wrong dimension
    (HM, '"70 GPa"', "7e10", "materials.glass.E"),                            # missing unit
    (HM, '"70 GPa"', '"-70 GPa"', "materials.glass.E"),                       # range
    (HM, "nu = 0.22", "nu = 0.7", "materials.glass.nu"),
    (HM, "restitution = 0.7", "restitution = 0", "materials.glass.restitution"),
    (HM, '"0.1 J/m^2"', '"0.1 J"', "materials.glass.adhesion_work"),
    (HM, "mu = 0.4", "mu = 0.4\nk1 = \"1 kN/m\"", "materials.glass.k1"),   # another law's key
    (HM, "mu = 0.4", "mu = 0.4\nC_H = \"1e-19 J\"", "materials.glass.C_H"),  # a Tomas key
    (HM, 'law = "hertz-mindlin"\nE', 'law = "dmt"\nE', "materials.glass.law"),
    (JKR, 'rolling_stiffness = "100 N/m"\n', "", "materials.glass.rolling_stiffness"),  # mu_r needs k_r
    (JKR, '"0.05 J/m^2"', '"0.05 N/m^2"', "materials.glass.adhesion_work"),
    (LUDING, 'k2_max = "10 kN/m"', 'k2_max = "1 kN/m"', "materials.glass.k2_max"),   # < k1
    (LUDING, 'kc = "500 N/m"\n', "", "materials.glass.kc"),
    (LUDING, 'k1 = "2 kN/m"', 'k1 = "2 kN"', "materials.glass.k1"),
    (LUDING, "phi_f = 0.05", "phi_f = 2", "materials.glass.phi_f"),
])
def test_bad_law_keys_are_refused_naming_the_key(text, old, new, key):
    assert old in text
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(text.replace(old, new, 1), walls=WALLS))
    assert exc.value.name == key, str(exc.value)
    assert key in str(exc.value) and "valid range" in str(exc.value)


def test_another_laws_key_says_which_law_has_it():
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(HM.replace("mu = 0.4", 'mu = 0.4\nk1 = "1 kN/m"', 1), walls=WALLS))
    assert 'law = "luding"' in str(exc.value)


def test_a_model_that_does_not_take_the_material_is_refused():
    with pytest.raises(ParameterError) as exc:
        sc.loads(_scenario(HM, walls=WALLS, contacts='[contacts]\nmodel = "tomas2007"\n'))
    assert exc.value.name == "contacts.model" and "hertz-mindlin material" in str(exc.value)


@pytest.mark.parametrize("old, new", [('"70 GPa"', '"70 parsecs"'), ("nu = 0.22", "nu = nan"),
                                      ('law = "hertz-mindlin"', 'law = "hertz"')])
def test_cli_refuses_a_bad_law_key_in_one_line_writing_nothing(tmp_path, capsys, old, new):
    from adhesio.dem.runner import main

    (tmp_path / "s.toml").write_text(_scenario(HM.replace(old, new, 1), walls=WALLS))
    assert main([str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    assert "parameter materials.glass." in lines[0] and "valid range is" in lines[0]
    assert not (tmp_path / "o").exists()


def test_cli_runs_a_scenario_of_each_law(tmp_path, capsys):
    from adhesio.dem.runner import main

    for name, mats in (("hm", HM), ("jkr", JKR), ("luding", LUDING)):
        (tmp_path / f"{name}.toml").write_text(_scenario(mats, walls=WALLS, steps=20))
        assert main([str(tmp_path / f"{name}.toml"), "--out", str(tmp_path / name), "--quiet"]) == 0
        assert (tmp_path / name / "energy.csv").is_file()


# ----------------------------------------------------------------------------- the engine
def test_jkr_particle_beyond_max_radius_is_refused():
    """The Python API: a JKR range sized for max_radius does not silently cut the necks of
    larger particles; the refusal names the particle, its radius and the limit."""
    from adhesio.dem import ContactModel, ParticleState, PlaneWall, Simulation
    from adhesio.dem.laws import JKR

    law = JKR(E=7e10, nu=0.22, mu=0.4, adhesion_work=0.05, max_radius=5e-5)
    x = [[0, 0, 2e-4], [0, 0, 5e-4]]
    ok = ParticleState.spheres(x, [5e-5, 4e-5], 2500)
    Simulation(ok, ContactModel([law]), walls=[PlaneWall((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0))
    big = ParticleState.spheres(x, [5e-5, 6e-5], 2500)
    with pytest.raises(ParameterError) as exc:
        Simulation(big, ContactModel([law]), walls=[PlaneWall((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0))
    assert exc.value.name == "particle 1 radius" and exc.value.value == 6e-5
    assert "R* <= 5e-05 m" in str(exc.value) and "max_radius" in str(exc.value)
    # without walls the largest contact is two particles' (R* = 3e-5 m): it fits
    Simulation(big, ContactModel([law]), gravity=(0, 0, 0))


# ----------------------------------------------------------------------------- powder cells
def test_powder_cell_with_each_law():
    """adhesio.powder's cell builds its law through the registry (no law switch): a
    TomasMaterial, and HertzMindlin, JKR and Luding materials, each for a few steps; the time
    step of the Hertz-Mindlin cell is the Hertz overlap formula it always used."""
    from adhesio import limestone
    from adhesio.dem import HertzMindlin, Tomas2007
    from adhesio.dem.laws import JKR, Luding
    from adhesio.powder.sample import Cell, CellSpec, make_law

    d = 1e-4
    hm = HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.5, adhesion_work=0.01)
    cases = [(limestone(d=2e-4, E=1e7, p_f=3e5, F_H0=1.1e-6), None, "tomas2007"),
             (hm, d, "hertz-mindlin"),
             (JKR(E=1e7, nu=0.28, mu=0.5, adhesion_work=0.01, max_radius=d), d, "jkr"),
             (Luding(k1=10.0, k2_max=50.0, kc=5.0, phi_f=0.05, mu=0.5, gamma_n=1e-6), d, "luding")]
    for m, d50, name in cases:
        cell = Cell(m, CellSpec(n=20, d50=d50, seed=3), sigma_max=1e3, threads=1)
        cell.run(20, 1e3)
        assert cell.sim.state.step == 20 and np.isfinite(cell.sim.state.x).all()
        assert cell.model.law(0, 0).name == name
        if d50 is None:   # the Tomas material's own size: r1 + r2
            assert cell.d50 == pytest.approx(2e-4)
    assert isinstance(make_law(limestone(), 0.2), Tomas2007)
    assert make_law(limestone(), 0.2).damping_normal == 0.2
    with pytest.raises(ParameterError) as exc:
        make_law("limestone", 0.1)
    assert exc.value.name == "material"
    # Hertz-Mindlin: the overlap under 30 sigma d50^2 + 2 pi w R*, as before
    cell = Cell(hm, CellSpec(n=20, d50=d, seed=3), sigma_max=1e3, threads=1)
    reff = cell._rmin / 2
    f = 30.0 * 1e3 * d ** 2 + 2 * math.pi * 0.01 * reff
    ov = (3 * f / (4 * (1.0 / (2 * (1 - 0.28 ** 2) / 1e7)) * math.sqrt(reff))) ** (2 / 3) / reff
    from adhesio import dem
    from adhesio.powder import quasistatic as qs

    est = dem.estimate_timestep(cell.state, cell.model, (), max_overlap=max(ov, 1e-6))
    assert cell.time_step(1e3) == qs.contact_time_step(est, cell.spec.dt_fraction)


# ----------------------------------------------------------------------------- docs
def test_docs_list_every_scenario_key_of_every_law():
    """docs/dem.md's scenario section names every key each law declares (a new key cannot go
    undocumented)."""
    from adhesio.dem import laws

    text = DOCS.read_text()
    sec = text[text.index("## Scenario materials"):]
    sec = sec[:sec.index("\n## ", 4)]
    for law in laws.REGISTRY:
        if not law.in_scenarios:
            continue
        assert f"`{law.name}`" in sec, law.name
        part = sec[sec.index(f"### `{law.name}`"):]
        part = part[:part.index("\n### ", 4)] if "\n### " in part[4:] else part
        for k in law.spec_keys:
            assert f"`{k.name}`" in part, (law.name, k.name)


EXAMPLES = sorted((Path(__file__).parents[2] / "examples" / "laws").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_of_each_law_builds(path):
    """examples/laws/*.toml parse and build (their runs take seconds: ``adhesio run``)."""
    scn = sc.load(path)
    sim = sc.build_simulation(scn, threads=1)
    assert {law.name for law in sim.model.laws()} == {scn.materials["beads"].law}
    assert sim.dt > 0 and scn.total_steps >= 10000


def test_examples_cover_every_law_with_a_scenario_form():
    from adhesio.dem import laws

    have = {sc.load(p).materials["beads"].law for p in EXAMPLES}
    assert have == {law.name for law in laws.REGISTRY if law.in_scenarios} - {"tomas2007"}


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_of_each_law_reaches_its_servo_target(tmp_path, path, capsys):
    """Each law's example settles a bed and servoes its lid to 500 Pa (a few seconds each)."""
    import re

    from adhesio.dem.runner import main

    assert main([str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    m = re.search(r"wall lid: .*stress ([0-9.e+-]+) Pa against the servo's target ([0-9.e+-]+) Pa",
                  capsys.readouterr().out)
    assert m and float(m.group(2)) == 500.0
    assert float(m.group(1)) == pytest.approx(500.0, rel=0.02)
