"""Sphere-triangle contact kernels (numba, stateless, SI).

* :func:`closest_point_triangle` -- the closest point of a triangle to a point and the Voronoi
  region it lies in (Ericson, *Real-Time Collision Detection*, 2005, section 5.1.5);
* :func:`mesh_contacts` -- the contacts of one sphere with the triangles of one mesh near it,
  one contact per smooth patch (face, convex edge or vertex), written into caller-owned arrays;
* :func:`contact_rank` / :func:`match_contacts` -- whether a new contact continues an old one
  (the history rule at triangle boundaries);
* :func:`wall_velocity` -- the velocity of a rigidly moving wall at a contact point.

Region codes of :func:`closest_point_triangle`: ``0`` the face interior, ``1 + k`` the local
edge ``k`` (from vertex ``k`` to vertex ``(k + 1) % 3``), ``4 + k`` the local vertex ``k``.

Feature ids of :func:`mesh_contacts` are global to the mesh: a face is its triangle id ``t``
(``0 <= t < T``), an edge is ``T + e`` and a vertex ``T + E + v``.

The de-duplication rule, the history rule and the conventions are in docs/geometry.md.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# edge kinds (TriangleMesh.edge_kind), seen from the side the triangle normals point to
FLAT, CONVEX, CONCAVE, OPEN, NONMANIFOLD = 0, 1, 2, 3, 4
# vertex flags (TriangleMesh.vertex_flags): bits of the kinds of the vertex's edges
V_OPEN, V_CONVEX, V_CONCAVE = 1, 2, 4
# contact kinds
FACE, EDGE, VERTEX = 0, 1, 2


@njit(cache=True)
def closest_point_triangle(p, a, b, c):
    """Closest point of triangle ``abc`` to ``p`` and its region code.

    Ericson (2005), section 5.1.5: the Voronoi regions of the three vertices, then of the three
    edges, then the face, tested with dot products only (no normal, no division but the last).

    Parameters
    ----------
    p, a, b, c : ndarray (3,)
        The point and the triangle's vertices [m].

    Returns
    -------
    qx, qy, qz : float
        The closest point [m].
    region : int
        0 face, 1 edge ab, 2 edge bc, 3 edge ca, 4 vertex a, 5 vertex b, 6 vertex c.
    """
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return a[0], a[1], a[2], 4
    bpx, bpy, bpz = p[0] - b[0], p[1] - b[1], p[2] - b[2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return b[0], b[1], b[2], 5
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return a[0] + v * abx, a[1] + v * aby, a[2] + v * abz, 1
    cpx, cpy, cpz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return c[0], c[1], c[2], 6
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return a[0] + w * acx, a[1] + w * acy, a[2] + w * acz, 3
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return (b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2]), 2)
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return (a[0] + abx * v + acx * w, a[1] + aby * v + acy * w, a[2] + abz * v + acz * w, 0)


@njit(cache=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def mesh_contacts(centre, radius, reach, cand, ncand, vertices, triangles, normals, tri_edges,
                  edges, edge_tris, edge_kind, vertex_flags, flat_angle, eps,
                  out_normal, out_overlap, out_point, out_tri, out_feature):
    """Contacts of one sphere with the triangles ``cand[:ncand]`` of one mesh.

    1. Each candidate triangle gives its closest point ``p`` (:func:`closest_point_triangle`)
       and ``d = |centre - p|``; triangles with ``d >= radius + reach`` are out of range.
    2. The feature of ``p`` decides the contact kind. A face gives a face contact. An edge
       or vertex gives an edge or vertex contact only if it is *active* as seen from the
       sphere's side: an open or non-manifold edge, a convex edge, a vertex with such an edge.
       A flat edge, a concave edge (as seen from the sphere) or a vertex with neither gives a
       face contact of its triangle, with its plane at the centre's projection, when ``p`` lies
       under the centre (in-plane offset at most ``eps + d sin(flat_angle)``), and nothing
       otherwise: the neighbouring faces hold that contact.
    3. Candidates are taken by increasing ``d`` (then triangle id), faces first, then edges,
       then vertices. A candidate is dropped when its normal is within ``2 flat_angle`` of an
       accepted contact's (the same contact of one smooth patch); an edge or vertex is also
       dropped when it is the feature of an accepted contact, when a triangle around it
       gave a face contact, when it lies on the plane of an accepted face contact, and a
       vertex when one of its edges was accepted.

    The normal is ``(centre - p) / d`` (towards the particle; for ``d = 0`` the face normal),
    the overlap ``radius - d`` (negative within ``reach``), the contact point ``p`` on the wall.

    Parameters
    ----------
    centre : ndarray (3,)
        Sphere centre [m].
    radius, reach : float
        Sphere radius and interaction range beyond touching [m].
    cand : ndarray of int (n,)
        Candidate triangle ids (from :class:`TriangleGrid`); ``ncand`` of them are used.
    ncand : int
        Number of candidates.
    vertices, triangles, normals, tri_edges, edges, edge_tris, edge_kind, vertex_flags : ndarray
        The mesh's arrays (:class:`TriangleMesh`), at its current pose.
    flat_angle : float
        Dihedral angle below which an edge is flat [rad].
    eps : float
        Length tolerance of the mesh [m].
    out_normal, out_overlap, out_point, out_tri, out_feature : ndarray
        Output, at least as long as the number of contacts: unit normals (k,3), overlaps (k,)
        [m], contact points (k,3) [m], triangle ids (k,), feature ids (k,).

    Returns
    -------
    int
        The number of contacts; when it exceeds the output's length only that many are written.
    """
    ntri = triangles.shape[0]
    nedge = edges.shape[0]
    sin_flat = np.sin(flat_angle)
    cos_merge = np.cos(2.0 * flat_angle)
    sin_merge = np.sin(2.0 * flat_angle)
    cap = out_overlap.shape[0]
    n = ncand
    cd = np.empty(n)
    cp = np.empty((n, 3))
    cn = np.empty((n, 3))
    ct = np.empty(n, np.int64)
    ckind = np.empty(n, np.int64)
    cfeat = np.empty(n, np.int64)
    q = np.empty(3)
    m = 0
    lim = radius + reach
    for k in range(n):
        t = cand[k]
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        qx, qy, qz, region = closest_point_triangle(centre, vertices[i0], vertices[i1], vertices[i2])
        dx, dy, dz = centre[0] - qx, centre[1] - qy, centre[2] - qz
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        if d >= lim:
            continue
        nt = normals[t]
        dn = dx * nt[0] + dy * nt[1] + dz * nt[2]
        kind = FACE
        feat = t
        if region != 0:
            active = False
            if region <= 3:
                e = tri_edges[t, region - 1]
                ek = edge_kind[e]
                if ek == OPEN or ek == NONMANIFOLD:
                    active = True
                elif ek == CONVEX or ek == CONCAVE:
                    t0, t1 = edge_tris[e, 0], edge_tris[e, 1]
                    front = (dx * (normals[t0, 0] + normals[t1, 0]) + dy * (normals[t0, 1] + normals[t1, 1])
                             + dz * (normals[t0, 2] + normals[t1, 2])) >= 0.0
                    active = (ek == CONVEX) == front
                if active:
                    kind = EDGE
                    feat = ntri + e
            else:
                v = triangles[t, region - 4]
                fl = vertex_flags[v]
                front = dn >= 0.0
                if (fl & V_OPEN) or (front and (fl & V_CONVEX)) or ((not front) and (fl & V_CONCAVE)):
                    active = True
                    kind = VERTEX
                    feat = ntri + nedge + v
            if not active:
                s2 = d * d - dn * dn
                s = np.sqrt(s2) if s2 > 0.0 else 0.0
                if s > eps + d * sin_flat:
                    continue
                # a contact of the smooth patch: with its plane, at the centre's projection
                qx, qy, qz = centre[0] - dn * nt[0], centre[1] - dn * nt[1], centre[2] - dn * nt[2]
                d = abs(dn)
                dx, dy, dz = centre[0] - qx, centre[1] - qy, centre[2] - qz
        cd[m] = d
        cp[m, 0], cp[m, 1], cp[m, 2] = qx, qy, qz
        if d > 0.0:
            cn[m, 0], cn[m, 1], cn[m, 2] = dx / d, dy / d, dz / d
        elif dn < 0.0:
            cn[m, 0], cn[m, 1], cn[m, 2] = -nt[0], -nt[1], -nt[2]
        else:
            cn[m, 0], cn[m, 1], cn[m, 2] = nt[0], nt[1], nt[2]
        ct[m] = t
        ckind[m] = kind
        cfeat[m] = feat
        m += 1
    # order by (distance, triangle id): the result does not depend on the candidates' order
    order = np.empty(m, np.int64)
    for k in range(m):
        j = k
        while j > 0 and (cd[order[j - 1]] > cd[k] or (cd[order[j - 1]] == cd[k] and ct[order[j - 1]] > ct[k])):
            order[j] = order[j - 1]
            j -= 1
        order[j] = k
    acc = np.empty(m, np.int64)
    na = 0
    for kind in range(3):
        for oi in range(m):
            k = order[oi]
            if ckind[k] != kind:
                continue
            drop = False
            if kind == EDGE:
                e = cfeat[k] - ntri
                for j in range(m):
                    if ckind[j] == FACE and (ct[j] == edge_tris[e, 0] or ct[j] == edge_tris[e, 1]):
                        drop = True
                        break
            elif kind == VERTEX:
                v = cfeat[k] - ntri - nedge
                for j in range(m):
                    if ckind[j] == FACE and (triangles[ct[j], 0] == v or triangles[ct[j], 1] == v
                                             or triangles[ct[j], 2] == v):
                        drop = True
                        break
            if not drop:
                for ai in range(na):
                    a = acc[ai]
                    if _dot(cn[a], cn[k]) >= cos_merge or cfeat[a] == cfeat[k]:
                        drop = True
                        break
                    if kind != FACE and ckind[a] == FACE:
                        q[0], q[1], q[2] = cp[k, 0] - cp[a, 0], cp[k, 1] - cp[a, 1], cp[k, 2] - cp[a, 2]
                        off = abs(_dot(q, cn[a]))
                        if off <= eps + np.sqrt(_dot(q, q)) * sin_merge:
                            drop = True
                            break
                    if kind == VERTEX and ckind[a] == EDGE:
                        e = cfeat[a] - ntri
                        v = cfeat[k] - ntri - nedge
                        if edges[e, 0] == v or edges[e, 1] == v:
                            drop = True
                            break
            if not drop:
                acc[na] = k
                na += 1
    for ai in range(min(na, cap)):
        k = acc[ai]
        for c in range(3):
            out_normal[ai, c] = cn[k, c]
            out_point[ai, c] = cp[k, c]
        out_overlap[ai] = radius - cd[k]
        out_tri[ai] = ct[k]
        out_feature[ai] = cfeat[k]
    return na


@njit(cache=True)
def _feature_vertices(f, ntri, nedge, triangles, edges, out):
    if f < ntri:
        out[0], out[1], out[2] = triangles[f, 0], triangles[f, 1], triangles[f, 2]
        return 3
    if f < ntri + nedge:
        out[0], out[1] = edges[f - ntri, 0], edges[f - ntri, 1]
        return 2
    out[0] = f - ntri - nedge
    return 1


@njit(cache=True)
def contact_rank(old_feature, new_feature, triangles, edges, patch):
    """How a new contact continues an old one of the same sphere and mesh.

    Parameters
    ----------
    old_feature, new_feature : int
        Feature ids (:func:`mesh_contacts`).
    triangles, edges, patch : ndarray
        The mesh's triangles, edges and smooth-patch id of each triangle.

    Returns
    -------
    int
        0 the same feature, 1 faces of one smooth patch, 2 features that share a vertex, -1 a
        different contact.
    """
    if old_feature == new_feature:
        return 0
    ntri = triangles.shape[0]
    nedge = edges.shape[0]
    if old_feature < ntri and new_feature < ntri and patch[old_feature] == patch[new_feature]:
        return 1
    a = np.empty(3, np.int64)
    b = np.empty(3, np.int64)
    na = _feature_vertices(old_feature, ntri, nedge, triangles, edges, a)
    nb = _feature_vertices(new_feature, ntri, nedge, triangles, edges, b)
    for i in range(na):
        for j in range(nb):
            if a[i] == b[j]:
                return 2
    return -1


@njit(cache=True)
def match_contacts(old_feature, old_normal, new_feature, new_normal, triangles, edges, patch, out):
    """Which old contact each new contact of one sphere with one mesh continues.

    One to one, by rank (:func:`contact_rank`: the same feature first, then the same smooth
    patch, then a shared vertex), and within a rank by the closest normal; a shared-vertex
    match also needs normals less than 90 degrees apart (the two sides of a thin plate are
    different contacts).

    Parameters
    ----------
    old_feature : ndarray of int (m,)
        Feature ids of the sphere's contacts with the mesh at the previous step.
    old_normal : ndarray (m, 3)
        Their unit normals.
    new_feature : ndarray of int (k,)
        Feature ids of the new contacts.
    new_normal : ndarray (k, 3)
        Their unit normals.
    triangles, edges, patch : ndarray
        The mesh's triangles, edges and smooth-patch id of each triangle.
    out : ndarray of int (k,)
        Filled with the index of the continued old contact, or -1 (a fresh contact).
    """
    m = old_feature.shape[0]
    k = new_feature.shape[0]
    used = np.zeros(m, np.bool_)
    for i in range(k):
        out[i] = -1
    for rank in range(3):
        for i in range(k):
            if out[i] >= 0:
                continue
            best = -1
            bestdot = -2.0
            for j in range(m):
                if used[j]:
                    continue
                if contact_rank(old_feature[j], new_feature[i], triangles, edges, patch) != rank:
                    continue
                dd = _dot(old_normal[j], new_normal[i])
                if rank == 2 and dd <= 0.0:
                    continue
                if dd > bestdot:
                    bestdot = dd
                    best = j
            if best >= 0:
                out[i] = best
                used[best] = True


@njit(cache=True)
def wall_velocity(velocity, omega, centre, point):
    """Velocity of a rigidly moving wall at ``point``: ``v + omega x (point - centre)``.

    Parameters
    ----------
    velocity : ndarray (3,)
        Translation velocity of the wall [m/s].
    omega : ndarray (3,)
        Angular velocity [rad/s].
    centre : ndarray (3,)
        A point of the rotation axis at the current time [m].
    point : ndarray (3,)
        Contact point [m].

    Returns
    -------
    ndarray (3,)
        The wall's velocity at the point [m/s].
    """
    rx, ry, rz = point[0] - centre[0], point[1] - centre[1], point[2] - centre[2]
    out = np.empty(3)
    out[0] = velocity[0] + omega[1] * rz - omega[2] * ry
    out[1] = velocity[1] + omega[2] * rx - omega[0] * rz
    out[2] = velocity[2] + omega[0] * ry - omega[1] * rx
    return out
