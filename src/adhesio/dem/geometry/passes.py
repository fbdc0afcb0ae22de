"""Compiled passes of mesh walls: the sphere-mesh contact pass, the meshes' force, torque and
work, their motion, and the step loop with meshes.

The arrays are in three named tuples (one compiled signature, as :mod:`adhesio.dem.engine.groups`):
:class:`MeshGeometry` (the meshes concatenated, with their grids), :class:`MeshPose` (motion and
current pose) and :class:`MeshSlots` (each particle's mesh contacts and their history).  The
method is in :mod:`adhesio.dem.geometry.walls` and docs/geometry.md.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import get_thread_id, njit, prange

from ..engine._views import _unmanaged, _unmanaged_row
from ..engine.forces import (TL_DAMPING, TL_ELASTIC, TL_FRICTION, TL_ROLLING, TL_TOUCHING, TL_WORK_N,
                             TL_WORK_R, TL_WORK_T, TL_WORK_W, contact_forces)
from ..engine.integrate import (BOX_FREE, PBC_LDOT, PBC_U, TL_GRAVITY, TL_WALLS, _box_update,
                                _move_walls, _shift_images, gather_kick, gather_kick_drift,
                                image_work, kick_drift, wall_update)
from .. import laws as _laws
from .kernels import closest_point_triangle, match_contacts, mesh_contacts


class MeshGeometry(NamedTuple):
    """The meshes of a simulation, concatenated (indices global; feature ids over the whole
    set: face t, edge T + e, vertex T + E + v), and their grids (CSR, one block per mesh)."""
    vertices: np.ndarray     # (V, 3) reference pose [m]
    triangles: np.ndarray    # (T, 3)
    normals: np.ndarray      # (T, 3) reference pose
    tri_edges: np.ndarray    # (T, 3)
    edges: np.ndarray        # (E, 2)
    edge_tris: np.ndarray    # (E, 2), -1 for none
    edge_kind: np.ndarray    # (E,)
    vertex_flags: np.ndarray  # (V,)
    patch: np.ndarray        # (T,)
    tri_mesh: np.ndarray     # (T,) the mesh of each triangle
    material: np.ndarray     # (M,) int32
    flat_angle: np.ndarray   # (M,)
    eps: np.ndarray          # (M,) length tolerance [m]
    glo: np.ndarray          # (M, 3) grid origin [m]
    gh: np.ndarray           # (M, 3) cell edges [m]
    gdims: np.ndarray        # (M, 3) cells per axis
    goff: np.ndarray         # (M,) first entry of mesh m's cells in gstart
    gstart: np.ndarray       # (sum(cells + 1),) CSR starts into items
    items: np.ndarray        # triangle ids (global)


class MeshPose(NamedTuple):
    """The motion and current pose of each mesh: x = rot (x0 - centre) + centre_now."""
    velocity: np.ndarray     # (M, 3) [m/s]
    omega: np.ndarray        # (M, 3) [rad/s]
    centre: np.ndarray       # (M, 3) axis point at time 0 [m]
    moving: np.ndarray       # (M,) uint8
    time: np.ndarray         # (M,) [s]
    comp: np.ndarray         # (M,) Kahan compensation of time [s]
    rot: np.ndarray          # (M, 3, 3)
    centre_now: np.ndarray   # (M, 3) [m]
    force: np.ndarray        # (M, 3) force of the particles on the mesh [N]
    torque: np.ndarray       # (M, 3) their torque about centre_now [N m]


class MeshSlots(NamedTuple):
    """The particles' mesh contacts: S slots per particle row (used slots first)."""
    mesh: np.ndarray         # (N, S) int32, -1 empty
    feature: np.ndarray      # (N, S) int64
    triangle: np.ndarray     # (N, S) int64
    normal: np.ndarray       # (N, S, 3) unit normal towards the particle, reference frame
    hist: np.ndarray         # (N*S, H) the law's history row
    live: np.ndarray         # (N*S,) uint8
    fo: np.ndarray           # (N*S, 6) force and couple on the wall [N, N m]
    point: np.ndarray        # (N*S, 3) contact point, world [m]


# ----------------------------------------------------------------------------- kernels
@njit(cache=True, error_model="numpy")
def rotation_matrix(omega, t, out):
    """Rodrigues: the rotation of angle |omega| t about omega into ``out`` (3, 3)."""
    rate = math.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    if rate == 0.0:
        for a in range(3):
            for b in range(3):
                out[a, b] = 1.0 if a == b else 0.0
        return
    kx, ky, kz = omega[0] / rate, omega[1] / rate, omega[2] / rate
    th = rate * t
    s, c = math.sin(th), math.cos(th)
    C = 1.0 - c
    out[0, 0] = c + kx * kx * C
    out[0, 1] = kx * ky * C - kz * s
    out[0, 2] = kx * kz * C + ky * s
    out[1, 0] = ky * kx * C + kz * s
    out[1, 1] = c + ky * ky * C
    out[1, 2] = ky * kz * C - kx * s
    out[2, 0] = kz * kx * C - ky * s
    out[2, 1] = kz * ky * C + kx * s
    out[2, 2] = c + kz * kz * C


@njit(cache=True, error_model="numpy")
def move_meshes(MP: MeshPose, dt):
    """Advance the moving meshes' time by ``dt`` (compensated sum) and set their pose."""
    for m in range(MP.time.shape[0]):
        if not MP.moving[m]:
            continue
        y = dt - MP.comp[m]
        s = MP.time[m] + y
        MP.comp[m] = (s - MP.time[m]) - y
        MP.time[m] = s
        set_pose(MP, m)


@njit(cache=True, error_model="numpy")
def set_pose(MP: MeshPose, m):
    """Pose of mesh ``m`` at its time: rot = R(omega t), centre_now = centre + v t."""
    t = MP.time[m]
    rotation_matrix(MP.omega[m], t, MP.rot[m])
    for a in range(3):
        MP.centre_now[m, a] = MP.centre[m, a] + MP.velocity[m, a] * t


@njit(cache=True, error_model="numpy", inline="always")
def _cell(y0, y1, y2, lo, h, dims):
    i = int(np.floor((y0 - lo[0]) / h[0]))
    j = int(np.floor((y1 - lo[1]) / h[1]))
    k = int(np.floor((y2 - lo[2]) / h[2]))
    if i < 0 or i >= dims[0] or j < 0 or j >= dims[1] or k < 0 or k >= dims[2]:
        return -1
    return (i * dims[1] + j) * dims[2] + k


@njit(cache=True, error_model="numpy", fastmath=True)
def _particle(i, x, v, om, force, torque, rad, mass, mat, model_id, ptab, geo, sc_p, G, MP, MS,
              flat, dt):
    """The mesh contacts of particle ``i`` (:func:`mesh_forces`); returns its energy terms
    (damping, friction, rolling, elastic, work n, t, r, w), its contact count and 1 if it had
    more contacts than slots."""
    S = MS.mesh.shape[1]
    nm = G.material.shape[0]
    nmat = model_id.shape[0]
    nh = MS.hist.shape[1]
    hist = MS.hist
    rot, cnow = MP.rot, MP.centre_now
    e_damp = 0.0
    e_fric = 0.0
    e_roll = 0.0
    e_el = 0.0
    w_n = 0.0
    w_t = 0.0
    w_r = 0.0
    w_w = 0.0
    n_touch = 0
    overflow = 0
    ri = rad[i]
    mi = mat[i]
    nold = 0
    while nold < S and MS.mesh[i, nold] >= 0:
        nold += 1
    # any candidates? (one cell per mesh, the centre in the mesh's frame)
    anyc = False
    for m in range(nm):
        if model_id[mi, G.material[m]] == 0:
            continue
        x0, x1, x2 = x[i, 0], x[i, 1], x[i, 2]
        if MP.moving[m]:
            d0, d1, d2 = x0 - cnow[m, 0], x1 - cnow[m, 1], x2 - cnow[m, 2]
            R = rot[m]
            x0 = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2 + MP.centre[m, 0]
            x1 = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2 + MP.centre[m, 1]
            x2 = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2 + MP.centre[m, 2]
        c = _cell(x0, x1, x2, G.glo[m], G.gh[m], G.gdims[m])
        if c >= 0 and G.gstart[G.goff[m] + c + 1] > G.gstart[G.goff[m] + c]:
            anyc = True
            break
    if not anyc and nold == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0
    # the old contacts (copies: slots are rewritten below)
    o_mesh = np.empty(max(nold, 1), np.int64)
    o_feat = np.empty(max(nold, 1), np.int64)
    o_tri = np.empty(max(nold, 1), np.int64)
    o_norm = np.empty((max(nold, 1), 3))
    o_hist = np.empty(max(nold, 1) * nh)
    o_live = np.empty(max(nold, 1), np.uint8)
    o_used = np.zeros(max(nold, 1), np.uint8)
    for s in range(nold):
        o_mesh[s] = MS.mesh[i, s]
        o_feat[s] = MS.feature[i, s]
        o_tri[s] = MS.triangle[i, s]
        for a in range(3):
            o_norm[s, a] = MS.normal[i, s, a]
        r0 = (i * S + s)
        for q in range(nh):
            o_hist[s * nh + q] = hist[r0, q]
        o_live[s] = MS.live[r0]
    # the new contacts
    k_mesh = np.empty(S, np.int64)
    k_feat = np.empty(S, np.int64)
    k_tri = np.empty(S, np.int64)
    k_norm = np.empty((S, 3))
    k_h = np.empty(S)
    k_pt = np.empty((S, 3))
    k_from = np.full(S, -1, np.int64)
    knew = 0
    y = np.empty(3)
    bn = np.empty((S + 2, 3))
    bh = np.empty(S + 2)
    bp = np.empty((S + 2, 3))
    bt = np.empty(S + 2, np.int64)
    bf = np.empty(S + 2, np.int64)
    for m in range(nm):
        mj = G.material[m]
        if model_id[mi, mj] == 0:
            continue
        y[0], y[1], y[2] = x[i, 0], x[i, 1], x[i, 2]
        if MP.moving[m]:
            d0, d1, d2 = y[0] - cnow[m, 0], y[1] - cnow[m, 1], y[2] - cnow[m, 2]
            R = rot[m]
            y[0] = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2 + MP.centre[m, 0]
            y[1] = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2 + MP.centre[m, 1]
            y[2] = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2 + MP.centre[m, 2]
        c = _cell(y[0], y[1], y[2], G.glo[m], G.gh[m], G.gdims[m])
        kk = 0
        if c >= 0:
            a0 = G.gstart[G.goff[m] + c]
            a1 = G.gstart[G.goff[m] + c + 1]
            if a1 > a0:
                kk = mesh_contacts(y, ri, geo[mi, mj, 0], G.items[a0:a1], a1 - a0, G.vertices,
                                   G.triangles, G.normals, G.tri_edges, G.edges, G.edge_tris,
                                   G.edge_kind, G.vertex_flags, G.flat_angle[m], G.eps[m],
                                   bn, bh, bp, bt, bf)
        if kk > S + 2:
            kk = S + 2
        if knew + kk > S:
            overflow += 1
            kk = S - knew
        base = knew
        for a in range(kk):
            k_mesh[knew] = m
            k_feat[knew] = bf[a]
            k_tri[knew] = bt[a]
            k_h[knew] = bh[a]
            for b in range(3):
                k_norm[knew, b] = bn[a, b]
                k_pt[knew, b] = bp[a, b]
            knew += 1
        # which old contact of this mesh each new one continues
        no = 0
        for s in range(nold):
            if o_mesh[s] == m:
                no += 1
        if no > 0 and kk > 0:
            idx = np.empty(no, np.int64)
            of = np.empty(no, np.int64)
            onr = np.empty((no, 3))
            q = 0
            for s in range(nold):
                if o_mesh[s] == m:
                    idx[q] = s
                    of[q] = o_feat[s]
                    for b in range(3):
                        onr[q, b] = o_norm[s, b]
                    q += 1
            outm = np.empty(kk, np.int64)
            match_contacts(of, onr, k_feat[base:base + kk], k_norm[base:base + kk],
                           G.triangles, G.edges, G.patch, outm)
            for a in range(kk):
                if outm[a] >= 0:
                    k_from[base + a] = idx[outm[a]]
                    o_used[idx[outm[a]]] = 1
    # old contacts that none continues: released as a row that leaves the range
    for s in range(nold):
        if o_used[s] or not o_live[s]:
            continue
        m = o_mesh[s]
        mj = G.material[m]
        y[0], y[1], y[2] = x[i, 0], x[i, 1], x[i, 2]
        if MP.moving[m]:
            d0, d1, d2 = y[0] - cnow[m, 0], y[1] - cnow[m, 1], y[2] - cnow[m, 2]
            R = rot[m]
            y[0] = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2 + MP.centre[m, 0]
            y[1] = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2 + MP.centre[m, 1]
            y[2] = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2 + MP.centre[m, 2]
        t = o_tri[s]
        qx, qy, qz, _ = closest_point_triangle(y, G.vertices[G.triangles[t, 0]],
                                               G.vertices[G.triangles[t, 1]],
                                               G.vertices[G.triangles[t, 2]])
        dd = math.sqrt((y[0] - qx) ** 2 + (y[1] - qy) ** 2 + (y[2] - qz) ** 2)
        w_n += _laws.law_release(model_id[mi, mj], ptab, mi * nmat + mj, o_hist, s * nh, ri - dd)
    # the laws, slot by slot
    p = _unmanaged_row(sc_p, get_thread_id())
    fix = fiy = fiz = 0.0
    tix = tiy = tiz = 0.0
    last_q = -1
    for s in range(knew):
        m = k_mesh[s]
        mj = G.material[m]
        r0 = i * S + s
        src = k_from[s]
        if src >= 0:
            for q in range(nh):
                hist[r0, q] = o_hist[src * nh + q]
            lv = o_live[src]
        else:
            for q in range(nh):
                hist[r0, q] = 0.0
            lv = np.uint8(0)
        MS.mesh[i, s] = m
        MS.feature[i, s] = k_feat[s]
        MS.triangle[i, s] = k_tri[s]
        for b in range(3):
            MS.normal[i, s, b] = k_norm[s, b]
        # world frame: the engine's normal points from the particle to the wall
        if MP.moving[m]:
            R = rot[m]
            n0, n1, n2 = k_norm[s, 0], k_norm[s, 1], k_norm[s, 2]
            nx = -(R[0, 0] * n0 + R[0, 1] * n1 + R[0, 2] * n2)
            ny = -(R[1, 0] * n0 + R[1, 1] * n1 + R[1, 2] * n2)
            nz = -(R[2, 0] * n0 + R[2, 1] * n1 + R[2, 2] * n2)
            e0 = k_pt[s, 0] - MP.centre[m, 0]
            e1 = k_pt[s, 1] - MP.centre[m, 1]
            e2 = k_pt[s, 2] - MP.centre[m, 2]
            px = R[0, 0] * e0 + R[0, 1] * e1 + R[0, 2] * e2 + cnow[m, 0]
            py = R[1, 0] * e0 + R[1, 1] * e1 + R[1, 2] * e2 + cnow[m, 1]
            pz = R[2, 0] * e0 + R[2, 1] * e1 + R[2, 2] * e2 + cnow[m, 2]
            wjx, wjy, wjz = MP.omega[m, 0], MP.omega[m, 1], MP.omega[m, 2]
            rx, ry, rz = px - cnow[m, 0], py - cnow[m, 1], pz - cnow[m, 2]
            vjx = MP.velocity[m, 0] + wjy * rz - wjz * ry
            vjy = MP.velocity[m, 1] + wjz * rx - wjx * rz
            vjz = MP.velocity[m, 2] + wjx * ry - wjy * rx
        else:
            nx, ny, nz = -k_norm[s, 0], -k_norm[s, 1], -k_norm[s, 2]
            px, py, pz = k_pt[s, 0], k_pt[s, 1], k_pt[s, 2]
            vjx = vjy = vjz = 0.0
            wjx = wjy = wjz = 0.0
        MS.point[r0, 0], MS.point[r0, 1], MS.point[r0, 2] = px, py, pz
        h = k_h[s]
        reff = ri
        meff = mass[i]
        ai = ri - geo[mi, mj, 1] * h
        mid = model_id[mi, mj]
        q = mi * nmat + mj
        wix, wiy, wiz = om[i, 0], om[i, 1], om[i, 2]
        sx = ai * wix
        sy = ai * wiy
        sz = ai * wiz
        vrx = vjx - v[i, 0] - (sy * nz - sz * ny)
        vry = vjy - v[i, 1] - (sz * nx - sx * nz)
        vrz = vjz - v[i, 2] - (sx * ny - sy * nx)
        vnr = vrx * nx + vry * ny + vrz * nz
        vtx, vty, vtz = vrx - vnr * nx, vry - vnr * ny, vrz - vnr * nz
        wrx, wry, wrz = wjx - wix, wjy - wiy, wjz - wiz
        wrn = wrx * nx + wry * ny + wrz * nz
        wrx -= wrn * nx
        wry -= wrn * ny
        wrz -= wrn * nz
        if q != last_q:
            _laws.law_prepare(mid, ptab, q, reff, p)
            last_q = q
        (Fn, Ftx, Fty, Ftz, Mrx, Mry, Mrz, Mto, wd, wf, wr_, ee, wn_, wt_, wro, ww_) = _laws.law_step(
            mid, ptab, q, p, flat, np.int64(r0) * nh, lv, h, reff, meff, nx, ny, nz, -vnr,
            vtx, vty, vtz, wrx, wry, wrz, wrn, dt)
        e_damp += wd
        e_fric += wf
        e_roll += wr_
        e_el += ee
        w_n += wn_
        w_t += wt_
        w_r += wro
        w_w += ww_
        MS.live[r0] = 1
        n_touch += 1
        fx = -Fn * nx + Ftx
        fy = -Fn * ny + Fty
        fz = -Fn * nz + Ftz
        cx = ny * Ftz - nz * Fty
        cy = nz * Ftx - nx * Ftz
        cz = nx * Fty - ny * Ftx
        fix += fx
        fiy += fy
        fiz += fz
        tix += ai * cx + Mrx + Mto * nx
        tiy += ai * cy + Mry + Mto * ny
        tiz += ai * cz + Mrz + Mto * nz
        MS.fo[r0, 0] = -fx
        MS.fo[r0, 1] = -fy
        MS.fo[r0, 2] = -fz
        MS.fo[r0, 3] = -Mrx - Mto * nx
        MS.fo[r0, 4] = -Mry - Mto * ny
        MS.fo[r0, 5] = -Mrz - Mto * nz
    for s in range(knew, max(nold, knew)):
        r0 = i * S + s
        MS.mesh[i, s] = -1
        MS.live[r0] = 0
        for q in range(nh):
            hist[r0, q] = 0.0
        for q in range(6):
            MS.fo[r0, q] = 0.0
    force[i, 0] += fix
    force[i, 1] += fiy
    force[i, 2] += fiz
    torque[i, 0] += tix
    torque[i, 1] += tiy
    torque[i, 2] += tiz
    return e_damp, e_fric, e_roll, e_el, w_n, w_t, w_r, w_w, n_touch, min(overflow, 1)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=True)
def mesh_forces(x, v, om, force, torque, rad, mass, mat, model_id, ptab, geo, sc_p,
                G: MeshGeometry, MP: MeshPose, MS: MeshSlots, dt, tally):
    """The contacts of every particle with every mesh (module docstring); adds the i-side
    forces and torques to ``force``/``torque``, writes the slots, and adds the step's energy
    terms to ``tally`` (forces.TL_*; TL_ELASTIC and TL_TOUCHING are added to the plane pass's).
    Returns the number of particles that had more contacts than slots (0: all kept)."""
    n = x.shape[0]
    hist = MS.hist
    e_damp = 0.0
    e_fric = 0.0
    e_roll = 0.0
    e_el = 0.0
    w_n = 0.0
    w_t = 0.0
    w_r = 0.0
    w_w = 0.0
    n_touch = 0
    overflow = 0
    flat = _unmanaged(hist)
    for i in prange(n):
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = _particle(
            i, x, v, om, force, torque, rad, mass, mat, model_id, ptab, geo, sc_p, G, MP, MS, flat, dt)
        e_damp += a0
        e_fric += a1
        e_roll += a2
        e_el += a3
        w_n += a4
        w_t += a5
        w_r += a6
        w_w += a7
        n_touch += a8
        overflow += a9
    tally[TL_DAMPING] += e_damp
    tally[TL_FRICTION] += e_fric
    tally[TL_ROLLING] += e_roll
    tally[TL_ELASTIC] += e_el
    tally[TL_WORK_N] += w_n
    tally[TL_WORK_T] += w_t
    tally[TL_WORK_R] += w_r
    tally[TL_WORK_W] += w_w
    tally[TL_TOUCHING] += n_touch
    return overflow


@njit(cache=True, error_model="numpy")
def mesh_wall_update(MP: MeshPose, MS: MeshSlots, dt, tally):
    """Force and torque (about the axis point now) of the particles on each mesh, and the
    work the meshes do on the particles over the step into ``tally[TL_WALLS]``: minus the
    sum over contacts of (force on the wall . wall velocity at the point + couple . omega) dt.
    Serial, in row order: the sums do not depend on the thread count."""
    F, Tq = MP.force, MP.torque
    nm = F.shape[0]
    for m in range(nm):
        for a in range(3):
            F[m, a] = 0.0
            Tq[m, a] = 0.0
    n, S = MS.mesh.shape[0], MS.mesh.shape[1]
    fo, pt = MS.fo, MS.point
    work = 0.0
    for i in range(n):
        for s in range(S):
            m = MS.mesh[i, s]
            if m < 0:
                break
            r0 = i * S + s
            if not MS.live[r0]:
                continue
            fx, fy, fz = fo[r0, 0], fo[r0, 1], fo[r0, 2]
            rx = pt[r0, 0] - MP.centre_now[m, 0]
            ry = pt[r0, 1] - MP.centre_now[m, 1]
            rz = pt[r0, 2] - MP.centre_now[m, 2]
            F[m, 0] += fx
            F[m, 1] += fy
            F[m, 2] += fz
            Tq[m, 0] += ry * fz - rz * fy + fo[r0, 3]
            Tq[m, 1] += rz * fx - rx * fz + fo[r0, 4]
            Tq[m, 2] += rx * fy - ry * fx + fo[r0, 5]
            if MP.moving[m]:
                wx, wy, wz = MP.omega[m, 0], MP.omega[m, 1], MP.omega[m, 2]
                ux = MP.velocity[m, 0] + wy * rz - wz * ry
                uy = MP.velocity[m, 1] + wz * rx - wx * rz
                uz = MP.velocity[m, 2] + wx * ry - wy * rx
                work += (fx * ux + fy * uy + fz * uz + fo[r0, 3] * wx + fo[r0, 4] * wy
                         + fo[r0, 5] * wz) * dt
    tally[TL_WALLS] -= work


@njit(cache=True, error_model="numpy")
def mesh_sampled_energy(rad, mat, model_id, ptab, G: MeshGeometry, MS: MeshSlots, sc, out):
    """Stored energy of the live mesh contacts of laws with a sampled ``stored_energy``, per
    DOF, added to ``out`` (4) [J] (as :func:`adhesio.dem.forces.sampled_energy`)."""
    n, S = MS.mesh.shape[0], MS.mesh.shape[1]
    nh = MS.hist.shape[1]
    nmat = model_id.shape[0]
    row = np.zeros(nh)
    for i in range(n):
        for s in range(S):
            m = MS.mesh[i, s]
            if m < 0:
                break
            r0 = i * S + s
            if not MS.live[r0]:
                continue
            mi = mat[i]
            mj = G.material[m]
            for q in range(nh):
                row[q] = MS.hist[r0, q]
            mid = model_id[mi, mj]
            q = mi * nmat + mj
            _laws.law_prepare(mid, ptab, q, rad[i], sc)
            e0, e1, e2, e3 = _laws.law_energy(mid, ptab, q, sc, row, 0, rad[i])
            out[0] += e0
            out[1] += e1
            out[2] += e2
            out[3] += e3


@njit(cache=True, error_model="numpy")
def advance_meshes(nsteps, resume, dt, g, half_skin, P, C, W, F, T, tally, direct,
                   G: MeshGeometry, MP: MeshPose, MS: MeshSlots):
    """:func:`adhesio.dem.integrate.advance` with mesh walls: the meshes move with the plane
    walls after the drift, and their contact pass (:func:`mesh_forces`) and wall update
    (:func:`mesh_wall_update`) follow the plane pass and the plane walls' update.  Returns
    (completed steps, rebuild needed, particles with more mesh contacts than slots)."""
    L = F.pbc
    hdt = 0.5 * dt
    box_driven = F.box_servo[0] != BOX_FREE
    sbuf = np.zeros((3, 3))
    drifted = False
    over = 0
    for s in range(nsteps):
        if not drifted and not (resume and s == 0):
            lim2 = _shift_images(L, dt, half_skin)
            nfar, wg = kick_drift(P, hdt, dt, g, lim2)
            tally[TL_GRAVITY] += wg
            far = _move_walls(W, dt, half_skin)
            move_meshes(MP, dt)
            if far or nfar > 0:
                return s, True, over
        drifted = False
        contact_forces(P, C, W, F, T, dt, tally, direct)
        over += mesh_forces(P.x, P.v, P.omega, P.force, P.torque, P.radius, P.mass, P.material,
                            T.model_id, T.ptab, T.geo, T.scratch, G, MP, MS, dt, tally)
        wall_update(C, W, dt, tally)
        mesh_wall_update(MP, MS, dt, tally)
        if over > 0:
            return s + 1, False, over
        if L[PBC_U] != 0.0 or L[PBC_LDOT] != 0.0:
            tally[TL_WALLS] += image_work(C, F, dt)
        if box_driven:
            _box_update(P, C, W, F, sbuf)
        if s == nsteps - 1:
            gather_kick(P, C, g, hdt, direct)
        else:
            lim2 = _shift_images(L, dt, half_skin)
            nfar, wg = gather_kick_drift(P, C, g, hdt, dt, lim2, direct)
            tally[TL_GRAVITY] += wg
            far = _move_walls(W, dt, half_skin)
            move_meshes(MP, dt)
            drifted = True
            if far or nfar > 0:
                return s + 1, True, over
    return nsteps, False, over


__all__ = ["MeshGeometry", "MeshPose", "MeshSlots", "mesh_forces", "mesh_wall_update",
           "mesh_sampled_energy", "advance_meshes", "move_meshes", "set_pose", "rotation_matrix"]
