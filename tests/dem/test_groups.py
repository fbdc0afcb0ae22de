"""The kernels' grouped arguments (adhesio.dem.engine.groups): the groups hold the very arrays the
engine owns, a group made before the contact list replaced its arrays is detected as stale and
the engine makes new ones, and the grouped kernels reproduce the numbers of the kernels they
replaced (the long positional argument lists)."""
from __future__ import annotations

import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Servo, Simulation, Tomas2007, box_walls
from adhesio.material import TomasMaterial

R, RHO = 0.5e-3, 2700.0
HM = HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.5, rolling_friction=0.05)


def _tomas():
    return Tomas2007(TomasMaterial.equal_spheres(2 * R, 1e7, 0.28, C_H=1e-19, a0=0.4e-9, p_f=3e5,
                                                 mu_i=0.5, kappa_A=5.0 / 6.0, F_H0_given=6.3e-5,
                                                 kappa_p_given=0.1))


def _walled(law, capacity=0, threads=1):
    """125 spheres in a box with five fixed walls and a lid servo-controlled to 50 Pa."""
    rng = np.random.default_rng(7)
    g = (np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * 1.95 * R
    x = g + rng.uniform(-0.02 * R, 0.02 * R, g.shape)
    st = ParticleState.spheres(x, rng.uniform(0.96 * R, 1.0 * R, len(x)), RHO,
                               v=rng.normal(0, 0.02, x.shape), omega=rng.normal(0, 20.0, x.shape))
    walls = box_walls((0, 0, 0), (9.8 * R, 9.8 * R, 10.0 * R))
    walls[-1].servo = Servo(stress=50.0, area=(9.8 * R) ** 2, max_speed=0.5)
    return Simulation(st, ContactModel([law]), walls=walls, dt=2e-6, threads=threads, sort_every=2,
                      capacity=capacity, energy_every=50)


def _periodic(threads=2):
    """120 spheres in a fully periodic cell, sheared (Lees-Edwards) and servo-compressed along z."""
    from adhesio.dem.scenario import random_packing

    lo, hi = np.zeros(3), np.array([5e-3, 5e-3, 8e-3])
    x, r = random_packing(120, 0.45e-3, 0.55e-3, lo, hi, 3, periodic=(0, 1, 2))
    rng = np.random.default_rng(5)
    st = ParticleState.spheres(x, r, RHO, v=rng.normal(0, 0.05, x.shape))
    sim = Simulation(st, ContactModel([HertzMindlin(E=1e7, nu=0.3, mu=0.3, restitution=0.5)]),
                     box=(lo, hi), periodic=(True, True, True), shear_rate=20.0, dt=5e-6,
                     gravity=(0, 0, 0), energy_every=50, threads=threads, sort_every=2)
    sim.set_box_servo(500.0, gain=0.05, max_rate=50.0)
    return sim


def _figures(sim, steps) -> dict:
    """Numbers of a run that each kernel contributes to: the first contact pass (forces), then
    after ``steps`` steps the motion, the energy terms (the laws' tallies, sampled stored
    energy, gravity and wall work), the walls, the periodic frame and the cell stress."""
    sim.setup()
    st = sim.state
    out = {"force0": float(np.abs(st.force).sum()), "torque0": float(np.abs(st.torque).sum())}
    sim.run(steps)
    o = np.argsort(st.id)
    out.update(x=float(np.abs(st.x[o] - st.x[o].mean(0)).sum()), v=float(np.abs(st.v).sum()),
               omega=float(np.abs(st.omega).sum()), force=float(np.abs(st.force).sum()),
               stored=sim.stored_energy()[0], rebuilds=sim.rebuilds)
    for k in ("work_gravity", "work_walls", "dissipated_damping", "dissipated_friction",
              "dissipated_rolling", "contact_work_normal"):
        out[k] = sim.energy[k][-1]
    if sim.walls:
        k = len(sim.walls) - 1
        out.update(lid_z=float(sim.wall_position(k)[2]), lid_force=float(sim.wall_force(k)[2]))
    if all(sim.periodic):
        out.update(box_height=sim.box_height, image_shift=sim.image_shift,
                   stress_zz=float(sim.cell_stress()[2, 2]), stress_xz=float(sim.cell_stress()[0, 2]))
    return out


# The same runs with the kernels before the grouped arguments (positional argument lists):
# benchmarks-free regression values, to rounding (fastmath lets a compiler contract the last
# bits differently on another CPU; a mix-up of two arrays changes them at the first digits).
REFERENCE = {
    "hertz-mindlin": {
        "force0": 1.6355781104676521, "torque0": 6.455349617977102e-05, "x": 0.4419328890903521,
        "v": 8.43648912877674, "omega": 12176.634409661969, "force": 0.14724022761536287,
        "stored": 7.018495390785806e-07, "rebuilds": 7, "work_gravity": -3.334535804013594e-08,
        "work_walls": 9.965035646276875e-06, "dissipated_damping": 1.4309498466642635e-05,
        "dissipated_friction": 2.420332034360162e-06, "dissipated_rolling": 4.762454199543285e-07,
        "contact_work_normal": 0.0, "lid_z": 0.0049199999999999895,
        "lid_force": -0.030687073388886845,
    },
    "tomas2007": {
        "force0": 0.5783499522812058, "torque0": 0.0, "x": 0.4413184554740317,
        "v": 7.037427250905801, "omega": 11032.22524799186, "force": 0.10223916975237884,
        # stored: the normal potential relative to the cut-off (before: to infinity, 9.95884017e-08)
        "stored": 9.958856059500487e-08, "rebuilds": 3, "work_gravity": -1.82233386992899e-08,
        "work_walls": -2.2867315904089642e-08, "dissipated_damping": 0.0,
        "dissipated_friction": 8.607760007458943e-07, "dissipated_rolling": 1.911300371882911e-07,
        # with the work of the steps that leave the range (laws.base.release_normal_work;
        # before: -1.16323676e-06); the trajectory figures are unchanged
        "contact_work_normal": -1.1631348617259725e-06, "lid_z": 0.004917888321087655,
        "lid_force": 0.001267720766405011,
    },
    "periodic": {
        "force0": 0.0, "torque0": 0.0, "x": 0.5405905353693177, "v": 14.167989137999845,
        "omega": 6898.064272154669, "force": 0.002615931325634404,
        "stored": 1.1829119182525395e-09, "rebuilds": 12, "work_gravity": 0.0,
        "work_walls": 3.555729302882634e-07, "dissipated_damping": 1.967492697759091e-07,
        "dissipated_friction": 5.280947239718782e-08, "dissipated_rolling": 0.0,
        "contact_work_normal": 0.0, "box_height": 0.0077117624426554605,
        "image_shift": 0.00023565560362426015, "stress_zz": 3.052021840548115,
        "stress_xz": -0.23180655158207178,
    },
}


def _run_case(name):
    if name == "periodic":
        return _figures(_periodic(), 300)
    return _figures(_walled(HM if name == "hertz-mindlin" else _tomas()), 300)


@pytest.mark.numerics
@pytest.mark.parametrize("name", list(REFERENCE))
def test_grouped_kernels_give_the_numbers_of_the_positional_ones(name):
    got = _run_case(name)
    ref = REFERENCE[name]
    assert got["rebuilds"] == ref["rebuilds"]
    for k, v in ref.items():
        assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-300), k
    if name == "periodic":
        assert got["image_shift"] != 0.0 and got["box_height"] < 8e-3   # sheared and compressed
    else:
        assert got["lid_z"] < 10.0 * R and got["lid_force"] != 0.0      # the servo moved the lid
    if name == "tomas2007":
        assert got["stored"] > 0.0    # the sampled stored energy of the Tomas rows


def _engine_arrays(sim) -> dict:
    """What each field of the groups must be: the engine's own arrays, named here one by one."""
    st, cl = sim.state, sim.contacts
    return {
        "particles": dict(x=st.x, v=st.v, omega=st.omega, force=st.force, torque=st.torque,
                          radius=st.radius, mass=st.mass, inertia=st.inertia,
                          material=st.material, id=st.id, x0=sim._x0),
        "contacts": dict(istart=cl.istart, bstart=cl.bstart, i=cl.i, j=cl.j, img=cl.img,
                         hist=cl.hist, live=cl.live, fo=cl.fo, jstart=cl.jstart, jlist=cl.jlist,
                         wall_c=cl.wall_c, jsum=cl.jsum),
        "walls": dict(point=sim._wp, normal=sim._wn, velocity=sim._wv, force=sim._wf,
                      material=sim._wmat, disp=sim._wdisp, servo=sim._servo),
        "frame": dict(pbc=sim._pbc, box_servo=sim._box_servo),
        "tables": dict(model_id=sim.model.model_id, ptab=sim._ptab, geo=sim._geo, cut=sim._cut,
                       scratch=sim._sc_p),
    }


def test_groups_hold_the_engine_arrays_themselves():
    from adhesio.dem.engine import groups

    sim = _walled(HM)
    sim.run(20)
    g = groups.of(sim)
    want = _engine_arrays(sim)
    assert set(g._fields) == set(want)
    for gname, fields in want.items():
        group = getattr(g, gname)
        assert set(group._fields) - {"n_rows", "n_wall"} == set(fields), gname
        for fname, a in fields.items():
            assert getattr(group, fname) is a, f"{gname}.{fname}"
    assert g.contacts.n_rows == sim.contacts.n_active > 0
    assert g.contacts.n_wall == sim.contacts.n_wall > 0
    # a kernel writes through the group into the simulation
    from adhesio.dem.engine.integrate import wall_update

    sim._wf[...] = 0.0
    wall_update(g.contacts, g.walls, 0.0, np.zeros_like(sim.tally))
    assert np.any(sim._wf != 0.0)


def test_a_group_made_before_the_list_changes_is_stale_and_the_engine_makes_new_ones():
    from adhesio.dem.engine import groups

    sim = _walled(HM)
    sim.run(20)
    g = groups.of(sim)
    assert groups.stale(g, sim) == []
    sim.contacts.reserve(2 * sim.contacts.capacity)        # grow: every row array is new
    assert set(groups.stale(g, sim)) == {f"contacts.{k}" for k in
                                         ("i", "j", "img", "hist", "live", "fo", "jlist", "wall_c")}
    g = groups.of(sim)
    assert groups.stale(g, sim) == []
    sim.rebuild()                                          # swap: the spare buffer is current
    assert {"contacts.i", "contacts.hist", "contacts.live"} <= set(groups.stale(g, sim))
    assert groups.stale(groups.of(sim), sim) == []


class _Grow:
    """An operation that grows the contact list (new arrays) every ``trigger`` steps."""
    trigger = 25

    def __call__(self, sim):
        sim.contacts.reserve(sim.contacts.capacity + 64)


def test_a_run_whose_list_grows_between_chunks_is_the_same_run_bit_for_bit():
    """The engine makes its groups again before every chunk and after every rebuild: a list
    that reallocates between chunks changes no bit (kernels given stale groups would write
    into the old arrays)."""
    a = _walled(HM, capacity=0)
    b = _walled(HM, capacity=20000)
    a.run(200, operations=[_Grow()])
    b.run(200)
    assert a.contacts.grows >= 8 and b.contacts.grows == 0
    assert a.rebuilds == b.rebuilds >= 2
    for k in ("x", "v", "omega", "force", "torque"):
        np.testing.assert_array_equal(getattr(a.state, k), getattr(b.state, k))
    np.testing.assert_array_equal(a.tally, b.tally)
    np.testing.assert_array_equal(a._wp, b._wp)


def test_the_kernel_modules_import_the_groups_so_editing_them_drops_the_cached_kernels():
    """A cached kernel reads a group's fields by position: groups.py must count among the
    sources of the engine's numba cache (adhesio.dem._cache)."""
    from pathlib import Path

    import adhesio.dem as dem
    from adhesio.dem._cache import _compiled_sources

    here = Path(dem.__file__).resolve().parent
    assert here / "engine" / "groups.py" in _compiled_sources(here)


def test_the_contact_pass_refuses_groups_that_do_not_belong_together():
    """A group mixed from two generations of the contact list (or from another simulation)
    would make the pass read rows its arrays do not have: it raises instead, and a matching
    set of groups from the same simulation runs."""
    from adhesio.dem.engine import groups
    from adhesio.dem.engine.forces import contact_forces

    sim = _walled(HM)
    sim.run(20)
    g = groups.of(sim)
    tally = np.zeros_like(sim.tally)
    contact_forces(g.particles, g.contacts, g.walls, g.frame, g.tables, 0.0, tally, True)
    nh = g.contacts.hist.shape[1]
    short = g.contacts._replace(hist=np.zeros((1, nh)))
    with pytest.raises(ValueError, match="stale groups"):
        contact_forces(g.particles, short, g.walls, g.frame, g.tables, 0.0, tally, True)
    few = g.contacts._replace(istart=g.contacts.istart[:-1].copy())
    with pytest.raises(ValueError, match="stale groups"):
        contact_forces(g.particles, few, g.walls, g.frame, g.tables, 0.0, tally, True)
