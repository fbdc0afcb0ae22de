"""A rendered snapshot of a hopper test from its VTK output: the vessel cut open along its axis.

Reads ``DIR/vtk/<stage>.vtu`` (the particles; ``fill`` after the bed settled, ``discharge`` at
the end of the discharge) and the walls ``DIR/vtk/wall_*.vtu`` that ``adhesio test hopper``
writes, through meshio, and draws an orthographic view along +y of the half behind the
vertical plane through the axis: the back half of the vessel's wall, shaded by the angle of
its triangles to the light, and every particle whose centre is behind that plane, drawn far to
near and darkened with depth, so that the section through the axis (and an arch over the
outlet) is in front.  The outlet plane is z = 0.

    python validation/render_hopper.py DIR [--stage discharge] [--out hopper.png]

Needs meshio (``pip install meshio``), which reads the VTK files back.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def load(folder: Path, stage: str):
    """The particles (centres [m], radii [m]) of ``vtk/<stage>.vtu`` and the walls' triangles
    (a list of (vertices, triangles)) of a hopper test folder."""
    import meshio

    vtk = folder / "vtk"
    f = vtk / f"{stage}.vtu"
    if not f.is_file():
        raise SystemExit(f"render_hopper: error: parameter --stage = {stage!r} is invalid: "
                         f"valid range is a VTK file of {vtk} ({', '.join(sorted(p.stem for p in vtk.glob('*.vtu') if not p.stem.startswith('wall_'))) or 'none'})")
    p = meshio.read(f)
    x = np.asarray(p.points, dtype=float)
    r = np.asarray(p.point_data["radius"], dtype=float).reshape(-1)
    walls = []
    for w in sorted(vtk.glob("wall_*.vtu")):
        m = meshio.read(w)
        tri = np.vstack([c.data for c in m.cells if c.type == "triangle"])
        walls.append((np.asarray(m.points, dtype=float), tri))
    return x, r, walls


def draw(ax, x, r, walls, colour=(0.85, 0.45, 0.15), light=(-0.4, -1.0, 0.6)):
    """Draw the cut-open vessel on ``ax`` (x-z plane, mm)."""
    from matplotlib.collections import PatchCollection, PolyCollection
    from matplotlib.patches import Circle

    light = np.asarray(light, float) / np.linalg.norm(light)
    for v, tri in walls:
        c = v[tri].mean(axis=1)
        back = c[:, 1] > 0
        t = v[tri[back]]
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        n /= np.linalg.norm(n, axis=1)[:, None]
        shade = 0.55 + 0.35 * np.abs(n @ light)
        order = np.argsort(-c[back, 1])
        polys = t[order][:, :, [0, 2]] * 1e3
        g = shade[order][:, None] * np.ones(3)
        ax.add_collection(PolyCollection(polys, facecolors=g, edgecolors=g * 0.9, linewidths=0.3))
    keep = x[:, 1] >= 0
    xs, rs = x[keep], r[keep]
    order = np.argsort(-xs[:, 1])                 # far first: nearer spheres cover farther ones
    xs, rs = xs[order], rs[order]
    depth = xs[:, 1] / max(xs[:, 1].max(), 1e-30) if len(xs) else xs[:, 1]
    f = (1.0 - 0.55 * depth)[:, None]
    face = np.clip(np.asarray(colour)[None, :] * f, 0, 1)
    patches = [Circle((a * 1e3, b * 1e3), s * 1e3) for (a, b), s in zip(xs[:, [0, 2]], rs)]
    ax.add_collection(PatchCollection(patches, facecolors=face, edgecolors=face * 0.6,
                                      linewidths=0.3, match_original=False))
    pts = np.vstack([v for v, _ in walls] + [x]) if walls else x
    ax.set_xlim(pts[:, 0].min() * 1e3 - 1, pts[:, 0].max() * 1e3 + 1)
    ax.set_ylim(min(pts[:, 2].min(), 0) * 1e3 - 1, pts[:, 2].max() * 1e3 + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    return int(keep.sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="a folder written by adhesio test hopper")
    ap.add_argument("--stage", default="discharge", help="fill or discharge (default: discharge)")
    ap.add_argument("--out", type=Path, default=Path("hopper.png"), help="the picture (PNG)")
    ap.add_argument("--title", default=None, help="the picture's title (default: from results.json)")
    a = ap.parse_args(argv)
    if not a.folder.is_dir():
        print(f"render_hopper: error: parameter DIR = '{a.folder}' is invalid: valid range is a "
              "folder written by adhesio test hopper", file=sys.stderr)
        return 2
    x, r, walls = load(a.folder, a.stage)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    title = a.title
    res = a.folder / "results.json"
    if title is None and res.is_file():
        j = json.loads(res.read_text())
        g, d = j.get("geometry", {}), j.get("stages", {}).get("discharge", {})
        title = (f"D = {g.get('d_orifice', float('nan')) * 1e3:.3g} mm "
                 f"(D/d50 = {g.get('d_orifice_over_d50', float('nan')):.3g}), {a.stage}: "
                 f"{len(r)} particles" + (f", {d.get('status')}" if a.stage == "discharge" and d else ""))
    fig, ax = plt.subplots(figsize=(5, 7), layout="constrained")
    shown = draw(ax, x, r, walls)
    ax.set_title(title or a.stage, fontsize=9)
    fig.savefig(a.out, dpi=150)
    print(f"wrote {a.out}: {shown} of {len(r)} particles (those behind the plane y = 0), "
          f"{sum(len(t) for _, t in walls)} wall triangles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
