"""Velocity-Verlet translation and rotation of spheres, and the compiled step loop.

One step (state holds v, omega at integer times and the forces F(t)):

1. kick + drift (:func:`kick_drift`): v += F/m dt/2, w += T/I dt/2, x += v dt; count particles
   that moved more than skin/2 since the last neighbour build; tally the work of gravity;
2. walls move (x_w += v_w dt), and the periodic images (the Lees-Edwards shift, the period
   along z: :func:`_shift_images`, before the drift);
3. if the Verlet list may be stale, return to Python for a rebuild (the step resumes at 4);
4. contact pass (:func:`adhesio.dem.engine.forces.contact_forces`); wall forces, wall work, servo update;
   the work of moving images, the box's drive (:func:`_box_update`);
5. gather + kick (:func:`gather_kick`): F = sum of rows + m g, v += F/m dt/2, w += T/I dt/2
   (on one thread the contact pass has already summed the j-side rows per particle: ``direct``).

Inside a chunk, 5 and the next step's 1 run as one pass (:func:`gather_kick_drift`).

Spheres need no orientation for the dynamics, so none is integrated.

The kernels take the engine's arrays in the groups of :mod:`adhesio.dem.engine.groups`: ``P``
particles, ``C`` contacts, ``W`` walls, ``F`` the periodic frame, ``T`` the model tables.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .forces import (NPBC, PBC_LDOT, PBC_LZ_BUILD, PBC_RATE, PBC_SHIFT, PBC_SHIFT_BUILD, PBC_U,
                     contact_forces)
from .groups import Contacts, Frame, Particles, Tables, Walls
from .stress import cell_stress

# ---- slots of the scalar tally array (besides forces.NTALLY contact tallies)
TL_GRAVITY = 9      # work done by gravity [J]
TL_WALLS = 10       # work done by the walls (and moving periodic images) on the particles [J]
NTALLY_ALL = 11


@njit(cache=True, error_model="numpy", inline="always")
def _drift(a, x, x0, vx, vy, vz, dt, lim2):
    """Drift particle a by v dt; 1 if it is now farther than sqrt(lim2) from its position at
    the last rebuild (the Verlet list needs a rebuild), else 0.

    The test is written ``not (d^2 <= lim2)``: the same for finite numbers as ``d^2 > lim2``,
    and also 1 for a non-finite position (every comparison with NaN is false).  So a NaN or
    infinite position always returns to Python, where :meth:`Simulation._check_before_rebuild`
    stops the run before the neighbour search sees it -- the runaway check every step, at no
    extra cost."""
    x[a, 0] += vx * dt
    x[a, 1] += vy * dt
    x[a, 2] += vz * dt
    d0 = x[a, 0] - x0[a, 0]
    d1 = x[a, 1] - x0[a, 1]
    d2 = x[a, 2] - x0[a, 2]
    return 0 if d0 * d0 + d1 * d1 + d2 * d2 <= lim2 else 1


@njit(cache=True, parallel=True, error_model="numpy")
def kick_drift(P: Particles, hdt, dt, g, lim2):
    """First half kick and drift; returns (number of particles beyond skin/2, gravity work)."""
    x, v, om, force, torque = P.x, P.v, P.omega, P.force, P.torque
    mass, inertia, x0 = P.mass, P.inertia, P.x0
    n = x.shape[0]
    nfar = 0
    wg = 0.0
    for a in prange(n):
        im = hdt / mass[a]
        ii = hdt / inertia[a]
        vx = v[a, 0] + force[a, 0] * im
        vy = v[a, 1] + force[a, 1] * im
        vz = v[a, 2] + force[a, 2] * im
        v[a, 0] = vx
        v[a, 1] = vy
        v[a, 2] = vz
        om[a, 0] += torque[a, 0] * ii
        om[a, 1] += torque[a, 1] * ii
        om[a, 2] += torque[a, 2] * ii
        wg += mass[a] * (g[0] * vx + g[1] * vy + g[2] * vz) * dt
        nfar += _drift(a, x, x0, vx, vy, vz, dt, lim2)
    return nfar, wg


@njit(cache=True, error_model="numpy", inline="always")
def _gather(a, jstart, jlist, fo, force, torque, mass, g, jsum, direct):
    # total force and torque on particle a: its i-side sums (left by the contact pass) plus
    # its j-side rows summed from zero in ascending row order -- by the contact pass itself
    # (``direct``, one thread: jsum[a], which is cleared here) or here through jlist -- plus
    # gravity; stored back and returned with the mass.  Both ways add the same numbers in the
    # same order, so the result does not depend on which ran.
    jx = jy = jz = ux = uy = uz = 0.0
    if direct:
        jx, jy, jz = jsum[a, 0], jsum[a, 1], jsum[a, 2]
        ux, uy, uz = jsum[a, 3], jsum[a, 4], jsum[a, 5]
        for m in range(6):
            jsum[a, m] = 0.0
    else:
        # every row, live or not: a row that does not interact holds zeros (ContactList.fo),
        # and adding +0.0 to a sum that starts at +0.0 changes no bit; no test, no branch miss
        for q in range(jstart[a], jstart[a + 1]):
            c = jlist[q]
            jx += fo[c, 0]
            jy += fo[c, 1]
            jz += fo[c, 2]
            ux += fo[c, 3]
            uy += fo[c, 4]
            uz += fo[c, 5]
    m = mass[a]
    fx = force[a, 0] + jx + m * g[0]
    fy = force[a, 1] + jy + m * g[1]
    fz = force[a, 2] + jz + m * g[2]
    tx = torque[a, 0] + ux
    ty = torque[a, 1] + uy
    tz = torque[a, 2] + uz
    force[a, 0] = fx
    force[a, 1] = fy
    force[a, 2] = fz
    torque[a, 0] = tx
    torque[a, 1] = ty
    torque[a, 2] = tz
    return fx, fy, fz, tx, ty, tz, m


@njit(cache=True, parallel=True, error_model="numpy")
def gather_kick(P: Particles, C: Contacts, g, hdt, direct):
    """Add the j-side rows of every particle (fixed order; ``jsum`` when the contact pass ran
    ``direct``) and gravity to the i-side sums that the contact pass left in force/torque, then
    the second half kick."""
    force, torque, v, om, mass, inertia = P.force, P.torque, P.v, P.omega, P.mass, P.inertia
    jstart, jlist, fo, jsum = C.jstart, C.jlist, C.fo, C.jsum
    n = force.shape[0]
    for a in prange(n):
        fx, fy, fz, tx, ty, tz, m = _gather(a, jstart, jlist, fo, force, torque, mass, g, jsum, direct)
        im = hdt / m
        ii = hdt / inertia[a]
        v[a, 0] += fx * im
        v[a, 1] += fy * im
        v[a, 2] += fz * im
        om[a, 0] += tx * ii
        om[a, 1] += ty * ii
        om[a, 2] += tz * ii


@njit(cache=True, parallel=True, error_model="numpy")
def gather_kick_drift(P: Particles, C: Contacts, g, hdt, dt, lim2, direct):
    """:func:`gather_kick` of this step fused with :func:`kick_drift` of the next one (one pass
    over the particles instead of two); returns what kick_drift returns."""
    force, torque, x, v, om = P.force, P.torque, P.x, P.v, P.omega
    mass, inertia, x0 = P.mass, P.inertia, P.x0
    jstart, jlist, fo, jsum = C.jstart, C.jlist, C.fo, C.jsum
    n = force.shape[0]
    nfar = 0
    wg = 0.0
    for a in prange(n):
        fx, fy, fz, tx, ty, tz, m = _gather(a, jstart, jlist, fo, force, torque, mass, g, jsum, direct)
        im = hdt / m
        ii = hdt / inertia[a]
        # second half kick of this step, then first half kick of the next (same sums as the
        # two separate passes, so the trajectory does not depend on where a chunk ends)
        vx = v[a, 0] + fx * im
        vy = v[a, 1] + fy * im
        vz = v[a, 2] + fz * im
        vx += fx * im
        vy += fy * im
        vz += fz * im
        v[a, 0] = vx
        v[a, 1] = vy
        v[a, 2] = vz
        om[a, 0] = om[a, 0] + tx * ii + tx * ii
        om[a, 1] = om[a, 1] + ty * ii + ty * ii
        om[a, 2] = om[a, 2] + tz * ii + tz * ii
        wg += m * (g[0] * vx + g[1] * vy + g[2] * vz) * dt
        nfar += _drift(a, x, x0, vx, vy, vz, dt, lim2)
    return nfar, wg


@njit(cache=True, error_model="numpy")
def _move_walls(W: Walls, dt, half_skin):
    wp, wv, wdisp = W.point, W.velocity, W.disp
    far = False
    for k in range(wp.shape[0]):
        sp = math.sqrt(wv[k, 0] ** 2 + wv[k, 1] ** 2 + wv[k, 2] ** 2)
        wp[k, 0] += wv[k, 0] * dt
        wp[k, 1] += wv[k, 1] * dt
        wp[k, 2] += wv[k, 2] * dt
        wdisp[k] += sp * dt
        if not wdisp[k] <= half_skin:  # (a non-finite wall speed returns to Python too)
            far = True
    return far


@njit(cache=True, error_model="numpy")
def _shift_images(pbc, dt, half_skin):
    """Move the periodic images by one step: the Lees-Edwards offset by U dt, the period along
    z by dLz/dt dt (then U = shear rate * Lz).  Returns the squared displacement limit of this
    step for the Verlet list: a pair across z also moves apart by the change of the offset and
    of Lz since the build, so each particle may move (skin - those changes)/2; -1 when that is
    spent (every particle then counts as far: rebuild).  Still images: half_skin^2, as before."""
    pbc[PBC_SHIFT] += pbc[PBC_U] * dt
    if pbc[PBC_LDOT] != 0.0:
        pbc[2] += pbc[PBC_LDOT] * dt
        pbc[PBC_U] = pbc[PBC_RATE] * pbc[2]
    lim = half_skin - 0.5 * (abs(pbc[PBC_SHIFT] - pbc[PBC_SHIFT_BUILD]) + abs(pbc[2] - pbc[PBC_LZ_BUILD]))
    return lim * lim if lim > 0.0 else -1.0


@njit(cache=True, error_model="numpy")
def image_work(C: Contacts, F: Frame, dt):
    """Work done on the particles by the moving images in one step [J]: the image of j in a
    row across z moves at img_z (U, 0, dLz/dt) faster than j itself, so its force does
    -img_z (U fo_x + dLz/dt fo_z) dt more work than the particles' kinetic energy shows."""
    n_rows, cj, img, fo = C.n_rows, C.j, C.img, C.fo
    pbc = F.pbc
    wx = 0.0
    wz = 0.0
    for c in range(n_rows):
        if cj[c] >= 0 and img[c, 2] != 0:
            wx -= img[c, 2] * fo[c, 0]
            wz -= img[c, 2] * fo[c, 2]
    return (wx * pbc[PBC_U] + wz * pbc[PBC_LDOT]) * dt


BOX_FREE = 0     # bservo[0]: the box keeps its dLz/dt (0 unless set)
BOX_SERVO = 1    # dLz/dt = Lz clip(gain (sigma_zz - target), +-max rate); bservo[1:4] = target, gain, max
BOX_RATE = 2     # dLz/dt = Lz * bservo[1]: a prescribed strain rate


@njit(cache=True, error_model="numpy")
def _box_update(P: Particles, C: Contacts, W: Walls, F: Frame, sbuf):
    """The speed of the period along z for the next step (``F.box_servo``: BOX_* mode and
    values; ``sbuf``: 3 x 3 scratch for the stress)."""
    pbc, bservo = F.pbc, F.box_servo
    if bservo[0] == BOX_RATE:
        pbc[PBC_LDOT] = bservo[1] * pbc[2]
    elif bservo[0] == BOX_SERVO:
        cell_stress(P, C, W, F, 0.0, sbuf)
        sig = sbuf[2, 2]
        rate = bservo[2] * (sig - bservo[1])
        rate = min(max(rate, -bservo[3]), bservo[3])
        pbc[PBC_LDOT] = rate * pbc[2]


@njit(cache=True, error_model="numpy")
def wall_update(C: Contacts, W: Walls, dt, tally):
    """Forces of the particles on the walls, work of the walls, servo velocities.

    servo[k] = (on, target force [N], gain [m/(N s)], max speed [m/s])."""
    n_wall, wall_c, cj, live, fo = C.n_wall, C.wall_c, C.j, C.live, C.fo
    wf, wv, wn, servo = W.force, W.velocity, W.normal, W.servo
    nw = wf.shape[0]
    for k in range(nw):
        wf[k, 0] = 0.0
        wf[k, 1] = 0.0
        wf[k, 2] = 0.0
    for q in range(n_wall):
        c = wall_c[q]
        if live[c]:
            k = -1 - cj[c]
            wf[k, 0] += fo[c, 0]
            wf[k, 1] += fo[c, 1]
            wf[k, 2] += fo[c, 2]
    for k in range(nw):
        tally[TL_WALLS] -= (wf[k, 0] * wv[k, 0] + wf[k, 1] * wv[k, 1] + wf[k, 2] * wv[k, 2]) * dt
        if servo[k, 0] > 0.0:
            P = -(wf[k, 0] * wn[k, 0] + wf[k, 1] * wn[k, 1] + wf[k, 2] * wn[k, 2])
            s = servo[k, 2] * (servo[k, 1] - P)
            s = min(max(s, -servo[k, 3]), servo[k, 3])
            wv[k, 0] = s * wn[k, 0]
            wv[k, 1] = s * wn[k, 1]
            wv[k, 2] = s * wn[k, 2]


@njit(cache=True, error_model="numpy")
def advance(nsteps, resume, dt, g, half_skin, P: Particles, C: Contacts, W: Walls, F: Frame,
            T: Tables, tally, direct):
    """Run up to ``nsteps`` steps; returns (completed steps, True if a rebuild is needed).

    The groups are those of :mod:`adhesio.dem.engine.groups`.  ``L = F.pbc`` is the periodic frame
    ``Simulation._pbc`` (``PBC_*``): the Lees-Edwards shift and the period along z advance with
    the drift; ``F.box_servo`` drives the period along z to a normal stress or at a strain rate
    (:func:`_box_update`).  ``tally`` (NTALLY_ALL) accumulates the energy terms; ``direct``:
    the one-thread contact pass sums the j-side rows itself.

    When a rebuild is needed the returned step has been drifted but not yet evaluated: call
    again with ``resume=True`` after the rebuild (and with the groups made after it)."""
    L = F.pbc
    hdt = 0.5 * dt
    box_driven = F.box_servo[0] != BOX_FREE
    sbuf = np.zeros((3, 3))
    drifted = False
    for s in range(nsteps):
        if not drifted and not (resume and s == 0):
            lim2 = _shift_images(L, dt, half_skin)
            nfar, wg = kick_drift(P, hdt, dt, g, lim2)
            tally[TL_GRAVITY] += wg
            far = _move_walls(W, dt, half_skin)
            if far or nfar > 0:
                return s, True
        drifted = False
        contact_forces(P, C, W, F, T, dt, tally, direct)
        wall_update(C, W, dt, tally)
        if L[PBC_U] != 0.0 or L[PBC_LDOT] != 0.0:
            tally[TL_WALLS] += image_work(C, F, dt)
        if box_driven:
            # (the fo of this step with the x of this step: the stress the servo sees)
            _box_update(P, C, W, F, sbuf)
        if s == nsteps - 1:
            gather_kick(P, C, g, hdt, direct)
        else:
            lim2 = _shift_images(L, dt, half_skin)
            nfar, wg = gather_kick_drift(P, C, g, hdt, dt, lim2, direct)
            tally[TL_GRAVITY] += wg
            far = _move_walls(W, dt, half_skin)
            drifted = True
            if far or nfar > 0:
                return s + 1, True
    return nsteps, False


__all__ = ["kick_drift", "gather_kick", "wall_update", "advance", "image_work", "cell_stress",
           "PBC_SHIFT", "PBC_U", "PBC_SHIFT_BUILD", "PBC_LDOT", "PBC_LZ_BUILD", "PBC_RATE", "NPBC",
           "BOX_FREE", "BOX_SERVO", "BOX_RATE", "gather_kick_drift", "TL_GRAVITY", "TL_WALLS",
           "NTALLY_ALL"]
_ = np
