"""Outputs, checkpoints and operations, on a small fake simulation (fast, engine-independent).

The fake has what the engine exposes (state arrays, a contact list with history, walls with a
servo state, an RNG, an energy dict), each declaring its checkpoint schema as the engine's
components do (adhesio.dem.sim.schema), and a deterministic step that uses all of it, so a restore
that forgets any of it changes the continued trajectory.  The same restart test on the real
engine is in test_io_engine.py.
"""
from __future__ import annotations

import csv
import os
import xml.etree.ElementTree as ET
from io import StringIO

import h5py
import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.dem import io
from adhesio.dem.sim.schema import Schema
from adhesio.dem.operations import (Checkpointer, EnergyLogger, Every, Guard, ProgressBar,
                                    SimulationError, TrajectoryWriter, VTKWriter, read_energy_csv)


class FakeState:
    checkpoint = Schema("state", 1, state=("x", "v", "omega", "force", "torque", "time", "step"),
                        setup=("radius", "mass", "inertia", "material"))

    def __init__(self, n, rng):
        self.x = rng.uniform(0, 1e-5, (n, 3))
        self.v = rng.normal(0, 1e-3, (n, 3))
        self.omega = np.zeros((n, 3))
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.radius = np.full(n, 1e-6)
        self.mass = np.full(n, 1e-14)
        self.inertia = 0.4 * self.mass * self.radius ** 2
        self.material = np.zeros(n, np.int32)
        self.time = 0.0
        self.step = 0


class FakeContacts:
    checkpoint = Schema("contacts", 1, state=("i", "j", "hist", "n_active"))

    def __init__(self, cap):
        self.i = np.full(cap, -1, np.int32)
        self.j = np.full(cap, -1, np.int32)
        self.hist = np.zeros((cap, H.NHIST))
        self.n_active = 0


class FakeWall:
    checkpoint = Schema("walls", 1, state=("point", "velocity", "servo_integral"), setup=("normal",))

    def __init__(self):
        self.point = np.zeros(3)
        self.normal = np.array([0.0, 0.0, 1.0])
        self.velocity = np.zeros(3)
        self.servo_integral = 0.0


class FakeSim:
    """Deterministic chaotic-ish dynamics touching every piece of state."""

    checkpoint = Schema("engine", 1, state=("rng", "x_ref", "dt", "energy"))

    class model:        # no contact laws: no history layouts to record
        @staticmethod
        def laws():
            return ()

    def checkpoint_components(self):
        return [(self.checkpoint, self), (self.state.checkpoint, self.state),
                (self.contacts.checkpoint, self.contacts), (self.walls[0].checkpoint, self.walls[0])]

    def __init__(self, n=20, seed=1):
        rng = np.random.default_rng(seed)
        self.state = FakeState(n, rng)
        self.contacts = FakeContacts(4 * n)
        self.walls = [FakeWall()]
        self.rng = np.random.default_rng(seed + 1)
        self.x_ref = self.state.x.copy()
        self.dt = 1e-6
        self.energy = {"kinetic": 0.0, "dissipated": 0.0}

    def step_once(self):
        st, cl = self.state, self.contacts
        if np.max(np.abs(st.x - self.x_ref)) > 3e-9:  # "neighbour rebuild"
            self.x_ref[...] = st.x
            n = len(st.radius)
            a, b = np.triu_indices(n, 1)
            d = np.linalg.norm(st.x[a] - st.x[b], axis=1)
            near = np.argsort(d)[:len(cl.i) // 2]
            old = {(int(p), int(q)): cl.hist[k].copy() for k, (p, q) in
                   enumerate(zip(cl.i[:cl.n_active], cl.j[:cl.n_active]))}
            cl.n_active = len(near)
            cl.i[:len(near)], cl.j[:len(near)] = a[near], b[near]
            for k in range(len(near)):
                cl.hist[k] = old.get((int(a[near[k]]), int(b[near[k]])), np.zeros(H.NHIST))
        n = cl.n_active
        i, j = cl.i[:n], cl.j[:n]
        rij = st.x[j] - st.x[i]
        cl.hist[:n, H.N_F] = 0.9 * cl.hist[:n, H.N_F] + 1e-12 * np.sin(1e6 * rij[:, 0])
        cl.hist[:n, H.N_BR] = (cl.hist[:n, H.N_F] > 0).astype(float)
        st.force[...] = 0.0
        np.add.at(st.force, i, cl.hist[:n, H.N_F, None] * rij * 1e5)
        np.add.at(st.force, j, -cl.hist[:n, H.N_F, None] * rij * 1e5)
        st.force += 1e-16 * self.rng.normal(size=st.force.shape)
        w = self.walls[0]
        w.servo_integral += 1e-3 * (np.mean(st.x[:, 2]) - w.point[2])
        w.velocity[2] = 1e-3 * w.servo_integral
        w.point += w.velocity * self.dt
        st.v += st.force / st.mass[:, None] * self.dt
        st.x += st.v * self.dt
        st.omega += 1e-3 * st.v
        st.step += 1
        st.time += self.dt
        self.energy["kinetic"] = float(0.5 * np.sum(st.mass[:, None] * st.v ** 2))
        self.energy["dissipated"] += 1e-20

    def run(self, nsteps, operations=()):
        for _ in range(nsteps):
            self.step_once()
            for op in operations:
                if self.state.step % op.trigger == 0:
                    op(self)


def _fingerprint(sim):
    cl = sim.contacts
    return [sim.state.x, sim.state.v, sim.state.omega, cl.hist[:cl.n_active], cl.i[:cl.n_active],
            cl.j[:cl.n_active], sim.walls[0].point, sim.x_ref]


# ----------------------------------------------------------------------------- checkpoints
def test_restart_continues_bitwise_like_uninterrupted_run(tmp_path):
    ref = FakeSim()
    ref.run(60)
    a = FakeSim()
    a.run(25)
    path = io.save_checkpoint(tmp_path / "cp.h5", a, {"stage": 1})
    b = FakeSim()  # fresh set-up of the same "scenario"
    meta = io.restore_checkpoint(b, path)
    assert meta == {"stage": 1}
    assert b.state.step == 25 and b.state.time == a.state.time
    b.run(35)
    for r, x in zip(_fingerprint(ref), _fingerprint(b)):
        np.testing.assert_array_equal(r, x)  # bitwise
    assert ref.state.time == b.state.time
    assert ref.energy == b.energy


def test_restore_that_forgets_the_rng_diverges(tmp_path):
    # the test above can fail: drop one piece of state and the runs differ
    ref = FakeSim()
    ref.run(40)
    a = FakeSim()
    a.run(20)
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    b = FakeSim()
    rng_state = b.rng.bit_generator.state
    io.restore_checkpoint(b, path)
    b.rng.bit_generator.state = rng_state
    b.run(20)
    assert not np.array_equal(ref.state.x, b.state.x)


def test_restore_keeps_array_identity(tmp_path):
    a = FakeSim()
    a.run(5)
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    b = FakeSim()
    x_obj = b.state.x
    io.restore_checkpoint(b, path)
    assert b.state.x is x_obj
    np.testing.assert_array_equal(b.state.x, a.state.x)


def test_checkpoint_is_atomic_and_leaves_no_temp_file(tmp_path, monkeypatch):
    a = FakeSim()
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    before = path.read_bytes()
    a.run(3)

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(io.atomic.os, "replace", boom)
    with pytest.raises(OSError):
        io.save_checkpoint(tmp_path / "cp.h5", a)
    assert path.read_bytes() == before  # the old checkpoint survives a failed write
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cp.h5"]


def test_checkpoint_fsyncs_before_replace(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(io.atomic.os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd)))
    monkeypatch.setattr(io.atomic.os, "replace", lambda a, b: (calls.append("replace"), real_replace(a, b)))
    io.save_checkpoint(tmp_path / "cp.h5", FakeSim())
    assert calls.index("fsync") < calls.index("replace")


def test_bad_checkpoint_is_a_parameter_error(tmp_path):
    from adhesio.errors import ParameterError

    p = tmp_path / "x.h5"
    p.write_bytes(b"not hdf5")
    with pytest.raises(ParameterError, match="checkpoint"):
        io.read_checkpoint(p)
    with h5py.File(tmp_path / "y.h5", "w") as f:
        f.attrs["format"] = "other"
    with pytest.raises(ParameterError, match="format"):
        io.read_checkpoint(tmp_path / "y.h5")


def test_checkpoint_of_another_engine_layout_is_refused(tmp_path):
    from adhesio.errors import ParameterError

    a = FakeSim()
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    b = FakeSim()
    b.extra_state = np.zeros(3)     # a field the file does not hold
    b.checkpoint = Schema("engine", 1, state=FakeSim.checkpoint.state + ("extra_state",))
    x0 = b.state.x.copy()
    with pytest.raises(ParameterError, match="extra_state"):
        io.restore_checkpoint(b, path)
    np.testing.assert_array_equal(b.state.x, x0)    # refused before anything changed
    c = FakeSim()
    c.walls[0].normal = np.array([0.0, 1.0, 0.0])   # another set-up
    with pytest.raises(ParameterError, match="walls.normal differs"):
        io.restore_checkpoint(c, path)


def test_older_component_version_is_migrated(tmp_path):
    a = FakeSim()
    a.run(5)
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    calls = []

    class NewWall(FakeWall):
        # version 2 renamed servo_integral to integral
        checkpoint = Schema("walls", 2, state=("point", "velocity", "integral"), setup=("normal",))

        @classmethod
        def migrate_checkpoint(cls, fields, version):
            calls.append(version)
            fields = dict(fields)
            fields["integral"] = fields.pop("servo_integral")
            return fields

    b = FakeSim()
    b.walls = [NewWall()]
    io.restore_checkpoint(b, path)
    assert calls == [1] and b.walls[0].integral == a.walls[0].servo_integral


# ----------------------------------------------------------------------------- VTK
_VTK_TYPES = {"Float64": "<f8", "Float32": "<f4", "Int32": "<i4", "Int64": "<i8", "UInt8": "u1"}


def read_vtu(path):
    """(arrays by name, root element) of a raw-appended .vtu: a minimal reader, so the test
    checks the values a VTK reader would see, not just the header."""
    raw = open(path, "rb").read()
    start = raw.index(b'<AppendedData encoding="raw">')
    data0 = raw.index(b"_", start) + 1
    root = ET.fromstring(raw[:start] + b"</VTKFile>")
    assert root.get("header_type") == "UInt64"
    out = {}
    for e in root.iter("DataArray"):
        off = data0 + int(e.get("offset"))
        nbytes = int(np.frombuffer(raw[off:off + 8], "<u8")[0])
        a = np.frombuffer(raw[off + 8:off + 8 + nbytes], _VTK_TYPES[e.get("type")])
        nc = int(e.get("NumberOfComponents", "1"))
        out[e.get("Name")] = a.reshape(-1, nc) if nc > 1 else a
    return out, root


def test_vtk_particles_and_contacts(tmp_path):
    sim = FakeSim(n=12)
    sim.run(5)
    w = VTKWriter(tmp_path / "vtk", every=1, contacts=True)
    w(sim)
    arr, root = read_vtu(w.files[0])
    assert root.get("type") == "UnstructuredGrid"
    assert int(next(root.iter("Piece")).get("NumberOfPoints")) == 12
    np.testing.assert_array_equal(arr["points"], sim.state.x)
    np.testing.assert_array_equal(arr["velocity"], sim.state.v)
    np.testing.assert_array_equal(arr["force"], sim.state.force)
    np.testing.assert_array_equal(arr["radius"], sim.state.radius)
    i, j, fn, br, ov = io.contact_view(sim)
    np.testing.assert_array_equal(arr["coordination"], io.coordination(12, i, j))
    carr, croot = read_vtu(w.files[1])
    assert len(i) > 0
    assert int(next(croot.iter("Piece")).get("NumberOfCells")) == len(i)
    np.testing.assert_array_equal(carr["normal_force"], fn)
    np.testing.assert_array_equal(carr["branch"], br)
    np.testing.assert_array_equal(carr["points"][0::2], sim.state.x[i])  # line k: centre i -> j
    np.testing.assert_array_equal(carr["points"][1::2], sim.state.x[j])
    pvd = ET.parse(tmp_path / "vtk" / "particles.pvd").getroot()
    assert [d.get("file") for d in pvd.iter("DataSet")] == [os.path.basename(w.files[0])]


def test_coordination_counts_both_ends():
    c = io.coordination(4, np.array([0, 0, 1]), np.array([1, 2, 2]))
    np.testing.assert_array_equal(c, [2, 2, 2, 0])


# ----------------------------------------------------------------------------- trajectories, energy
def test_trajectory_frames_and_resume_truncation(tmp_path):
    sim = FakeSim(n=5)
    tw = TrajectoryWriter(tmp_path / "traj.h5", every=2)
    sim.run(6, [tw])
    tw.close()
    t = io.read_trajectory(tmp_path / "traj.h5")
    assert t["x"].shape == (3, 5, 3)
    np.testing.assert_array_equal(t["step"], [2, 4, 6])
    np.testing.assert_array_equal(t["x"][-1], sim.state.x)
    # resume from step 4: frames >= 4 are written again, not duplicated
    sim.state.step = 3
    tw2 = TrajectoryWriter(tmp_path / "traj.h5", every=2)
    sim.run(3, [tw2])
    tw2.close()
    np.testing.assert_array_equal(io.read_trajectory(tmp_path / "traj.h5")["step"], [2, 4, 6])


def test_energy_logger_csv_and_resume(tmp_path):
    sim = FakeSim()
    log = EnergyLogger(tmp_path / "energy.csv", every=5)
    sim.run(20, [log])
    log.close()
    e = read_energy_csv(tmp_path / "energy.csv")
    np.testing.assert_array_equal(e["step"], [5, 10, 15, 20])
    assert e["kinetic"][-1] == sim.energy["kinetic"]  # repr round-trips floats exactly
    sim.state.step = 10
    log2 = EnergyLogger(tmp_path / "energy.csv", every=5)
    sim.run(10, [log2])
    log2.close()
    with open(tmp_path / "energy.csv") as fh:
        steps = [int(r[0]) for r in list(csv.reader(fh))[1:]]
    assert steps == [5, 10, 15, 20]


def test_checkpointer_keeps_newest(tmp_path):
    sim = FakeSim()
    cp = Checkpointer(tmp_path, every=2, keep=2, meta=lambda s: {"step": int(s.state.step)})
    sim.run(8, [cp])
    names = sorted(p.name for p in tmp_path.glob("checkpoint_*.h5"))
    assert names == ["checkpoint_000000000006.h5", "checkpoint_000000000008.h5"]
    assert io.read_checkpoint(io.latest_checkpoint(tmp_path))[1] == {"step": 8}


def test_progress_bar_counts_steps():
    sim = FakeSim()
    out = StringIO()
    pb = ProgressBar(30, every=10, file=out)
    sim.run(30, [pb])
    assert pb.bar.n == 30
    pb.close()
    text = out.getvalue()
    assert "30/30" in text and "step/s" in text and "t=3e-05 s" in text


def test_every_trigger():
    t = Every(5)
    assert 10 % t == 0 and t(10) and not t(11)
    with pytest.raises(ValueError):
        Every(0)


# ----------------------------------------------------------------------------- guard
def test_guard_stops_on_nan_with_checkpoint_and_names_particles(tmp_path):
    sim = FakeSim()
    sim.run(30)
    sim.state.v[7, 1] = np.nan
    cp = Checkpointer(tmp_path, every=1000)
    with pytest.raises(SimulationError) as exc:
        Guard(every=1, checkpointer=cp)(sim)
    msg = str(exc.value)
    assert "non-finite" in msg and ": 7;" in msg and "failure_" in msg
    assert exc.value.particles == [7]
    assert os.path.exists(exc.value.checkpoint)
    i, j, *_ = io.contact_view(sim)
    assert all(7 in p for p in exc.value.contacts)


def test_guard_stops_runaway_and_passes_quiet_state():
    sim = FakeSim()
    Guard(every=1)(sim)  # quiet: no exception
    sim.state.v[3] = [0.0, 0.0, 10.0]  # 10 m/s * 1 us = 10 um per step >> radius
    with pytest.raises(SimulationError, match="runaway.*: 3;"):
        Guard(every=1)(sim)


def test_contact_across_periodic_boundary_is_drawn_to_the_nearest_image(tmp_path):
    st = FakeState(2, np.random.default_rng(0))
    st.x[:] = [[0.5e-6, 5e-6, 5e-6], [9.7e-6, 5e-6, 5e-6]]  # neighbours through x = 0 = 10 um
    f = io.write_contacts_vtk(tmp_path / "c", st, np.array([0]), np.array([1]), np.array([1e-9]),
                              np.array([1], np.int32), None, box_length=np.array([1e-5, 0.0, 0.0]))
    pts = read_vtu(f)[0]["points"]
    np.testing.assert_allclose(pts[1], [-0.3e-6, 5e-6, 5e-6], atol=1e-18)
    np.testing.assert_array_equal(pts[0], st.x[0])


def test_vtk_draws_a_contact_to_its_sheared_lees_edwards_image(tmp_path):
    from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation
    from adhesio.dem.operations import VTKWriter

    # A near the top of a periodic box; B near the bottom, touching A through the images
    # above the box, which are shifted by 2.9 mm along x
    x = np.array([[4.0e-3, 4e-3, 7.45e-3], [1.4e-3, 4e-3, 0.40e-3]])
    sim = Simulation(ParticleState.spheres(x, 0.5e-3, 2500.0),
                     ContactModel([HertzMindlin(E=1e7, nu=0.3, mu=0.5, restitution=0.5)]),
                     box=(np.zeros(3), np.full(3, 8e-3)), periodic=(True, True, True),
                     shear_rate=20.0, dt=2e-6, gravity=(0, 0, 0), energy_every=0)
    sim._pbc[3] = sim._pbc[5] = 2.9e-3
    sim.run(5)
    d = sim.contact_arrays()
    assert len(d["i"]) == 1
    w = VTKWriter(tmp_path / "vtk", every=1, contacts=True)
    w(sim)
    pts = read_vtu(next(p for p in w.files if "contacts_" in p))[0]["points"]
    i, j = d["i"][0], d["j"][0]
    np.testing.assert_allclose(pts[1], sim.state.x[i] + d["branch_vector"][0], rtol=0, atol=1e-15)
    assert abs(pts[1][0] - sim.state.x[i][0]) < 1e-3 < abs(pts[1][0] - sim.state.x[j][0])
