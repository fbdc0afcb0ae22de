"""Particle positions: random packings without overlaps, and the positions of a file
(their overlaps checked)."""
from __future__ import annotations

from pathlib import Path


import numpy as np


from ...errors import ParameterError


def _pairs_within(x, radius, periodic_len):
    """(i, j, overlap) of the pairs of spheres that overlap (numpy cell search)."""
    n = len(x)
    if n < 2:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    cs = 2.0 * float(radius.max())
    lo = x.min(0)
    c = np.floor((x - lo) / cs).astype(np.int64)
    nc = c.max(0) + 3
    key = (c[:, 0] * nc[1] + c[:, 1]) * nc[2] + c[:, 2]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    out_i, out_j, out_o = [], [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                nk = ((c[:, 0] + dx) * nc[1] + c[:, 1] + dy) * nc[2] + c[:, 2] + dz
                a = np.searchsorted(ks, nk, "left")
                b = np.searchsorted(ks, nk, "right")
                cnt = b - a
                if not cnt.any():
                    continue
                i = np.repeat(np.arange(n), cnt)
                start = np.repeat(a, cnt)
                off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
                j = order[start + off]
                keep = i < j
                i, j = i[keep], j[keep]
                d = x[j] - x[i]
                ov = radius[i] + radius[j] - np.sqrt(np.einsum("ij,ij->i", d, d))
                hit = ov > 0
                out_i.append(i[hit]); out_j.append(j[hit]); out_o.append(ov[hit])
    return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_o)


def _check_overlaps(x, radius, limit, key):
    i, j, ov = _pairs_within(x, radius, None)
    if not ov.size:
        return
    rel = ov / np.minimum(radius[i], radius[j])
    k = int(np.argmax(rel))
    if rel[k] > limit:
        raise ParameterError(key, f"{int(np.count_nonzero(rel > limit))} pair(s) overlapping",
                             f"overlaps up to {limit:g} of the smaller radius (particles.max_overlap)",
                             f"the largest: particles {int(i[k])} and {int(j[k])} (lines {int(i[k]) + 1}, "
                             f"{int(j[k]) + 1}) by {rel[k]:.3g} of the radius; relax the packing or set "
                             f"particles.max_overlap")
def random_packing(count, rmin, rmax, lo, hi, seed, periodic=(), max_tries=2000) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping spheres by seeded random sequential addition in the box [lo, hi].

    Radii are uniform in [rmin, rmax]; sphere surfaces stay inside the box except along
    periodic axes, where the distance check wraps.  Raises ParameterError if the box is too
    full (random addition jams near a packing fraction of 0.38)."""
    rng = np.random.default_rng(seed)
    radius = np.sort(rng.uniform(rmin, rmax, count))[::-1].copy()  # big first: packs easier
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = hi - lo
    per = np.zeros(3, bool)
    per[list(periodic)] = True
    phi = float(np.sum(4 / 3 * np.pi * radius ** 3) / np.prod(box))
    if phi > 0.38:  # beyond the jamming limit of random sequential addition: do not even try
        raise ParameterError("particles.count", count, "fewer particles, or a larger region",
                             f"solid fraction {phi:.3f} of the region; random addition jams near 0.38")
    cell = 2.0 * rmax
    ncell = np.maximum(1, (box // cell).astype(int))
    csize = box / ncell
    grid: dict[tuple, list[int]] = {}
    x = np.empty((count, 3))
    for k in range(count):
        r = radius[k]
        a = np.where(per, lo, lo + r)
        b = np.where(per, hi, hi - r)
        if np.any(b <= a):
            raise ParameterError("particles.radius", float(r), "smaller than half the region")
        for _ in range(max_tries):
            p = a + rng.random(3) * (b - a)
            c = np.minimum((p - lo) // csize, ncell - 1).astype(int)
            ok = True
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        cc = c + (dx, dy, dz)
                        cc = np.where(per, cc % ncell, cc)
                        for q in grid.get(tuple(cc), ()):
                            d = p - x[q]
                            d = np.where(per, d - box * np.round(d / box), d)
                            if d @ d < (r + radius[q]) ** 2:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                x[k] = p
                grid.setdefault(tuple(c), []).append(k)
                break
        else:
            phi = float(np.sum(4 / 3 * np.pi * radius ** 3) / np.prod(box))
            raise ParameterError("particles.count", count,
                                 f"fewer particles: random addition jammed at particle {k}",
                                 f"solid fraction {phi:.3f} of the region; keep it below about 0.3")
    return x, radius
def _read_xyz(key, path: Path) -> np.ndarray:
    try:
        x = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ParameterError(key, str(path), "a readable text file of 'x y z' lines in metres",
                             str(exc).splitlines()[0]) from None
    if x.shape[1] != 3 or len(x) == 0:
        raise ParameterError(key, str(path), "a file of 'x y z' lines (3 columns)")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x).all(1))[0])
        raise ParameterError(key, str(path), "finite coordinates", f"line {bad + 1} is not")
    return x
