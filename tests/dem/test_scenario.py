"""Scenario files: units at the boundary, and every bad input refused before a run, by key."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio.dem import scenario as sc
from adhesio.errors import ParameterError

BASE = """
[simulation]
dt = "auto"
gravity = ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"]
periodic = ["x", "y"]
seed = 3

[domain]
lo = ["0 um", "0 um", "0 um"]
hi = ["10 um", "10 um", "20 um"]

[materials.lime]
preset = "limestone"
density = "2700 kg/m^3"
E = "150 GPa"
restitution = 0.5

[particles]
count = 40
radius = "0.6 um"
material = "lime"
region = { lo = ["0 um", "0 um", "1 um"], hi = ["10 um", "10 um", "15 um"] }

[contacts]
model = "tomas2007"

[[walls]]
name = "floor"
point = ["0 um", "0 um", "0 um"]
normal = [0, 0, 1]
material = "lime"

[[walls]]
name = "lid"
point = ["0 um", "0 um", "18 um"]
normal = [0, 0, -1]
material = "lime"

[[stages]]
kind = "settle"
steps = 100

[[stages]]
kind = "servo"
wall = "lid"
stress = "10 kPa"
max_speed = "0.01 m/s"
steps = 50

[output]
vtk_every = 50
"""


def test_base_scenario_parses_to_si():
    s = sc.loads(BASE)
    np.testing.assert_allclose(s.gravity, [0, 0, -9.81])
    np.testing.assert_allclose(s.hi, [1e-5, 1e-5, 2e-5])
    assert s.periodic == (0, 1) and s.dt is None
    assert s.materials["lime"].density == 2700.0
    assert s.materials["lime"].law == "tomas2007"           # a section without law: the paper's
    assert s.engine[("lime", "tomas2007")].material.E1 == 1.5e11
    assert s.engine[("lime", "tomas2007")].material.mu_i == 0.76  # from the preset
    assert s.radius.shape == (40,) and np.all(s.radius == 6e-7)
    assert s.stages[1].stress == 1e4 and s.stages[1].wall == "lid"
    assert s.total_steps == 150
    assert s.model_of("lime", "lime") == "tomas2007"
    assert s.output.vtk_every == 50 and s.output.energy_every == 100


def test_random_packing_has_no_overlaps_and_respects_region_and_seed():
    s = sc.loads(BASE)
    x, r = s.x, s.radius
    box = s.hi - s.lo
    d = x[:, None, :] - x[None, :, :]
    d[..., :2] -= box[:2] * np.round(d[..., :2] / box[:2])  # periodic in x, y
    dist = np.linalg.norm(d, axis=2) + np.eye(len(x)) * 1.0
    assert np.all(dist >= r[:, None] + r[None, :])
    assert np.all(x[:, 2] - r >= 1e-6) and np.all(x[:, 2] + r <= 15e-6)
    np.testing.assert_array_equal(sc.loads(BASE).x, x)  # same seed, same bed
    assert not np.array_equal(sc.loads(BASE.replace("seed = 3", "seed = 4")).x, x)


def test_xyz_file_particles(tmp_path):
    (tmp_path / "bed.xyz").write_text("1e-6 1e-6 2e-6\n3e-6 3e-6 2e-6\n")
    text = BASE.replace('count = 40\n', 'file = "bed.xyz"\n').replace(
        'region = { lo = ["0 um", "0 um", "1 um"], hi = ["10 um", "10 um", "15 um"] }\n', "")
    (tmp_path / "s.toml").write_text(text)
    s = sc.load(tmp_path / "s.toml")
    np.testing.assert_array_equal(s.x, [[1e-6, 1e-6, 2e-6], [3e-6, 3e-6, 2e-6]])


@pytest.mark.parametrize("old,new,key", [
    ("seed = 3", "seed = 3\nspeed = 1", "simulation.speed"),                 # unknown key
    ('[output]', '[outputs]', "outputs"),                                    # unknown section
    ('material = "lime"\nregion', 'material = "sand"\nregion', "particles.material"),  # missing material
    ('name = "lid"\npoint = ["0 um", "0 um", "18 um"]\nnormal = [0, 0, -1]\nmaterial = "lime"',
     'name = "lid"\npoint = ["0 um", "0 um", "18 um"]\nnormal = [0, 0, -1]\nmaterial = "steel"',
     "walls[1].material"),
    ('"10 kPa"', '"10 kg"', "stages[1].stress"),                             # wrong dimension
    ('"10 kPa"', '"10 kPascalz"', "stages[1].stress"),                       # unknown unit
    ('radius = "0.6 um"', 'radius = 0.6', "particles.radius"),               # missing unit
    ('radius = "0.6 um"', 'radius = "nan um"', "particles.radius"),          # NaN
    ('E = "150 GPa"', 'E = nan', "materials.lime.E"),                        # NaN literal
    ('E = "150 GPa"', 'E = "-1 GPa"', "materials.lime.E"),                   # material's own check
    ('model = "tomas2007"', 'model = "jkr"', "contacts.model"),      # jkr takes no Tomas material
    ('model = "tomas2007"', 'model = "dmt"', "contacts.model"),
    ('preset = "limestone"', 'law = "jkr"\npreset = "limestone"', "materials.lime.preset"),
    ('wall = "lid"', 'wall = "roof"', "stages[1].wall"),
    ('kind = "settle"', 'kind = "relax"', "stages[0].kind"),
    ('steps = 100', 'steps = -5', "stages[0].steps"),
    ('"18 um"]\nnormal', '"0.5 um"]\nnormal', "walls[1].point"),             # facing walls overlap
    ('"0 um"]\nnormal = [0, 0, 1]', '"5 um"]\nnormal = [0, 0, 1]', "walls[0].point"),  # cuts particles
    ('normal = [0, 0, 1]', 'normal = [1, 0, 0]', "walls[0].normal"),         # along a periodic axis
    ('normal = [0, 0, 1]', 'normal = [0, 0, 0]', "walls[0].normal"),
    ('count = 40', 'count = 4000', "particles.count"),                       # cannot pack
    ('dt = "auto"', 'dt = "-1 ns"', "simulation.dt"),
    ('periodic = ["x", "y"]', 'periodic = ["x", "w"]', "simulation.periodic"),
    ('seed = 3', 'seed = 3\nshear_rate = "10 1/s"', "simulation.shear_rate"),   # z not periodic
    ('seed = 3', 'seed = 3\nshear_rate = "10 m/s"', "simulation.shear_rate"),
    ('seed = 3', 'seed = 3\nshear_rate = 10', "simulation.shear_rate"),         # missing unit
    ('vtk_every = 50', 'vtk_every = "often"', "output.vtk_every"),
    ('restitution = 0.5', 'restitution = 1.5', "materials.lime.restitution"),
    ('preset = "limestone"', 'preset = "chalk"', "materials.lime.preset"),
    ('restitution = 0.5', 'restitution = 0.5\nadhesion_work = "1 N"', "materials.lime.adhesion_work"),
    ('restitution = 0.5', 'restitution = 0.5\nadhesion_work = "-1 mJ/m^2"', "materials.lime.adhesion_work"),
    ('restitution = 0.5', 'restitution = 0.5\nadhesion_range = "0 nm"', "materials.lime.adhesion_range"),
    ('restitution = 0.5', 'restitution = 0.5\nadhesion_range = 1e-9', "materials.lime.adhesion_range"),
    ('restitution = 0.5', 'restitution = 0.5\nadhesion_wrok = "1 mJ/m^2"', "materials.lime.adhesion_wrok"),
])
def test_bad_input_is_refused_naming_the_key(old, new, key):
    assert old in BASE
    with pytest.raises(ParameterError) as exc:
        sc.loads(BASE.replace(old, new, 1))
    assert exc.value.name == key, str(exc.value)
    assert key in str(exc.value) and "valid" in str(exc.value)


@pytest.mark.parametrize("values,expect", [
    ('E1 = "10 MPa"\nE2 = "10 MPa"', {"E1": 1e7, "E2": 1e7, "nu1": 0.28}),
    ('E1 = "10 MPa"', {"E1": 1e7, "E2": 1.5e11}),                    # E2 keeps the preset's E
    ('nu2 = 0.2', {"nu1": 0.28, "nu2": 0.2}),
    ('r1 = "0.5 um"', {"r1": 5e-7, "r2": 6e-7}),
])
def test_side_keys_override_the_preset(values, expect):
    m = sc.loads(BASE.replace('E = "150 GPa"\n', values + "\n")).engine[("lime", "tomas2007")].material
    for k, v in expect.items():
        assert getattr(m, k) == pytest.approx(v), k


@pytest.mark.parametrize("values,key,valid", [
    ("nu1 = 0.9", "materials.lime.nu1", "(-1, 0.5]"),
    ('E2 = "-1 MPa"', "materials.lime.E2", "(0, inf)"),
    ('E1 = "1e-300 MPa"', "materials.lime.E1", ">= "),                 # derived overflow
])
def test_side_keys_with_a_preset_are_validated(values, key, valid):
    with pytest.raises(ParameterError) as exc:
        sc.loads(BASE.replace('E = "150 GPa"\n', values + "\n"))
    assert exc.value.name == key and exc.value.valid.startswith(valid), str(exc.value)


@pytest.mark.parametrize("steps", [2 ** 63 - 1, 2 ** 63, 1e30, sc.MAX_STEPS + 1])
def test_steps_have_an_upper_bound_with_a_run_time_estimate(steps):
    with pytest.raises(ParameterError) as exc:
        sc.loads(BASE.replace("steps = 100", f"steps = {steps}"))
    assert exc.value.name == "stages[0].steps", str(exc.value)
    assert f"{sc.MAX_STEPS:,}" in exc.value.valid and "would take about" in str(exc.value)
    assert sc.loads(BASE.replace("steps = 100", f"steps = {sc.MAX_STEPS}")).stages[0].steps == sc.MAX_STEPS


def test_periodic_box_shorter_than_three_ranges_is_refused_naming_the_domain():
    s = sc.loads(BASE.replace('hi = ["10 um", "10 um", "20 um"]', 'hi = ["3 um", "10 um", "20 um"]')
                 .replace('hi = ["10 um", "10 um", "15 um"] }', 'hi = ["3 um", "10 um", "15 um"] }')
                 .replace("count = 40", "count = 5"))
    with pytest.raises(ParameterError) as exc:
        sc.build_simulation(s, threads=1)
    assert exc.value.name == "domain.hi", str(exc.value)
    assert "domain.lo" in str(exc.value) and ">= " in exc.value.valid and "along x" in str(exc.value)


def test_a_scenario_that_is_not_utf8_is_named(tmp_path):
    (tmp_path / "s.toml").write_bytes(BASE.encode().replace(b"limestone", b"limest\xf6ne"))
    with pytest.raises(ParameterError) as exc:
        sc.load(tmp_path / "s.toml")
    assert exc.value.name == "scenario" and str(tmp_path / "s.toml") in str(exc.value)
    assert "UTF-8" in str(exc.value)


def test_malformed_toml_and_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="TOML"):
        sc.loads("[simulation\n")
    with pytest.raises(ParameterError, match="scenario"):
        sc.load(tmp_path / "nope.toml")


def test_quantity_converts_and_refuses():
    assert sc.quantity("k", "1.2um", "m") == pytest.approx(1.2e-6)
    assert sc.quantity("k", "150GPa", "Pa") == 1.5e11
    assert sc.quantity("k", 0, "m") == 0.0
    assert sc.quantity("k", "50 %", None) == pytest.approx(0.5)
    for bad in ("inf m", "1 s"):
        with pytest.raises(ParameterError):
            sc.quantity("k", bad, "m")
    assert math.isfinite(sc.quantity("k", 0.3, None))


STEEL = """
[materials.steel]
d = "1 um"
E = "200 GPa"
nu = 0.3
C_H = "4e-19 J"
a0 = "0.4 nm"
p_f = "1 GPa"
mu_i = 0.3
kappa_A = 0.8
density = "7800 kg/m^3"
"""


def test_builder_maps_materials_walls_and_pair_models():
    text = BASE.replace("[particles]", STEEL + "\n[particles]").replace(
        'model = "tomas2007"', 'model = "tomas2007"\n[[contacts.pair]]\nmaterials = ["lime", "steel"]\n'
        'model = "hertz-mindlin"')
    text = text.replace('normal = [0, 0, 1]\nmaterial = "lime"', 'normal = [0, 0, 1]\nmaterial = "steel"')
    s = sc.loads(text)
    sim = sc.build_simulation(s, threads=1)
    names = sim.model.names()
    assert names[(0, 0)] == "tomas2007" and names[(0, 1)] == "hertz-mindlin"
    assert [w.material for w in sim.walls] == [1, 0]
    assert sim.periodic == (True, True, False)
    np.testing.assert_allclose(sim.gravity, [0, 0, -9.81])
    assert sim.dt == pytest.approx(0.5 * sim.timestep.limit)
    np.testing.assert_allclose(sim.state.mass, 2700 * 4 / 3 * np.pi * s.radius ** 3)


def test_unlike_tomas_pair_is_refused_before_the_run():
    text = BASE.replace("[particles]", STEEL + "\n[particles]").replace(
        'normal = [0, 0, 1]\nmaterial = "lime"', 'normal = [0, 0, 1]\nmaterial = "steel"')
    with pytest.raises(ParameterError) as exc:
        sc.loads(text)
    assert exc.value.name == "walls[0].material" and "mixing rule" in str(exc.value)


def test_hertz_mindlin_adhesion_keys():
    """adhesion_work / adhesion_range reach the Hertz-Mindlin law in SI; mixed with a Tomas
    material's Hertz-Mindlin side (w = 0 there) the pair is not adhesive (geometric mean)."""
    from adhesio.contact.peers.hertz_mindlin import HM_ADH, HM_RANGE

    text = BASE.replace('model = "tomas2007"', 'model = "hertz-mindlin"').replace(
        "restitution = 0.5", 'restitution = 0.5\nadhesion_work = "1.4 mJ/m^2"\nadhesion_range = "2 nm"')
    s = sc.loads(text)
    assert s.materials["lime"].values["adhesion_work"] == pytest.approx(1.4e-3)
    assert s.materials["lime"].values["adhesion_range"] == pytest.approx(2e-9)
    sim = sc.build_simulation(s, threads=1)
    law = sim.model.materials[0]
    assert law.adhesion_work == pytest.approx(1.4e-3) and law.range == pytest.approx(2e-9)
    assert sim.model.params[0, 0, HM_ADH] == pytest.approx(2 * math.pi * 1.4e-3)
    assert sim.model.params[0, 0, HM_RANGE] == pytest.approx(2e-9) == sim.model.max_cutoff
    mixed = BASE.replace("[particles]", STEEL + "\n[particles]").replace(
        "restitution = 0.5", 'restitution = 0.5\nadhesion_work = "1.4 mJ/m^2"').replace(
        'model = "tomas2007"', 'model = "tomas2007"\n[[contacts.pair]]\nmaterials = ["lime", "steel"]\n'
        'model = "hertz-mindlin"')
    sim = sc.build_simulation(sc.loads(mixed), threads=1)
    assert sim.model.params[0, 1, HM_ADH] == 0.0 and sim.model.cutoff[0, 1] == 0.0


def test_shear_rate_builds_lees_edwards_images():
    text = BASE.replace('periodic = ["x", "y"]', 'periodic = ["x", "y", "z"]\nshear_rate = "5 1/ms"')
    # no walls in a box periodic along z: one settle stage
    text = text[:text.index("[[walls]]")] + '[[stages]]\nkind = "settle"\nsteps = 10\n'
    s = sc.loads(text)
    assert s.shear_rate == pytest.approx(5000.0)
    sim = sc.build_simulation(s, threads=1)
    assert sim.shear_rate == pytest.approx(5000.0)
    assert sim.periodic == (True, True, True)


BOX = ('periodic = ["x", "y"]', 'periodic = ["x", "y", "z"]')


def _box_scenario(stages):
    text = BASE.replace(*BOX)
    return text[:text.index("[[walls]]")] + stages


def test_box_stages_parse():
    s = sc.loads(_box_scenario('[[stages]]\nkind = "box_servo"\nstress = "2 kPa"\nmax_rate = "40 1/s"\n'
                               'steps = 10\n[[stages]]\nkind = "box_rate"\nstrain_rate = "-5 1/s"\n'
                               'shear_rate = "3 1/ms"\nsteps = 10\n'))
    a, b = s.stages
    assert (a.stress, a.max_rate, a.box_gain, a.shear_rate) == (2e3, 40.0, None, None)
    assert b.strain_rate == -5.0 and b.shear_rate == pytest.approx(3e3)


@pytest.mark.parametrize("stages, key", [
    ('kind = "box_servo"\nstress = "2 kPa"\nsteps = 10\n', "stages[0].max_rate"),
    ('kind = "box_servo"\nstress = "2 kPa"\nmax_rate = "4 m/s"\nsteps = 10\n', "stages[0].max_rate"),
    ('kind = "box_rate"\nstrain_rate = "nan 1/s"\nsteps = 10\n', "stages[0].strain_rate"),
    ('kind = "box_rate"\nstrain_rate = "1 1/s"\nstress = "1 kPa"\nsteps = 10\n', "stages[0].stress"),
])
def test_bad_box_stage_is_refused_naming_the_key(stages, key):
    with pytest.raises(ParameterError) as exc:
        sc.loads(_box_scenario("[[stages]]\n" + stages))
    assert exc.value.name == key, str(exc.value)


def test_box_stage_needs_a_periodic_box():
    # x, y periodic only (the base scenario): no period along z to move, no Lees-Edwards shear
    text = BASE.replace('kind = "settle"\nsteps = 100', 'kind = "box_rate"\nstrain_rate = "1 1/s"\nsteps = 100')
    with pytest.raises(ParameterError) as exc:
        sc.loads(text)
    assert exc.value.name == "stages[0].kind"
    text = BASE.replace('kind = "settle"\nsteps = 100', 'kind = "settle"\nshear_rate = "1 1/s"\nsteps = 100')
    with pytest.raises(ParameterError) as exc:
        sc.loads(text)
    assert exc.value.name == "stages[0].shear_rate"
