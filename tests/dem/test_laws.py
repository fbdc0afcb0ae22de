"""The contact-law interface and registry: every registered law is complete and reachable
through the engine's dispatch; pair tables, mixing, rigid and deformable walls; per-contact
output recovered from the pass equals the forces the particles feel."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio import dem
from adhesio.dem import ContactModel, HertzMindlin, ParticleState, PlaneWall, Rigid, Simulation
from adhesio.dem import laws
from adhesio.dem.laws.base import H_FORCE, H_OVERLAP, H_STATE, NSCRATCH, RESULT_FIELDS, STEP_ARGS
from adhesio.errors import ParameterError

R, RHO, E, NU = 1e-3, 2500.0, 1e8, 0.3


def test_every_law_is_complete_and_in_the_dispatch():
    assert laws.names()[:2] == ("hertz-mindlin", "tomas2007")
    for law in laws.REGISTRY:
        assert laws.by_name(law.name) is law and laws.LAWS[law.id] is law
        assert law.id >= 1 and law.step is not None and law.nparam > 0
        # the engine's common header: overlap, normal force, state in columns 0-2
        head = {f.name: f.offset for f in law.history}
        assert head["overlap"] == H_OVERLAP and head["normal_force"] == H_FORCE \
            and head["state"] == H_STATE
        # history fields do not overlap each other
        cols = np.zeros(law.nhist(), int)
        for f in law.history:
            cols[f.offset:f.offset + f.size] += 1
        assert cols.max() == 1, law.name
        # one branch of the generated chain per law
        assert f"mid == {law.id}:" in laws.LAW_STEP_SOURCE
        if law.stored_energy is not None:
            assert f"mid == {law.id}:" in laws.LAW_ENERGY_SOURCE
            assert f"mid == {law.id}:" in laws.LAW_RELEASE_SOURCE
    assert len(RESULT_FIELDS) == 16 and STEP_ARGS[0] == "tab"


def test_a_registry_row_that_is_not_a_complete_law_is_refused():
    """check_row: a class that is no ContactLaw, a law without a step, and a law that samples
    its stored energy without a release (its separating steps would be missing from the
    ledger) are refused naming the row; every registered law passes."""
    for k, law in enumerate(laws.REGISTRY):
        laws.check_row(k, law)

    class NoRelease(laws.REGISTRY[1]):
        name = "no-release"
        release = None

    class NoStep(laws.REGISTRY[0]):
        name = "no-step"
        step = None

    with pytest.raises(TypeError, match="row 7: 'no-release' samples its stored energy"):
        laws.check_row(7, NoRelease)
    with pytest.raises(TypeError, match="row 3: .* is not a complete ContactLaw"):
        laws.check_row(3, NoStep)
    with pytest.raises(TypeError, match="is not a complete ContactLaw"):
        laws.check_row(0, object)


def test_unknown_names_and_materials_are_refused_with_the_choices():
    with pytest.raises(ParameterError, match="hertz-mindlin"):
        laws.by_name("jkr2")
    with pytest.raises(ParameterError, match=r"materials\[0\]"):
        ContactModel([object()])


def test_the_dispatch_calls_the_pairs_law():
    """A one-row table through the generated law_step gives the law's own step's values."""
    hm = HertzMindlin(E=E, nu=NU, mu=0.5, restitution=0.5)
    row, _ = laws.HertzMindlinLaw.pack(hm, hm)
    tab = row.reshape(1, -1)
    args = (tab, 0, np.zeros(NSCRATCH), np.zeros(8), 0, 0, 1e-6, R / 2, 1e-6, 1.0, 0.0, 0.0,
            0.01, 0.0, 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-7)
    via = laws.law_step(laws.HertzMindlinLaw.id, *args[:3], np.zeros(8), *args[4:])
    own = laws.HertzMindlinLaw.step(*args)
    # (called from Python the dispatch is compiled on its own, without the pass's fastmath)
    assert via == pytest.approx(own, rel=1e-13, abs=0.0)
    assert laws.law_step(0, *args) == (0.0,) * 16
    fn = 4.0 / 3.0 * E / (2 * (1 - NU ** 2)) * math.sqrt(R / 2 * 1e-6) * 1e-6
    assert own[0] > fn  # approaching: damping adds to the Hertz force


def test_mixing_rules_and_the_contact_point_split():
    a = HertzMindlin(E=E, nu=NU, mu=0.4, adhesion_work=0.01)
    b = HertzMindlin(E=3 * E, nu=0.2, mu=0.6, adhesion_work=0.04)
    cm = ContactModel([a, b, Rigid(a)])
    assert cm.model_id[0, 1] == cm.model_id[1, 0] == laws.HertzMindlinLaw.id
    eab = 1.0 / ((1 - NU ** 2) / E + (1 - 0.04) / (3 * E))
    assert cm.params[0, 1, 0] == pytest.approx(eab, rel=1e-14)
    assert cm.params[0, 1, 2] == pytest.approx(0.5)                       # mu: mean
    assert cm.params[0, 1, 6] == pytest.approx(2 * math.pi * 0.02)        # w: geometric mean
    # the overlap splits as the compliances: equal sides 1/2, the softer side more
    ca, cb = (1 - NU ** 2) / E, (1 - 0.04) / (3 * E)
    assert cm.arm[0, 0] == 0.5
    assert cm.arm[0, 1] == pytest.approx(ca / (ca + cb), rel=1e-14)
    assert cm.arm[0, 1] + cm.arm[1, 0] == pytest.approx(1.0, rel=1e-14)
    # a rigid wall: the particle takes all of it, and the wall side adds no compliance
    assert cm.arm[0, 2] == 1.0
    assert cm.params[0, 2, 0] == pytest.approx(E / (1 - NU ** 2), rel=1e-14)
    assert cm.model_id[2, 2] == 0   # two walls never meet
    # an explicit pair from two materials of one law uses the law's mixing rule
    cm2 = ContactModel([a, a], pairs={(0, 1): (a, b)})
    assert cm2.params[0, 1, 0] == pytest.approx(eab, rel=1e-14)
    with pytest.raises(ParameterError, match="Rigid"):
        ContactModel([a, Rigid(a)], pairs={(0, 1): Rigid(a)})


def _wall_torque(rigid: bool):
    """A sphere pressed on a wall and dragged sideways: the wall's torque arm."""
    hm = HertzMindlin(E=E, nu=NU, mu=10.0)
    mats = [hm, Rigid(hm)] if rigid else [hm]
    delta = 2e-6
    st = ParticleState.spheres([[0, 0, R - delta]], R, RHO, v=[[1e-3, 0, 0]])
    wall = PlaneWall((0, 0, 0), (0, 0, 1), material=len(mats) - 1)
    sim = Simulation(st, ContactModel(mats), walls=[wall], dt=1e-8, gravity=(0, 0, 0))
    sim.compute_forces(dt=1e-8)
    d = sim.contact_arrays()
    ft = d["wall_force_tangential"][0]
    arm = -st.torque[0, 1] / ft[0]   # torque on i = a_i n x F_T, n = -e_z
    return arm, delta, d


@pytest.mark.parametrize("rigid", [False, True])
def test_a_walls_contact_point_is_set_by_its_material(rigid):
    arm, delta, d = _wall_torque(rigid)
    assert arm == pytest.approx(R - (delta if rigid else delta / 2), rel=1e-9)
    assert d["wall_overlap"][0] == pytest.approx(delta, rel=1e-9)


def test_contact_arrays_give_the_forces_the_particles_feel():
    """Sum the per-contact output over each particle: it equals the engine's force and torque
    (a sheared, frictional, rolling-resistant pack with walls, after some steps)."""
    rng = np.random.default_rng(3)
    x = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(2)], float) * 1.96 * R
    x += rng.normal(0, 0.01 * R, x.shape) + [0, 0, R]
    v = rng.normal(0, 0.05, x.shape)
    st = ParticleState.spheres(x, R, RHO, v=v)
    hm = HertzMindlin(E=E, nu=NU, mu=0.3, restitution=0.5, rolling_friction=0.1)
    sim = Simulation(st, ContactModel([hm]), walls=[PlaneWall((0, 0, 0), (0, 0, 1))],
                     dt=2e-8, gravity=(0, 0, -9.81))
    sim.run(300)
    d = sim.contact_arrays()
    assert len(d["i"]) > 5 and len(d["wall_i"]) > 0
    n = len(st.radius)
    f = np.zeros((n, 3))
    t = np.zeros((n, 3))
    for pre, i, j in (("", d["i"], d["j"]), ("wall_", d["wall_i"], None)):
        nrm, fn, ft = d[pre + "normal"], d[pre + "force_normal"], d[pre + "force_tangential"]
        mr, mto = d[pre + "moment_rolling"], d[pre + "moment_twisting"]
        ov = d[pre + "overlap"]
        fi = -fn[:, None] * nrm + ft
        a_i = st.radius[i] - (0.5 if j is not None else 0.5) * ov
        ti = a_i[:, None] * np.cross(nrm, ft) + mr + mto[:, None] * nrm
        np.add.at(f, i, fi)
        np.add.at(t, i, ti)
        if j is not None:
            a_j = st.radius[j] - 0.5 * ov
            np.add.at(f, j, -fi)
            np.add.at(t, j, a_j[:, None] * np.cross(nrm, ft) - mr - mto[:, None] * nrm)
        # Coulomb's limit on the total tangential force
        assert np.all(np.linalg.norm(ft, axis=1) <= 0.3 * np.maximum(fn, 0) * (1 + 1e-9) + 1e-30)
    f += st.mass[:, None] * np.array([0, 0, -9.81])
    scale = np.abs(st.force).max()
    assert np.allclose(f, st.force, rtol=0, atol=1e-9 * scale)
    assert np.allclose(t, st.torque, rtol=0, atol=1e-9 * np.abs(st.torque).max())
    # the named history fields of the law
    h = d["history"]
    assert h["hertz-mindlin.normal_force"] == pytest.approx(d["fn"])
    assert h["hertz-mindlin.shear_displacement"].shape == (len(d["i"]), 3)


def test_scenario_models_are_the_registered_laws_with_a_scenario_form():
    from adhesio.dem import scenario

    assert set(scenario.MODELS) == {law.name for law in laws.REGISTRY if law.in_scenarios}
    assert {"hertz-mindlin", "tomas2007"} <= set(scenario.MODELS)
    _ = dem


def test_the_engine_gives_the_library_kernels_normal_force():
    """One implementation: the pass's tomas2007 normal force is the library's normal_update
    (the lab's kernel) at every row's overlap, to rounding.  (Bitwise equality does not hold:
    the pass is compiled with fastmath, and the rounding there depends on the code around it.)
    A different law or parameter row would be off by far more."""
    from numba import njit

    from adhesio.contact.tomas import params as P
    from adhesio.contact.tomas.history import NHIST, N_F, N_H
    from adhesio.contact.tomas.normal import normal_update
    from adhesio.dem import Tomas2007
    from adhesio.material import TomasMaterial

    mat = TomasMaterial.equal_spheres(2 * R, 1e7, 0.28, C_H=1e-19, a0=0.4e-9, p_f=3e5, mu_i=0.5,
                                      kappa_A=5.0 / 6.0, F_H0_given=6.3e-5, kappa_p_given=0.1)
    rng = np.random.default_rng(5)
    g = (np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5)
    x = g * 1.985 * R + rng.uniform(-0.01 * R, 0.01 * R, g.shape)
    st = ParticleState.spheres(x, R, RHO)
    sim = Simulation(st, ContactModel([Tomas2007(mat)]), dt=1e-7, gravity=(0, 0, 0), threads=1)
    sim.compute_forces(0.0)
    cl = sim.contacts
    rows = np.flatnonzero(cl.live[:cl.n_active] > 0)
    assert rows.size > 50

    @njit
    def lib(p, h):
        return normal_update(p, np.zeros(NHIST), 0, h)

    p = P.contact_parameters(mat)   # equal spheres: r_1,2 is the material's own
    ref = np.array([lib(p, cl.hist[c, N_H]) for c in rows])
    got = cl.hist[rows, N_F]
    scale = np.abs(ref).max()
    assert np.all(np.abs(got - ref) <= 1e-13 * scale)
    # control: the library with the adhesion of another material is far off
    q = p.copy()
    q[P.F_H0] *= 1.001
    assert np.abs(np.array([lib(q, cl.hist[c, N_H]) for c in rows]) - got).max() > 1e-6 * scale


SMALL = (__import__("pathlib").Path(__file__).parent / "data" / "small_bed.toml").read_text()


@pytest.mark.parametrize("model", ["tomas2007", "hertz-mindlin"])
def test_a_scenario_wall_can_be_rigid(model):
    from adhesio.dem import scenario as sc

    text = SMALL.replace('name = "floor"', 'name = "floor"\nrigid = true').replace(
        "[particles]", f'[contacts]\nmodel = "{model}"\n[particles]')
    sim = sc.build_simulation(sc.loads(text), threads=1)
    floor, lid = sim.walls[sim.wall_index("floor")], sim.walls[sim.wall_index("lid")]
    assert isinstance(sim.model.materials[floor.material], Rigid)
    assert sim.model.arm[0, floor.material] == 1.0 and sim.model.arm[0, lid.material] == 0.5
    with pytest.raises(ParameterError, match=r"walls\[0\]\.rigid"):
        sc.loads(SMALL.replace('name = "floor"', 'name = "floor"\nrigid = "yes"'))


def test_contacts_h5_frames_and_a_resume_drops_later_ones(tmp_path):
    import h5py

    from adhesio.dem import scenario as sc
    from adhesio.dem.operations import ContactWriter

    sim = sc.build_simulation(sc.loads(SMALL), threads=1)
    w = ContactWriter(tmp_path / "contacts.h5", every=50)
    sim.run(200, operations=[w])
    w.close()
    with h5py.File(tmp_path / "contacts.h5") as f:
        steps = sorted(int(g.attrs["step"]) for g in f.values())
        last = f[f"step_{steps[-1]:012d}"]
        d = sim.contact_arrays()
        assert np.array_equal(last["id_i"][()], sim.state.id[d["i"]])
        assert np.allclose(last["force_tangential"][()], d["force_tangential"])
        assert "tomas2007.unload_force" in last["history"]
        assert "force_normal" in last["wall"] and last["wall/history"]["tomas2007.state"].shape == d["wall_i"].shape
    assert steps == [50, 100, 150, 200]
    # a run that restarts from step 100 rewrites the frames after it
    sim2 = sc.build_simulation(sc.loads(SMALL), threads=1)
    sim2.run(100)
    w2 = ContactWriter(tmp_path / "contacts.h5", every=50)
    w2(sim2)
    w2.close()
    with h5py.File(tmp_path / "contacts.h5") as f:
        assert sorted(int(g.attrs["step"]) for g in f.values()) == [50, 100]
