"""Mesh topology (numba): vertex welding, edges and their triangles, consistent orientation,
edge classification by dihedral angle, smooth patches.  Used by :class:`TriangleMesh`."""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import CONCAVE, CONVEX, FLAT, NONMANIFOLD, OPEN, V_CONCAVE, V_CONVEX, V_OPEN


@njit(cache=True)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(cache=True)
def _union(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@njit(cache=True)
def weld_map(x, tol):
    """Map of each vertex to its representative: vertices closer than ``tol`` are one.

    Vertices are hashed into cubic cells of side ``tol``; each is compared with the vertices
    of its 27 neighbouring cells (sorted cell keys, binary search), and close pairs are
    joined (union-find), so chains of close vertices weld into one.  Returns ``(map, n)``: the
    new index of each vertex (in order of first appearance) and the number of vertices left.
    """
    nv = x.shape[0]
    parent = np.arange(nv)
    if nv == 0:
        return parent, 0
    lo = np.empty(3)
    for c in range(3):
        lo[c] = x[:, c].min()
    cells = np.empty((nv, 3), np.int64)
    for i in range(nv):
        for c in range(3):
            cells[i, c] = np.int64(np.floor((x[i, c] - lo[c]) / tol))
    span = np.int64(2)
    for c in range(3):
        span = max(span, cells[:, c].max() + 3)
    keys = np.empty(nv, np.int64)
    for i in range(nv):
        keys[i] = ((cells[i, 0] + 1) * span + (cells[i, 1] + 1)) * span + (cells[i, 2] + 1)
    order = np.argsort(keys, kind="mergesort")
    sk = keys[order]
    tol2 = tol * tol
    for i in range(nv):
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    key = ((cells[i, 0] + 1 + ox) * span + (cells[i, 1] + 1 + oy)) * span + (cells[i, 2] + 1 + oz)
                    j0 = np.searchsorted(sk, key)
                    j = j0
                    while j < nv and sk[j] == key:
                        o = order[j]
                        if o > i:
                            d2 = 0.0
                            for c in range(3):
                                d2 += (x[i, c] - x[o, c]) ** 2
                            if d2 <= tol2:
                                _union(parent, i, o)
                        j += 1
    new = -np.ones(nv, np.int64)
    out = np.empty(nv, np.int64)
    n = 0
    for i in range(nv):
        r = _find(parent, i)
        if new[r] < 0:
            new[r] = n
            n += 1
        out[i] = new[r]
    return out, n


@njit(cache=True)
def edge_table(tri, nv):
    """Edges of the triangles: ``(edges (E,2) with v0 < v1, tri_edges (T,3), edge_tris (E,2),
    edge_count (E,), edge_dir (E,2))``.  Local edge ``k`` of a triangle runs from its vertex
    ``k`` to vertex ``(k+1) % 3``; ``edge_dir`` is +1 where a triangle runs the edge from v0 to
    v1, -1 the other way (0 for no triangle); a third or later triangle of a non-manifold edge
    is counted but not stored."""
    nt = tri.shape[0]
    keys = np.empty(3 * nt, np.int64)
    for t in range(nt):
        for k in range(3):
            a, b = tri[t, k], tri[t, (k + 1) % 3]
            lo, hi = min(a, b), max(a, b)
            keys[3 * t + k] = lo * nv + hi
    order = np.argsort(keys, kind="mergesort")
    tri_edges = np.empty((nt, 3), np.int64)
    ne = 0
    for i in range(3 * nt):
        if i == 0 or keys[order[i]] != keys[order[i - 1]]:
            ne += 1
    edges = np.empty((ne, 2), np.int64)
    edge_tris = -np.ones((ne, 2), np.int64)
    edge_dir = np.zeros((ne, 2), np.int64)
    count = np.zeros(ne, np.int64)
    e = -1
    for i in range(3 * nt):
        h = order[i]
        if i == 0 or keys[h] != keys[order[i - 1]]:
            e += 1
            edges[e, 0] = keys[h] // nv
            edges[e, 1] = keys[h] % nv
        t, k = h // 3, h % 3
        tri_edges[t, k] = e
        if count[e] < 2:
            edge_tris[e, count[e]] = t
            edge_dir[e, count[e]] = 1 if tri[t, k] == edges[e, 0] else -1
        count[e] += 1
    return edges, tri_edges, edge_tris, count, edge_dir


@njit(cache=True)
def orientation_flips(nt, edge_tris, count, edge_dir):
    """Triangles to flip so that neighbours across manifold edges run their shared edge in
    opposite directions, component by component (breadth first from the lowest triangle id,
    which keeps its orientation).  Returns ``(flip (T,), component (T,), conflicts)``:
    ``conflicts`` counts edges that no flip can make consistent (a non-orientable surface)."""
    ne = edge_tris.shape[0]
    # triangle -> its manifold neighbours (CSR)
    deg = np.zeros(nt, np.int64)
    for e in range(ne):
        if count[e] == 2:
            deg[edge_tris[e, 0]] += 1
            deg[edge_tris[e, 1]] += 1
    ptr = np.zeros(nt + 1, np.int64)
    for t in range(nt):
        ptr[t + 1] = ptr[t] + deg[t]
    nb = np.empty(ptr[nt], np.int64)
    same = np.empty(ptr[nt], np.bool_)   # True: both run the edge the same way (one must flip)
    fill = ptr[:-1].copy()
    for e in range(ne):
        if count[e] == 2:
            a, b = edge_tris[e, 0], edge_tris[e, 1]
            s = edge_dir[e, 0] == edge_dir[e, 1]
            nb[fill[a]] = b
            same[fill[a]] = s
            fill[a] += 1
            nb[fill[b]] = a
            same[fill[b]] = s
            fill[b] += 1
    flip = np.zeros(nt, np.bool_)
    comp = -np.ones(nt, np.int64)
    queue = np.empty(nt, np.int64)
    conflicts = 0
    nc = 0
    for seed in range(nt):
        if comp[seed] >= 0:
            continue
        comp[seed] = nc
        head, tail = 0, 1
        queue[0] = seed
        while head < tail:
            t = queue[head]
            head += 1
            for i in range(ptr[t], ptr[t + 1]):
                u = nb[i]
                want = flip[t] ^ same[i]
                if comp[u] < 0:
                    comp[u] = nc
                    flip[u] = want
                    queue[tail] = u
                    tail += 1
                elif flip[u] != want:
                    conflicts += 1
        nc += 1
    return flip, comp, conflicts // 2


@njit(cache=True)
def classify_edges(x, tri, normals, edges, edge_tris, count, edge_dir, flat_angle):
    """Kind of each edge (FLAT, CONVEX, CONCAVE as seen from the normals' side, OPEN,
    NONMANIFOLD), its dihedral angle between the normals [rad] and the vertex flags."""
    ne = edges.shape[0]
    kind = np.empty(ne, np.int64)
    angle = np.zeros(ne)
    vflags = np.zeros(x.shape[0], np.int64)
    for e in range(ne):
        if count[e] == 1:
            kind[e] = OPEN
        elif count[e] > 2 or edge_dir[e, 0] == edge_dir[e, 1]:
            kind[e] = NONMANIFOLD   # also a pair that no orientation makes consistent
        else:
            t0, t1 = edge_tris[e, 0], edge_tris[e, 1]
            n0, n1 = normals[t0], normals[t1]
            cx = n0[1] * n1[2] - n0[2] * n1[1]
            cy = n0[2] * n1[0] - n0[0] * n1[2]
            cz = n0[0] * n1[1] - n0[1] * n1[0]
            th = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz),
                            n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2])
            angle[e] = th
            if th < flat_angle:
                kind[e] = FLAT
            else:
                w = tri[t1, 0]
                if w == edges[e, 0] or w == edges[e, 1]:
                    w = tri[t1, 1]
                    if w == edges[e, 0] or w == edges[e, 1]:
                        w = tri[t1, 2]
                a = edges[e, 0]
                side = ((x[w, 0] - x[a, 0]) * n0[0] + (x[w, 1] - x[a, 1]) * n0[1]
                        + (x[w, 2] - x[a, 2]) * n0[2])
                kind[e] = CONVEX if side < 0.0 else CONCAVE
        bit = 0
        if kind[e] == OPEN or kind[e] == NONMANIFOLD:
            bit = V_OPEN
        elif kind[e] == CONVEX:
            bit = V_CONVEX
        elif kind[e] == CONCAVE:
            bit = V_CONCAVE
        vflags[edges[e, 0]] |= bit
        vflags[edges[e, 1]] |= bit
    return kind, angle, vflags


@njit(cache=True)
def smooth_patches(nt, edge_tris, kind):
    """Smooth-patch id of each triangle: the connected sets of triangles across flat edges,
    numbered 0, 1, ... in order of their lowest triangle id."""
    parent = np.arange(nt)
    for e in range(kind.shape[0]):
        if kind[e] == FLAT:
            _union(parent, edge_tris[e, 0], edge_tris[e, 1])
    new = -np.ones(nt, np.int64)
    out = np.empty(nt, np.int64)
    n = 0
    for t in range(nt):
        r = _find(parent, t)
        if new[r] < 0:
            new[r] = n
            n += 1
        out[t] = new[r]
    return out
