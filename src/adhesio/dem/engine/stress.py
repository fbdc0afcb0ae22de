"""The Love-Weber stress of an assembly of spheres: one equation, two implementations.

Over a volume V (compression positive, the sign of soil and powder mechanics)::

    sigma_ij = (1/V) sum_c l_i f_j  +  (1/V) sum_p m v'_i v'_j

* the first sum runs over the interacting (live) rows c of the engine's contact list:
  f = ``fo[c, 0:3]``, the force on the second body (particle j, or the wall of a wall row;
  see :mod:`adhesio.dem.engine.forces`), and l the branch vector from particle i to the second body:
  to the periodic image of j (Lees-Edwards shift included), or to the contact point on the wall,
  l = -dist n with dist = (x_i - x_w) . n the distance of the centre from the wall plane;
* the second sum runs over the particles p, v' = v less a mean velocity field (the
  Lees-Edwards streaming profile of a sheared cell);
* the tensor is symmetrised, sigma = (s + s^T) / 2 (a frictional contact alone is not symmetric).

Two forms of it, which agree to rounding on a fully periodic cell (``tests/dem/test_stress.py``):

* :func:`cell_stress` -- the compiled kernel of a fully periodic cell, V = Lx Ly Lz, all
  particles, v' = v - shear_rate (z - z0) e_x; used by the box servo inside
  :func:`adhesio.dem.engine.integrate.advance` at every step and by :meth:`Simulation.cell_stress`;
* :func:`love_weber` -- the general form (numpy) for any sample: a given V, particles and
  pairs excluded (a rigid boundary layer), the kinetic part optional, v' = v - a given velocity
  field (none subtracted unless given), walls through their current positions and normals.

The kinetic part adds: the momentum balance of a box (the time mean of sum_p (x_p (x) F_p +
m v_p (x) v_p) vanishes) gives, compression positive, sigma = (1/V) [sum_c l f + sum_p m v' v']:
the agitation of the particles presses outwards, as in a gas (an elastic gas between two walls:
contact part 14 Pa, kinetic 63 Pa, the walls feel 78 Pa; ``tests/dem/test_stress.py``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...errors import ParameterError
from .forces import PBC_RATE, PBC_SHIFT
from .groups import Contacts, Frame, Particles, Walls


@njit(cache=True, error_model="numpy")
def cell_stress(P: Particles, C: Contacts, W: Walls, F: Frame, z0, out):
    """Love-Weber stress of a fully periodic cell into ``out`` (3 x 3) [Pa], compression
    positive: (sum over interacting rows of l (x) f - sum of m u (x) u) / (Lx Ly Lz), with l from
    i to the image of j (or from the particle to its wall contact point), f = fo (the force on
    j or on the wall), and u the velocity less the Lees-Edwards streaming profile
    shear rate (z - z0) e_x [z0 in m].  The groups are those of :mod:`adhesio.dem.engine.groups`."""
    x, v, mass = P.x, P.v, P.mass
    n_rows, ci, cj, img, live, fo = C.n_rows, C.i, C.j, C.img, C.live, C.fo
    wp, wn = W.point, W.normal
    pbc = F.pbc
    for p in range(3):
        for q in range(3):
            out[p, q] = 0.0
    for c in range(n_rows):
        if not live[c]:
            continue
        i = ci[c]
        j = cj[c]
        if j >= 0:
            l0 = x[j, 0] + img[c, 0] * pbc[0] + img[c, 2] * pbc[PBC_SHIFT] - x[i, 0]
            l1 = x[j, 1] + img[c, 1] * pbc[1] - x[i, 1]
            l2 = x[j, 2] + img[c, 2] * pbc[2] - x[i, 2]
        else:
            k = -1 - j
            dist = ((x[i, 0] - wp[k, 0]) * wn[k, 0] + (x[i, 1] - wp[k, 1]) * wn[k, 1]
                    + (x[i, 2] - wp[k, 2]) * wn[k, 2])
            l0, l1, l2 = -dist * wn[k, 0], -dist * wn[k, 1], -dist * wn[k, 2]
        for q in range(3):
            f = fo[c, q]
            out[0, q] += l0 * f
            out[1, q] += l1 * f
            out[2, q] += l2 * f
    rate = pbc[PBC_RATE]
    for a in range(x.shape[0]):
        u0 = v[a, 0] - rate * (x[a, 2] - z0)
        u1 = v[a, 1]
        u2 = v[a, 2]
        m = mass[a]
        out[0, 0] += m * u0 * u0
        out[1, 1] += m * u1 * u1
        out[2, 2] += m * u2 * u2
        out[0, 1] += m * u0 * u1
        out[1, 0] += m * u0 * u1
        out[0, 2] += m * u0 * u2
        out[2, 0] += m * u0 * u2
        out[1, 2] += m * u1 * u2
        out[2, 1] += m * u1 * u2
    vol = pbc[0] * pbc[1] * pbc[2]
    for p in range(3):
        for q in range(p, 3):
            s = 0.5 * (out[p, q] + out[q, p]) / vol
            out[p, q] = s
            out[q, p] = s


def love_weber(sim, volume: float, exclude=None, kinetic: bool = True,
               velocity_field=None) -> np.ndarray:
    """Average stress tensor (3, 3) [Pa] of the contacts of ``sim`` in ``volume`` [m^3].

    exclude : optional boolean mask over the current particle rows; a pair with *both* ends
        excluded is skipped (e.g. contacts inside a rigid boundary layer).
    kinetic : add (1/V) sum m v'v' over non-excluded particles (v' = v - velocity_field(z)).
    velocity_field : callable z -> (N, 3) mean velocity, subtracted from v (shear profile).
    """
    if not (math.isfinite(volume) and volume > 0):
        raise ParameterError("volume", volume, "(0, inf) m^3")
    cl, st = sim.contacts, sim.state
    n = int(cl.n_active)
    live = cl.live[:n].astype(bool)
    i, j = cl.i[:n], cl.j[:n]
    f = cl.fo[:n, 0:3]
    pp = live & (j >= 0)
    if exclude is not None:
        pp &= ~(exclude[i] & exclude[np.maximum(j, 0)])
    ii, jj = i[pp], j[pp]
    l = st.x[jj] + sim.image_offset(cl.img[:n][pp]) - st.x[ii]
    # einsum, not @: see dem/sim/state.py kinetic_energy (a threaded BLAS would spin after it)
    s = np.einsum("ci,cj->ij", l, f[pp])
    pw = live & (j < 0)
    if np.any(pw):
        k = -1 - j[pw]
        kw = np.unique(k)
        wp = np.array([sim.wall_position(int(w)) for w in kw])[np.searchsorted(kw, k)]
        wn = np.array([sim.wall_normal(int(w)) for w in kw])[np.searchsorted(kw, k)]
        dist = np.einsum("ij,ij->i", st.x[i[pw]] - wp, wn)
        s -= np.einsum("c,ci,cj->ij", dist, wn, f[pw])
    if kinetic:
        keep = np.ones(st.n, bool) if exclude is None else ~exclude
        v = st.v[keep]
        if velocity_field is not None:
            v = v - velocity_field(st.x[keep, 2])
        s += np.einsum("c,ci,cj->ij", st.mass[keep], v, v)
    s = 0.5 * (s + s.T) / volume
    return s


__all__ = ["cell_stress", "love_weber"]
