"""The engine's arrays in named groups: the arguments of the compiled passes.

The kernels of :mod:`~adhesio.dem.engine.forces`, :mod:`~adhesio.dem.engine.integrate`,
:mod:`~adhesio.dem.engine.neighbors` and :mod:`~adhesio.dem.engine.stress` take a few groups instead of
long positional lists::

    advance(nsteps, resume, dt, gravity, half_skin, P, C, W, F, T, tally, direct)
    contact_forces(P, C, W, F, T, dt, tally, direct)

Each group is a :class:`typing.NamedTuple` of numpy arrays (numba types it as a named tuple:
one compiled signature per combination of dtypes, as with separate arguments).  A group holds
the very arrays the :class:`~adhesio.dem.sim.simulation.Simulation` owns, not copies: a kernel that
writes ``P.v`` writes ``sim.state.v``.  Inside a kernel the fields are unpacked once at the top
(``x = P.x``), so the loops are the same code as with separate arguments.

A group is a snapshot of *which* arrays the simulation holds.  The contact list replaces its
arrays at every rebuild (double buffer) and when it grows, and a checkpoint load may replace
any array; so :func:`of` builds the groups afresh from the simulation (a few microseconds)
and every call site calls it right before its kernel call, never keeping groups across a
rebuild.  :func:`stale` names the fields of groups that no longer hold the simulation's
arrays (for code that keeps groups, e.g. tests and benchmarks).

Units are SI.  "N" is the number of particles, "R" the contact list's capacity in rows
(``ContactList.capacity``), "M" the number of materials, "K" the number of walls.

The field order is part of the compiled code (a cached kernel reads a field by position): the
kernel modules import this module, so that editing it drops their cached machine code
(:mod:`adhesio.dem._cache`).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Particles(NamedTuple):
    """The particles (rows in the engine's current order, :mod:`~adhesio.dem.sim.state`).

    ======== ========= ======= ========= ===============================================
    field    shape     dtype   units     written by
    ======== ========= ======= ========= ===============================================
    x        (N, 3)    float64 m         the drift (integrate), the rebuild (wrap, sort)
    v        (N, 3)    float64 m/s       the kicks (integrate), the rebuild (images)
    omega    (N, 3)    float64 rad/s     the kicks (integrate)
    force    (N, 3)    float64 N         the contact pass (i-side sums), the gather
    torque   (N, 3)    float64 N m       the contact pass (i-side sums), the gather
    radius   (N,)      float64 m         input (the sort permutes it)
    mass     (N,)      float64 kg        input (the sort permutes it)
    inertia  (N,)      float64 kg m^2    input (the sort permutes it)
    material (N,)      int32   --        input: row of the model's material tables
    id       (N,)      int64   --        input: the permanent label (pairs go low to high)
    x0       (N, 3)    float64 m         the rebuild: positions at the last neighbour build
    ======== ========= ======= ========= ===============================================

    ``x0`` is ``Simulation._x0``; the others are ``Simulation.state``'s arrays of that name.
    """
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    material: np.ndarray
    id: np.ndarray
    x0: np.ndarray


class Contacts(NamedTuple):
    """The contact list (:class:`~adhesio.dem.sim.contacts.ContactList`, layout in its docstring).

    ======== ========= ======= ========= ===============================================
    field    shape     dtype   units     written by
    ======== ========= ======= ========= ===============================================
    istart   (N+1,)    int32   --        the rebuild: near rows of particle a
    bstart   (N+1,)    int32   --        the rebuild: far rows of particle a
    i        (R,)      int32   --        the rebuild (neighbors.fill_candidates)
    j        (R,)      int32   --        the rebuild; -1 - k for wall k
    img      (R, 3)    int8    --        the rebuild: periodic image of j
    hist     (R, H)    float64 law's     the contact pass (the laws); carried by the rebuild
    live     (R,)      uint8   --        the contact pass: 1 while the row interacts
    fo       (R, 6)    float64 N, N m    the contact pass: force and torque on j (or wall)
    jstart   (N+1,)    int32   --        the rebuild (neighbors.index_j): rows by j
    jlist    (R,)      int32   --        the rebuild (neighbors.index_j)
    wall_c   (R,)      int32   --        the rebuild (neighbors.index_j): the wall rows
    jsum     (N, 6)    float64 N, N m    the one-thread contact pass; cleared by the gather
    n_rows   int       --      --        ``ContactList.n_active``: rows in use
    n_wall   int       --      --        ``ContactList.n_wall``: entries of wall_c in use
    ======== ========= ======= ========= ===============================================

    ``n_rows`` and ``n_wall`` are plain integers, fixed when the group is made.  They change at
    a rebuild (which also replaces the row arrays: double buffer) and at a checkpoint load: make
    the groups anew with :func:`of` after either.
    """
    istart: np.ndarray
    bstart: np.ndarray
    i: np.ndarray
    j: np.ndarray
    img: np.ndarray
    hist: np.ndarray
    live: np.ndarray
    fo: np.ndarray
    jstart: np.ndarray
    jlist: np.ndarray
    wall_c: np.ndarray
    jsum: np.ndarray
    n_rows: int
    n_wall: int


class Walls(NamedTuple):
    """The plane walls (:mod:`~adhesio.dem.sim.walls`); ``PlaneWall.point``, ``.velocity``,
    ``.force`` are views of rows of these arrays.

    ======== ========= ======= ========= ===============================================
    field    shape     dtype   units     written by
    ======== ========= ======= ========= ===============================================
    point    (K, 3)    float64 m         integrate (the wall moves by velocity dt)
    normal   (K, 3)    float64 --        input: unit normal towards the particles
    velocity (K, 3)    float64 m/s       the user (set_wall_velocity), the servo update
    force    (K, 3)    float64 N         integrate.wall_update: force of the particles
    material (K,)      int32   --        input: row of the model's material tables
    disp     (K,)      float64 m         integrate: distance moved since the last rebuild
    servo    (K, 4)    float64 mixed     the user (set_wall_servo): (on, target force [N],
                                         gain [m/(N s)], max speed [m/s])
    ======== ========= ======= ========= ===============================================

    These are ``Simulation._wp``, ``_wn``, ``_wv``, ``_wf``, ``_wmat``, ``_wdisp``, ``_servo``.
    """
    point: np.ndarray
    normal: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    material: np.ndarray
    disp: np.ndarray
    servo: np.ndarray


class Frame(NamedTuple):
    """The periodic frame and how the period along z is driven.

    ========= ===== ======= ========= ===============================================
    field     shape dtype   units     written by
    ========= ===== ======= ========= ===============================================
    pbc       (9,)  float64 m, m/s    ``Simulation._pbc``, entries ``forces.PBC_*``: box
                                      lengths (0 on open axes), Lees-Edwards shift and
                                      speed, dLz/dt, values at the last rebuild, shear
                                      rate [1/s]; the drift and the box update advance it
    box_servo (4,)  float64 --, Pa or ``Simulation._box_servo``: (mode ``integrate.BOX_*``,
                            1/s, ...  target sigma_zz [Pa] or strain rate [1/s], gain
                                      [1/(Pa s)], max strain rate [1/s]); set by the user
    ========= ===== ======= ========= ===============================================
    """
    pbc: np.ndarray
    box_servo: np.ndarray


class Tables(NamedTuple):
    """The contact model's tables per material pair and the laws' scratch.

    ======== =============== ======= ===== ===============================================
    field    shape           dtype   units written by
    ======== =============== ======= ===== ===============================================
    model_id (M, M)          int32   --    the model: the pair's law id (0: no interaction)
    ptab     (M*M, P)        float64 SI    the model: the pair's packed parameter row
    geo      (M, M, 2)       float64 m, -- the model: interaction range, share of the
                                           overlap on the first side (the arms)
    cut      (M, M)          float64 m     the model: interaction range (the neighbour search)
    scratch  (threads, S)    float64 SI    the laws (per-size parameters), one padded row
                                           per numba thread (``Simulation._sc_p``)
    ======== =============== ======= ===== ===============================================

    ``model_id`` is ``Simulation.model.model_id``; the others ``Simulation._ptab``, ``_geo``,
    ``_cut``, ``_sc_p``.
    """
    model_id: np.ndarray
    ptab: np.ndarray
    geo: np.ndarray
    cut: np.ndarray
    scratch: np.ndarray


class Build(NamedTuple):
    """One neighbour build (:meth:`Simulation.rebuild`): the cell list, the permutation of the
    spatial sort and the skin.

    =========== ======== ======= ===== ============================================
    field       shape    dtype   units what
    =========== ======== ======= ===== ============================================
    cstart      (cells+1,) int64 --    first entry of each cell in ``cpart``
    cpart       (N,)     int32   --    particles (current rows) ordered by cell
    lo          (3,)     float64 m     origin of the grid
    inv         (3,)     float64 1/m   inverse cell sizes
    nc          (3,)     int64   --    cells per axis
    periodic    (3,)     bool    --    periodic axes
    old_of_new  (N,)     int32   --    row before the sort of each current row (-1: no old list)
    new_of_old  (N,)     int32   --    current row of each row before the sort
    skin        float    --      m     the Verlet skin
    =========== ======== ======= ===== ============================================
    """
    cstart: np.ndarray
    cpart: np.ndarray
    lo: np.ndarray
    inv: np.ndarray
    nc: np.ndarray
    periodic: np.ndarray
    old_of_new: np.ndarray
    new_of_old: np.ndarray
    skin: float


class Rows(NamedTuple):
    """Rows a neighbour build writes (:func:`~adhesio.dem.engine.neighbors.fill_candidates`): the
    spare buffer of the contact list (``ContactList.spare``), made current by its swap.

    ====== ======== ======= ============================================================
    field  shape    dtype   what
    ====== ======== ======= ============================================================
    istart (N+1,)   int32   near rows of particle a: istart[a]:istart[a+1] (read)
    bstart (N+1,)   int32   far rows of particle a: bstart[a]:bstart[a+1] (read)
    i      (R',)    int32   written: the particle of lower id
    j      (R',)    int32   written: the other particle, or -1 - k for wall k
    img    (R', 3)  int8    written: the periodic image of j
    hist   (R', H)  float64 written: the pair's row of the old list, or zeros
    live   (R',)    uint8   written: the pair's flag of the old list, or 0
    ====== ======== ======= ============================================================
    """
    istart: np.ndarray
    bstart: np.ndarray
    i: np.ndarray
    j: np.ndarray
    img: np.ndarray
    hist: np.ndarray
    live: np.ndarray


class Engine(NamedTuple):
    """The five groups of a simulation, in the order the kernels take them (P, C, W, F, T)."""
    particles: Particles
    contacts: Contacts
    walls: Walls
    frame: Frame
    tables: Tables


def particles(sim) -> Particles:
    """The particle group of ``sim`` (its current arrays)."""
    st = sim.state
    return Particles(st.x, st.v, st.omega, st.force, st.torque, st.radius, st.mass, st.inertia,
                     st.material, st.id, sim._x0)


def contacts(sim) -> Contacts:
    """The contact group of ``sim`` (its current arrays and row counts)."""
    cl = sim.contacts
    return Contacts(cl.istart, cl.bstart, cl.i, cl.j, cl.img, cl.hist, cl.live, cl.fo, cl.jstart,
                    cl.jlist, cl.wall_c, cl.jsum, int(cl.n_active), int(cl.n_wall))


def walls(sim) -> Walls:
    """The wall group of ``sim``."""
    return Walls(sim._wp, sim._wn, sim._wv, sim._wf, sim._wmat, sim._wdisp, sim._servo)


def frame(sim) -> Frame:
    """The periodic frame of ``sim``."""
    return Frame(sim._pbc, sim._box_servo)


def tables(sim) -> Tables:
    """The model tables and the scratch of ``sim``."""
    return Tables(sim.model.model_id, sim._ptab, sim._geo, sim._cut, sim._sc_p)


def of(sim) -> Engine:
    """All groups of ``sim``, made now from the arrays it holds (never stale when made; make
    them again after anything that may replace an array: a rebuild, a checkpoint load)."""
    return Engine(particles(sim), contacts(sim), walls(sim), frame(sim), tables(sim))


def stale(groups: Engine, sim) -> list[str]:
    """The fields of ``groups`` (as "group.field") that no longer hold the array, or the row
    count, that ``sim`` has now; empty when the groups are current."""
    now = of(sim)
    out = []
    for gname, held, cur in zip(Engine._fields, groups, now):
        for fname, a, b in zip(type(held)._fields, held, cur):
            same = (a is b) if isinstance(b, np.ndarray) else (a == b)
            if not same:
                out.append(f"{gname}.{fname}")
    return out


__all__ = ["Particles", "Contacts", "Walls", "Frame", "Tables", "Build", "Rows", "Engine",
           "particles", "contacts", "walls", "frame", "tables", "of", "stale"]
