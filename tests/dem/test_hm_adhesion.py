"""Hertz-Mindlin with constant (DMT-type) adhesion: pull-off force F_0 = 2 pi w R*, continuity at
contact and at the range, friction limits on F_N + F_0, stick/bounce, energy closure, mixing."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.contact.peers.hertz_mindlin import (HM_ADH, HM_NHIST, HM_NOUT, HM_RANGE,
                                                 hm_contact_array, hm_parameters)
from adhesio.dem import ContactModel, HertzMindlin, ParticleState, PlaneWall, Simulation
from adhesio.dem.sim.models import DEFAULT_ADHESION_RANGE
from adhesio.errors import ParameterError

R, RHO, E, NU = 1e-4, 2500.0, 1e8, 0.3
W, H0 = 0.05, 5e-8  # work of adhesion [J/m^2]; a tail range resolved by the time step [m]


def adhesive(**kw):
    return HertzMindlin(**{"E": E, "nu": NU, "mu": 0.3, "adhesion_work": W, "adhesion_range": H0, **kw})


DT = 1e-7  # a quarter of the recommended step: ~80 steps per impact at 1 m/s


def pair(gap, v_rel=0.0, law=None):
    """Two spheres on the x axis, surfaces ``gap`` apart (< 0: overlap), closing at ``v_rel``."""
    st = ParticleState.spheres([[0, 0, 0], [2 * R + gap, 0, 0]], R, RHO,
                               v=[[0.5 * v_rel, 0, 0], [-0.5 * v_rel, 0, 0]])
    return Simulation(st, ContactModel([law or adhesive(restitution=1.0)]), gravity=(0, 0, 0),
                      energy_every=1, dt=DT)


def kernel(p, delta, r_eff=0.5 * R, s=(0.0, 0.0, 0.0), vt=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), dt=1.0):
    """One kernel call on a fresh row whose shear spring holds ``s``; returns (out, row)."""
    row = np.zeros(HM_NHIST)
    row[3:6] = s
    out = np.zeros(HM_NOUT)
    hm_contact_array(p, row, delta, r_eff, 1e-8, np.array([1.0, 0, 0]), 0.0, np.array(vt),
                     np.array(w), dt, out)
    return out, row


def test_parameters_and_the_neighbour_range():
    law = adhesive()
    cm = ContactModel([law])
    assert cm.params[0, 0, HM_ADH] == pytest.approx(2 * math.pi * W, rel=1e-15)
    assert cm.params[0, 0, HM_RANGE] == H0
    assert cm.max_cutoff == H0  # the neighbour search reaches the tail
    assert law.pull_off_force(0.5 * R) == pytest.approx(2 * math.pi * W * 0.5 * R)
    assert HertzMindlin(E=E, nu=NU, mu=0.3, adhesion_work=W).range == DEFAULT_ADHESION_RANGE
    # without adhesion nothing reaches beyond contact, whatever the range
    plain = ContactModel([HertzMindlin(E=E, nu=NU, mu=0.3, adhesion_range=1e-6)])
    assert plain.max_cutoff == 0.0 and plain.params[0, 0, HM_ADH] == 0.0


@pytest.mark.parametrize("wall", [False, True])
def test_pull_off_force_is_f0(wall):
    """Separating quasi-statically (positions set by hand, v = 0) from adhesive equilibrium: the
    largest tension is 2 pi w R* (pair R* = R/2, sphere-wall R* = R), reached at h = 0."""
    law = adhesive()
    r_eff = R if wall else 0.5 * R
    f0 = 2 * math.pi * W * r_eff
    if wall:
        st = ParticleState.spheres([[0, 0, R]], R, RHO)
        sim = Simulation(st, ContactModel([law]), walls=[PlaneWall((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0))
    else:
        sim = pair(0.0, law=law)
    st, cl = sim.state, sim.contacts
    e_eff = E / (2 * (1 - NU ** 2))  # like materials, also for the wall
    d_eq = (3 * f0 / (4 * e_eff * math.sqrt(r_eff))) ** (2 / 3)  # Hertz force = F_0

    def force(h):
        ax, k = (2, 0) if wall else (0, int(np.flatnonzero(st.id == 1)[0]))
        st.x[k, ax] = (R - h) if wall else (2 * R - h)
        sim.compute_forces()
        live = [c for c in range(cl.n_active) if cl.live[c]]
        return cl.hist[live[0], H.N_F] if live else 0.0

    assert force(d_eq) == pytest.approx(0.0, abs=1e-9 * f0)  # the unloaded equilibrium
    hs = np.linspace(2 * d_eq, -1.5 * H0, 2001)
    f = np.array([force(h) for h in hs])
    k = int(np.argmin(f))
    fine = np.linspace(hs[k - 1], hs[k + 1], 2001)  # refine around the weakest point
    ff = np.array([force(h) for h in fine])
    m = int(np.argmin(ff))
    assert -ff[m] == pytest.approx(f0, rel=1e-6)
    assert abs(fine[m]) < 1e-5 * H0
    assert f[hs < -H0].max() == 0.0 and f[hs < -H0].min() == 0.0  # beyond the range: nothing
    assert force(-1.01 * H0) == 0.0 and sum(cl.live[:cl.n_active]) == 0  # the row is reset
    assert np.all(cl.hist[:cl.n_active] == 0.0)


def test_continuity_at_contact_and_at_the_range():
    p = hm_parameters(E, NU, E, NU, 0.3, 1.0, 0.0, W, H0)
    f0 = 2 * math.pi * W * 0.5 * R
    eps = 1e-16
    for a, b in ((eps, -eps), (-H0 + eps, -H0 - eps)):
        fa, fb = kernel(p, a)[0][0], (kernel(p, b)[0][0] if b > -H0 else 0.0)
        assert abs(fa - fb) < 1e-6 * f0
    out, row = kernel(p, 0.0)
    assert out[0] == -f0 and row[H.N_BR] == H.APPROACH
    # the stored energy is continuous too, and zero at the range
    assert kernel(p, eps)[0][11] == pytest.approx(kernel(p, -eps)[0][11], rel=1e-6, abs=0)
    assert kernel(p, -H0 + eps)[0][11] == pytest.approx(0.0, abs=1e-12 * f0 * H0)
    # beyond the range, or apart without adhesion: nothing, and the row is fresh again
    plain = hm_parameters(E, NU, E, NU, 0.3, 1.0)
    for q, d in ((p, -H0), (p, -2 * H0), (plain, -1e-9), (plain, 0.0)):
        out, row = kernel(q, d, s=(1e-7, 0, 0))
        assert np.all(out == 0.0) and np.all(row == 0.0)
    # apart, there is no contact area: no shear force, and the shear spring is dropped
    out, row = kernel(p, -0.5 * H0, s=(1e-7, 0, 0), vt=(0, 1e-3, 0), w=(0, 0, 5.0))
    assert np.all(out[1:8] == 0.0) and np.all(row[3:6] == 0.0)
    assert out[0] == pytest.approx(-0.5 * f0)


def test_friction_and_rolling_limits_use_the_adhesion_augmented_load():
    mu, mur, r_eff, delta = 0.3, 0.1, 0.5 * R, 1e-8
    p = hm_parameters(E, NU, E, NU, mu, 1.0, mur, W, H0)
    f0 = 2 * math.pi * W * r_eff
    out, _ = kernel(p, delta, s=(0, 1e-3, 0), w=(0, 0, 1.0))  # far beyond the Coulomb limit
    fe = 4 / 3 * E / (2 * (1 - NU ** 2)) * math.sqrt(r_eff) * delta ** 1.5
    assert out[0] == pytest.approx(fe - f0, rel=1e-12)
    assert out[0] < 0  # in tension, yet it holds friction: mu (F_N + F_0) = mu F_e
    assert np.linalg.norm(out[1:4]) == pytest.approx(mu * (out[0] + f0), rel=1e-12)
    assert np.linalg.norm(out[4:7]) == pytest.approx(mur * r_eff * (out[0] + f0), rel=1e-12)


def test_zero_adhesion_is_the_plain_law_bitwise():
    """w = 0: the range does not matter and the collision is the one without adhesion."""
    runs = []
    for law in (HertzMindlin(E=E, nu=NU, mu=0.3, restitution=0.5),
                HertzMindlin(E=E, nu=NU, mu=0.3, restitution=0.5, adhesion_work=0.0, adhesion_range=1e-5)):
        st = ParticleState.spheres([[0, 0, 0], [2 * R + 1e-7, 1e-5, 0]], R, RHO,
                                   v=[[0.05, 0, 0], [-0.05, 0.01, 0]])
        sim = Simulation(st, ContactModel([law]), gravity=(0, 0, 0), energy_every=10)
        runs.append(sim.run(300))
    a, b = runs
    for k in ("x", "v", "omega"):
        np.testing.assert_array_equal(getattr(a.state, k), getattr(b.state, k))
    assert a.energy["elastic"] == b.energy["elastic"]
    assert a.dt == b.dt  # the time step does not see the adhesion either


def test_time_step_estimate_ignores_adhesion():
    st = ParticleState.spheres([[0, 0, 0], [3 * R, 0, 0]], R, RHO)
    a = Simulation(st.copy(), ContactModel([adhesive()]), gravity=(0, 0, 0)).timestep
    b = Simulation(st.copy(), ContactModel([HertzMindlin(E=E, nu=NU, mu=0.3)]), gravity=(0, 0, 0)).timestep
    assert a == b


def _separation(sim):
    x = sim.state.by_id("x")
    return float(x[1, 0] - x[0, 0] - 2 * R)


def test_slow_approach_sticks_fast_one_bounces_and_energy_closes():
    """e = 0.5: a slow pair is captured by the adhesion and ends at rest at the unloaded Hertz
    equilibrium; a fast one rebounds.  The energy series (adhesion potential in the stored
    energy, damping in the dissipation) closes in both."""
    f0 = 2 * math.pi * W * 0.5 * R
    slow = pair(2 * H0, v_rel=2e-3, law=adhesive(restitution=0.5)).run(24000)
    d_eq = (3 * f0 / (4 * E / (2 * (1 - NU ** 2)) * math.sqrt(0.5 * R))) ** (2 / 3)
    assert _separation(slow) == pytest.approx(-d_eq, rel=1e-3)  # stuck, at rest
    assert slow.energy["kinetic"][-1] < 1e-6 * slow.energy["kinetic"][0]
    fast = pair(2 * H0, v_rel=1.0, law=adhesive(restitution=0.5)).run(1600)
    assert _separation(fast) > H0  # bounced off, out of range
    v = fast.state.by_id("v")[:, 0]
    assert v[1] - v[0] > 0.3
    for sim in (slow, fast):
        e = sim.energy
        scale = e["kinetic"][0] + abs(min(e["elastic"]))  # the slow pair falls into a deep well
        # the engine's damping tally is first order in dt (measured: 1.3 % for the fast pair,
        # as without adhesion); without the adhesion potential the slow pair would be ~100 % off
        assert max(abs(x) for x in e["balance_error"]) < 0.02 * scale
        assert e["dissipated_damping"][-1] > 0.5 * scale


def test_elastic_adhesive_collision_conserves_energy():
    """e = 1: adhesion is conservative -- the pair rebounds with its impact speed, and the energy
    balance closes although the adhesion potential is a quarter of the impact energy."""
    sim = pair(2 * H0, v_rel=0.1, law=adhesive(restitution=1.0, mu=0.0))
    sim.run(2400)
    e = sim.energy
    ke0 = e["kinetic"][0]
    assert min(e["elastic"]) < 0.0  # the adhesion potential is stored (negative near contact)
    # the adhesion's work at the deepest overlap, F_0 (d_max + h_0/2), is ~ a quarter of ke0
    f0 = 2 * math.pi * W * 0.5 * R
    d_hertz = (15 * 0.5 * sim.state.mass[0] * 0.1 ** 2 / (16 * E / (2 * (1 - NU ** 2)) * math.sqrt(0.5 * R))) ** 0.4
    assert f0 * (d_hertz + 0.5 * H0) > 0.2 * ke0
    assert max(abs(x) for x in e["balance_error"]) < 1e-3 * ke0
    assert e["kinetic"][-1] == pytest.approx(ke0, rel=1e-4) and e["elastic"][-1] == 0.0


def test_unlike_materials_mix_by_geometric_mean():
    a = HertzMindlin(E=E, nu=NU, mu=0.3, adhesion_work=0.04, adhesion_range=2e-9)
    b = HertzMindlin(E=2 * E, nu=NU, mu=0.5, adhesion_work=0.01, adhesion_range=4e-9)
    c = HertzMindlin(E=E, nu=NU, mu=0.3)  # not adhesive
    cm = ContactModel([a, b, c])
    assert cm.params[0, 1, HM_ADH] == pytest.approx(2 * math.pi * 0.02, rel=1e-15)  # sqrt(0.04 0.01)
    assert cm.params[1, 0, HM_ADH] == cm.params[0, 1, HM_ADH]
    assert cm.cutoff[0, 1] == pytest.approx(3e-9, rel=1e-15) and cm.cutoff[0, 0] == 2e-9
    assert cm.params[0, 2, HM_ADH] == 0.0 and cm.cutoff[0, 2] == 0.0  # one side inert: inert
    assert cm.max_cutoff == 4e-9
    # an explicit pair law overrides the rule
    cm2 = ContactModel([a, b], pairs={(0, 1): HertzMindlin(E=E, nu=NU, mu=0.3, adhesion_work=0.07,
                                                            adhesion_range=1e-9)})
    assert cm2.params[1, 0, HM_ADH] == pytest.approx(2 * math.pi * 0.07) and cm2.cutoff[1, 0] == 1e-9


@pytest.mark.parametrize("kw,name", [
    ({"adhesion_work": -0.1}, "adhesion_work"), ({"adhesion_work": float("nan")}, "adhesion_work"),
    ({"adhesion_work": "0.1"}, "adhesion_work"), ({"adhesion_work": 0.1, "adhesion_range": 0.0}, "adhesion_range"),
    ({"adhesion_range": -1e-9}, "adhesion_range"), ({"adhesion_range": float("inf")}, "adhesion_range"),
])
def test_bad_adhesion_input_is_refused(kw, name):
    with pytest.raises(ParameterError, match=name) as exc:
        HertzMindlin(E=E, nu=NU, mu=0.3, **kw)
    assert exc.value.name == name


def test_adhesive_restart_is_bitwise(tmp_path):
    """A checkpoint taken while the pair sits in the adhesive tail continues bitwise."""
    from adhesio.dem import io

    def build():
        return pair(2 * H0, v_rel=2e-3, law=adhesive(restitution=0.5))

    ref = build().run(300)
    assert any(ref.contacts.hist[c, H.N_BR] == H.APPROACH and ref.contacts.live[c]
               for c in range(ref.contacts.n_active))  # in the tail now
    io.save_checkpoint(tmp_path / "c.h5", ref)
    ref.run(2000)
    sim = build()
    io.restore_checkpoint(sim, tmp_path / "c.h5")
    sim.run(2000)
    for k in ("x", "v", "omega", "force"):
        np.testing.assert_array_equal(getattr(sim.state, k), getattr(ref.state, k))
    assert sim.energy["balance_error"][-1] == ref.energy["balance_error"][-1]
