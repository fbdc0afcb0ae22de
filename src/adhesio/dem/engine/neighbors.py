"""Cell-list neighbour search with a Verlet skin; builds the contact list's candidate pairs.

A pair (a, b) is a candidate when |x_b - x_a| < r_a + r_b + cutoff_ab + skin (cutoff_ab: the
pair law's interaction range beyond contact, 0 for Hertz-Mindlin); particle-wall pairs when the
distance to the plane is < r_a + cutoff + skin.  The list stays valid until some particle has
moved more than skin/2 (or a wall more than skin/2) since the build; with moving periodic
images (the Lees-Edwards shift along x of the images across z, ``L[PBC_SHIFT]``, and a period
along z that changes: :mod:`forces`) the particles' limit is (skin - those changes)/2.
Candidates within their interaction range at the build (the contact pass's own test, without
the skin) are written to the near part of the list, the others to the far part
(:mod:`contacts`).

Cells are at least one interaction range wide; 27 neighbouring cells are scanned and a pair is
emitted once, by its particle of lower id (so the pair orientation never depends on the row
order, which the spatial sort changes).  Periodic axes need >= 3 cells.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...errors import ParameterError
from .forces import PBC_SHIFT
from .groups import Build, Contacts, Frame, Particles, Rows, Tables, Walls


# ----------------------------------------------------------------------------- grid
class Grid:
    """Cell grid: origin ``lo``, cell counts ``nc``, inverse cell sizes, box lengths ``L``."""

    def __init__(self, lo, nc, cs, L, periodic):
        self.lo = np.asarray(lo, np.float64)
        self.nc = np.asarray(nc, np.int64)
        self.inv = 1.0 / np.asarray(cs, np.float64)
        self.L = np.asarray(L, np.float64)
        self.periodic = np.asarray(periodic, np.bool_)

    @property
    def ncells(self) -> int:
        return int(np.prod(self.nc))


def make_grid(x, rc, box_lo, box_hi, periodic, max_cells) -> Grid:
    """Grid of cells >= rc: the periodic box on periodic axes, the particles' extent on others."""
    lo = np.empty(3)
    ext = np.empty(3)
    L = np.zeros(3)
    for ax in range(3):
        if periodic[ax]:
            lo[ax] = box_lo[ax]
            ext[ax] = L[ax] = box_hi[ax] - box_lo[ax]
        else:
            lo[ax] = float(x[:, ax].min()) if len(x) else 0.0
            ext[ax] = max(float(x[:, ax].max()) - lo[ax], 0.0) if len(x) else 0.0
    cs = rc
    while True:
        nc = np.maximum(np.floor(ext / cs), 1).astype(np.int64)
        if np.prod(nc.astype(float)) <= max_cells:
            break
        cs *= 1.26  # too many cells for the particle count: coarser cells (sparse system)
    for ax in range(3):
        if periodic[ax]:
            nc[ax] = int(math.floor(L[ax] / rc))
            if nc[ax] < 3:
                raise ParameterError(f"box length along {'xyz'[ax]}", float(L[ax]),
                                     f">= 3 interaction ranges = {3 * rc:.6g} m on a periodic axis",
                                     "range = 2 r_max + cutoff + skin")
    csv = np.where(np.asarray(periodic), L / nc, np.maximum(ext / nc, cs))
    return Grid(lo, nc, csv, L, periodic)


@njit(cache=True)
def _cell_coord(xv, lo, inv, nc):
    c = int(math.floor((xv - lo) * inv))
    if c < 0:
        return 0
    if c >= nc:
        return nc - 1
    return c


@njit(cache=True)
def cell_sort(x, lo, inv, nc):
    """Counting sort of particles by cell (z-major): (cell_start[ncells+1], order[N])."""
    n = x.shape[0]
    ncell = nc[0] * nc[1] * nc[2]
    cell = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for a in range(n):
        cx = _cell_coord(x[a, 0], lo[0], inv[0], nc[0])
        cy = _cell_coord(x[a, 1], lo[1], inv[1], nc[1])
        cz = _cell_coord(x[a, 2], lo[2], inv[2], nc[2])
        c = (cz * nc[1] + cy) * nc[0] + cx
        cell[a] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    start = count.copy()
    order = np.empty(n, np.int32)
    for a in range(n):
        c = cell[a]
        order[start[c]] = a
        start[c] += 1
    return count, order


@njit(cache=True)
def _scan(a, fill, k, kb, P, W, F, T, B, R, O):
    """Candidates of particle a: count them, or (``fill``) write them into the rows ``R``
    (:class:`~adhesio.dem.engine.groups.Rows`; when counting, any group with the row fields: nothing
    is written), carrying the history of pairs that were in the old list ``O`` (the current
    :class:`~adhesio.dem.engine.groups.Contacts`, matched through ``B``'s permutation).  Returns
    (near, far): the number of candidates within their interaction range now (written from
    row k on) and of the others (from row kb on)."""
    x, rad, ids, mat = P.x, P.radius, P.id, P.material
    cuttab = T.cut
    wp, wn, wmat = W.point, W.normal, W.material
    L = F.pbc
    cstart, cpart, lo, inv, nc, periodic = B.cstart, B.cpart, B.lo, B.inv, B.nc, B.periodic
    skin, old_of_new = B.skin, B.old_of_new
    xa0, xa1, xa2 = x[a, 0], x[a, 1], x[a, 2]
    ra = rad[a]
    ida = ids[a]
    ma = mat[a]
    cx = _cell_coord(xa0, lo[0], inv[0], nc[0])
    cy = _cell_coord(xa1, lo[1], inv[1], nc[1])
    cz = _cell_coord(xa2, lo[2], inv[2], nc[2])
    cnt = 0
    far = 0
    oa = old_of_new[a]
    for dz in range(-1, 2):
        z = cz + dz
        sz = 0
        if z < 0 or z >= nc[2]:
            if not periodic[2]:
                continue
            sz = -1 if z < 0 else 1
            z -= sz * nc[2]
        # Lees-Edwards: the images across z are shifted by sz * shift along x, so their
        # neighbours of a lie around x_a - sz * shift (wrapped: mx more periods along x)
        cxq = cx
        mx = 0
        if sz != 0 and L[PBC_SHIFT] != 0.0:
            q = xa0 - sz * L[PBC_SHIFT]
            mx = int(math.floor((q - lo[0]) / L[0]))
            cxq = _cell_coord(q - mx * L[0], lo[0], inv[0], nc[0])
        for dy in range(-1, 2):
            y = cy + dy
            sy = 0
            if y < 0 or y >= nc[1]:
                if not periodic[1]:
                    continue
                sy = -1 if y < 0 else 1
                y -= sy * nc[1]
            for dx in range(-1, 2):
                xx = cxq + dx
                sx = 0
                if xx < 0 or xx >= nc[0]:
                    if not periodic[0]:
                        continue
                    sx = -1 if xx < 0 else 1
                    xx -= sx * nc[0]
                sx += mx
                cell = (z * nc[1] + y) * nc[0] + xx
                for q in range(cstart[cell], cstart[cell + 1]):
                    b = cpart[q]
                    if ids[b] <= ida:
                        continue
                    d0 = x[b, 0] + sx * L[0] + sz * L[PBC_SHIFT] - xa0
                    d1 = x[b, 1] + sy * L[1] - xa1
                    d2 = x[b, 2] + sz * L[2] - xa2
                    r0 = ra + rad[b] + cuttab[ma, mat[b]]
                    rr = r0 + skin
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd >= rr * rr:
                        continue
                    if dd < r0 * r0:  # interacting now (the contact pass's test)
                        if fill:
                            _emit(k + cnt, a, b, sx, sy, sz, R, oa, O, B.new_of_old)
                        cnt += 1
                    else:
                        if fill:
                            _emit(kb + far, a, b, sx, sy, sz, R, oa, O, B.new_of_old)
                        far += 1
    for w in range(wp.shape[0]):
        dist = (xa0 - wp[w, 0]) * wn[w, 0] + (xa1 - wp[w, 1]) * wn[w, 1] + (xa2 - wp[w, 2]) * wn[w, 2]
        r0 = ra + cuttab[ma, wmat[w]]
        if dist < r0:
            if fill:
                _emit(k + cnt, a, -1 - w, 0, 0, 0, R, oa, O, B.new_of_old)
            cnt += 1
        elif dist < r0 + skin:
            if fill:
                _emit(kb + far, a, -1 - w, 0, 0, 0, R, oa, O, B.new_of_old)
            far += 1
    return cnt, far


@njit(cache=True)
def _emit(c, a, b, sx, sy, sz, R, oa, O, new_of_old):
    """Row c of ``R`` for the pair (a, b) at image (sx, sy, sz), with the history of the row of
    the same pair in the old list ``O`` (old particle ``oa``; ``new_of_old`` maps its j), or
    zeros for a new pair."""
    ci, cj, img, hist, live = R.i, R.j, R.img, R.hist, R.live
    oistart, obstart, ocj, ohist, olive = O.istart, O.bstart, O.j, O.hist, O.live
    ci[c] = a
    cj[c] = b
    img[c, 0] = sx
    img[c, 1] = sy
    img[c, 2] = sz
    nh = hist.shape[1]
    if oa >= 0:
        # the pair's old row: among the old near rows of oa, then its far rows
        for part in range(2):
            lo = oistart[oa] if part == 0 else obstart[oa]
            hi = oistart[oa + 1] if part == 0 else obstart[oa + 1]
            for q in range(lo, hi):
                ob = ocj[q]
                nb = new_of_old[ob] if ob >= 0 else ob
                if nb == b:
                    for m in range(nh):
                        hist[c, m] = ohist[q, m]
                    live[c] = olive[q]
                    return
    for m in range(nh):
        hist[c, m] = 0.0
    live[c] = 0


@njit(cache=True, parallel=True)
def count_candidates(P: Particles, C: Contacts, W: Walls, F: Frame, T: Tables, B: Build, counts,
                     bcounts):
    """counts[a], bcounts[a] = number of near and far candidate rows of particle a (int32, N).

    ``C`` is the current contact list (its rows are passed on as the rows to write, which are
    not written when counting: one compiled :func:`_scan` serves both passes)."""
    n = P.x.shape[0]
    for a in prange(n):
        counts[a], bcounts[a] = _scan(a, False, 0, 0, P, W, F, T, B, C, C)


@njit(cache=True, parallel=True)
def fill_candidates(P: Particles, C: Contacts, W: Walls, F: Frame, T: Tables, B: Build, R: Rows):
    """Write the near candidates of every particle a into rows R.istart[a]:R.istart[a+1] of
    ``R`` and the far ones into R.bstart[a]:R.bstart[a+1], with the history of the pairs that
    are in the current list ``C`` (matched through ``B``'s permutation)."""
    istart, bstart = R.istart, R.bstart
    n = P.x.shape[0]
    for a in prange(n):
        _scan(a, True, np.int64(istart[a]), np.int64(bstart[a]), P, W, F, T, B, R, C)


@njit(cache=True)
def index_j(C: Contacts):
    """CSR of the rows by j (``C.jstart``, ``C.jlist``) and the list of wall rows
    (``C.wall_c``) from ``C.istart``, ``C.bstart``, ``C.j``; returns n_wall.  The rows of each j
    are listed in the order the contact pass visits them (particle by particle, its near rows
    then its far rows), so that the gather pass adds them in the order in which the one-thread
    pass adds them itself: the same bits."""
    istart, bstart, cj, jstart, jlist, wall_c = C.istart, C.bstart, C.j, C.jstart, C.jlist, C.wall_c
    n = istart.shape[0] - 1
    visit = np.empty(bstart[n], np.int64)   # all rows, in the contact pass's order
    k = 0
    for a in range(n):
        for c in range(istart[a], istart[a + 1]):
            visit[k] = c
            k += 1
        for c in range(bstart[a], bstart[a + 1]):
            visit[k] = c
            k += 1
    for b in range(n + 1):
        jstart[b] = 0
    nw = 0
    for c in visit:
        b = cj[c]
        if b >= 0:
            jstart[b + 1] += 1
        else:
            wall_c[nw] = c
            nw += 1
    for b in range(n):
        jstart[b + 1] += jstart[b]
    fillp = jstart[:n].copy()
    for c in visit:
        b = cj[c]
        if b >= 0:
            jlist[fillp[b]] = c
            fillp[b] += 1
    return nw


def brute_force_pairs(x, radius, ids, mat, cuttab, skin, box_lo=None, box_hi=None,
                      periodic=(False, False, False), shift=0.0):
    """Reference: the set of candidate pairs (id_low, id_high) by checking all pairs (tests).
    ``shift``: Lees-Edwards offset along x of the images across z."""
    x = np.asarray(x)
    n = len(x)
    L = np.zeros(3) if box_lo is None else np.asarray(box_hi) - np.asarray(box_lo)
    out = set()
    for a in range(n):
        d = x - x[a]
        if periodic[2]:
            kz = np.round(d[:, 2] / L[2])
            d[:, 2] -= L[2] * kz
            d[:, 0] -= kz * shift
        for ax in range(2):
            if periodic[ax]:
                d[:, ax] -= L[ax] * np.round(d[:, ax] / L[ax])
        r = np.linalg.norm(d, axis=1)
        lim = radius[a] + radius + cuttab[mat[a], mat] + skin
        for b in np.flatnonzero((r < lim) & (ids > ids[a])):
            out.add((int(ids[a]), int(ids[b])))
    return out


__all__ = ["Grid", "make_grid", "cell_sort", "count_candidates", "fill_candidates", "index_j",
           "brute_force_pairs"]
